// The shipped nginx config (deploy/nginx/floc.conf) in front of two real
// flocd replicas: sessions are routed by x-floc-session consistently, each
// stays on one replica, and when its replica leaves a session resumes on the
// other through the proxy while the rest never move. Skips without nginx
// (scripts/setup.sh installs nginx-light).
#include <arpa/inet.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <regex>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/file_util.h"
#include "sdk/dataset_frames.h"
#include "sdk/floc_client.h"
#include "tests/integration/test_env.h"

namespace floc::testing {
namespace {

namespace fs = std::filesystem;
using sdk::FlocClient;
constexpr auto kTimeout = std::chrono::seconds(30);

std::string NginxBinary() {
  for (const char* p : {"/usr/sbin/nginx", "/usr/bin/nginx"}) {
    if (fs::exists(p)) return p;
  }
  return "";
}

// A loopback port that was free a moment ago (nginx cannot take port 0).
int FreePort() {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t len = sizeof(a);
  int port = 0;
  if (bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a)) == 0 &&
      getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len) == 0) {
    port = ntohs(a.sin_port);
  }
  close(fd);
  return port;
}

// The shipped config with loopback replicas, a plaintext loopback listener
// and every path nginx writes under 'dir'; routing directives untouched.
absl::StatusOr<std::string> TestConfig(const std::vector<std::string>& replicas, int port,
                                       const std::string& dir) {
  absl::StatusOr<std::string> text =
      core::ReadFile(std::string(FLOC_SOURCE_DIR) + "/deploy/nginx/floc.conf");
  if (!text.ok()) return text.status();
  std::string conf = std::regex_replace(*text, std::regex(R"(\n\s*server 10\.0\.0\.\d+:50051 )"),
                                        "\n    server REPLICA ");
  for (const std::string& r : replicas) {
    const size_t at = conf.find("server REPLICA ");
    if (at == std::string::npos) return absl::InternalError("fewer server lines than replicas");
    conf.replace(at, 15, "server " + r + " ");
  }
  conf = std::regex_replace(conf, std::regex(R"(\n\s*server REPLICA [^\n]*)"), "");
  conf = std::regex_replace(conf, std::regex(R"(listen 443 ssl http2;)"),
                            absl::StrCat("listen 127.0.0.1:", port, " http2;"));
  conf = std::regex_replace(conf, std::regex(R"(\n\s*ssl_certificate[^\n]*)"), "");
  conf = std::regex_replace(conf, std::regex(R"(worker_processes auto;)"),
                            absl::StrCat("worker_processes 1;\npid ", dir,
                                         "/nginx.pid;\nerror_log ", dir, "/error.log warn;"));
  std::string temp = "access_log off;\n";
  for (const char* t : {"client_body", "proxy", "fastcgi", "uwsgi", "scgi"}) {
    absl::StrAppend(&temp, "  ", t, "_temp_path ", dir, "/", t, ";\n");
  }
  conf = std::regex_replace(conf, std::regex(R"(http \{)"), "http {\n  " + temp);
  return conf;
}

class ProxyTest : public ::testing::Test {
 protected:
  void SetUp() override {
    nginx_ = NginxBinary();
    if (nginx_.empty()) GTEST_SKIP() << "nginx is not installed (scripts/setup.sh installs it)";
    auto scene = LoadFirstScene(TestDataset());
    ASSERT_TRUE(scene.ok()) << scene.status();
    scene_ = std::move(*scene);
    const std::string key = dir_.path() + "/shared.key";
    ASSERT_TRUE(core::WriteFileAtomic(key, std::string(64, 'e') + "\n").ok());
    std::vector<std::string> addresses;
    for (int i = 0; i < 2; ++i) {
      v1::ServerOptions o = TestServerOptions(absl::StrCat(dir_.path(), "/replica", i));
      o.mutable_resume()->set_key_file(key);
      replicas_.push_back(StartServer(o));
      ASSERT_NE(replicas_.back(), nullptr);
      FlocClient direct(replicas_.back()->address(), kTimeout);
      ASSERT_TRUE(UploadScene(direct, scene_, "bldg").ok());
      addresses.push_back(replicas_.back()->address());
    }
    const int port = FreePort();
    ASSERT_GT(port, 0);
    const std::string ndir = dir_.path() + "/nginx";
    fs::create_directories(ndir);
    auto conf = TestConfig(addresses, port, ndir);
    ASSERT_TRUE(conf.ok()) << conf.status();
    ASSERT_TRUE(core::WriteFileAtomic(ndir + "/nginx.conf", *conf).ok());
    pid_ = fork();
    if (pid_ == 0) {
      execl(nginx_.c_str(), nginx_.c_str(), "-e", (ndir + "/error.log").c_str(), "-p", ndir.c_str(),
            "-c", (ndir + "/nginx.conf").c_str(), "-g", "daemon off;", static_cast<char*>(nullptr));
      _exit(127);
    }
    ASSERT_GT(pid_, 0);
    proxy_ = absl::StrCat("127.0.0.1:", port);
    // Up when a health check through it answers (bounded).
    for (int i = 0; i < 200; ++i) {
      FlocClient c(proxy_, std::chrono::seconds(1));
      if (c.CheckHealth("").ok()) return;
      ASSERT_EQ(waitpid(pid_, nullptr, WNOHANG), 0)
          << "nginx exited: " << core::ReadFile(ndir + "/error.log").value_or("");
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    FAIL() << "nginx did not come up: " << core::ReadFile(ndir + "/error.log").value_or("");
  }
  void TearDown() override {
    if (pid_ > 0) {
      kill(pid_, SIGTERM);
      waitpid(pid_, nullptr, 0);
    }
  }
  v1::CreateSessionRequest Request(const std::string& id) const {
    v1::CreateSessionRequest r =
        SessionRequest("bldg", scene_.intrinsics, v1::OBSERVATION_KIND_DEPTH);
    r.set_session_id(id);
    return r;
  }
  // Which replica holds 'id' (asked directly); -1 if none, -2 if several.
  int Owner(const std::string& id) {
    int owner = -1;
    for (size_t i = 0; i < replicas_.size(); ++i) {
      if (replicas_[i] == nullptr) continue;
      FlocClient direct(replicas_[i]->address(), kTimeout);
      if (direct.GetSession(id).ok()) owner = owner == -1 ? static_cast<int>(i) : -2;
    }
    return owner;
  }

  TempDir dir_;
  std::string nginx_, proxy_;
  pid_t pid_ = -1;
  sim::F3LocScene scene_;
  std::vector<std::unique_ptr<server::FlocServer>> replicas_;
};

TEST_F(ProxyTest, SessionsStayOnTheirReplicaAndResumeOnAnotherWhenItLeaves) {
  FlocClient via(proxy_, kTimeout);
  std::vector<std::string> ids;
  std::vector<int> owners;
  int per_replica[2] = {0, 0};
  for (int i = 0; i < 12; ++i) {
    ids.push_back(absl::StrCat("proxy-test-session-", 1000 + i * 7919));
    auto created = via.CreateSession(Request(ids.back()));
    ASSERT_TRUE(created.ok()) << created.status();
    owners.push_back(Owner(ids.back()));
    ASSERT_GE(owners.back(), 0) << ids.back();
    ++per_replica[owners.back()];
  }
  EXPECT_GT(per_replica[0], 0);  // the ring spreads sessions
  EXPECT_GT(per_replica[1], 0);
  // Every later call about a session reaches its replica.
  for (const std::string& id : ids) {
    for (int k = 0; k < 3; ++k) EXPECT_TRUE(via.GetSession(id).ok()) << id;
  }

  // Walk one session through the proxy until it tracks; then its replica leaves.
  const std::string walker = ids[0];
  const int gone = owners[0];
  auto stream = via.OpenLocalize(walker, kTimeout);
  ASSERT_TRUE(stream.ok());
  const size_t cut = scene_.frames.size() * 3 / 4;
  v1::Estimate last;
  for (size_t i = 0; i < cut; ++i) {
    auto e = (*stream)->Step(*sdk::BuildFrame(scene_, i, sdk::FrameBuildOptions{}));
    ASSERT_TRUE(e.ok()) << "frame " << i << ": " << e.status();
    last = *e;
  }
  ASSERT_TRUE((*stream)->Finish().ok());
  ASSERT_EQ(last.status(), v1::TRACK_STATUS_TRACKING);
  replicas_[gone].reset();  // drains, then its port closes

  // Through the proxy the session resumes on the other replica...
  v1::CreateSessionRequest resume = Request(walker);
  resume.clear_floorplan_id();
  resume.set_resume_token(last.resume_token());
  auto resumed = via.CreateSession(resume);
  ASSERT_TRUE(resumed.ok()) << resumed.status();
  EXPECT_EQ(Owner(walker), 1 - gone);
  auto after = via.OpenLocalize(walker, kTimeout);
  ASSERT_TRUE(after.ok());
  for (size_t i = cut; i < scene_.frames.size(); ++i) {
    auto e = (*after)->Step(*sdk::BuildFrame(scene_, i, sdk::FrameBuildOptions{}));
    ASSERT_TRUE(e.ok()) << "frame " << i << ": " << e.status();
    EXPECT_LT(std::hypot(e->pose().x_m() - scene_.frames[i].pose.x,
                         e->pose().y_m() - scene_.frames[i].pose.y),
              0.3)
        << "frame " << i;
  }
  ASSERT_TRUE((*after)->Finish().ok());
  // ...and the sessions of the replica that stayed never moved.
  for (size_t i = 0; i < ids.size(); ++i) {
    if (owners[i] == gone) continue;
    EXPECT_EQ(Owner(ids[i]), owners[i]) << ids[i];
    EXPECT_TRUE(via.GetSession(ids[i]).ok()) << ids[i];
  }
}

}  // namespace
}  // namespace floc::testing
