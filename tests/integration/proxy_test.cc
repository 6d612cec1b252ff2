// The shipped proxy configs (deploy/nginx/floc.conf, deploy/haproxy/floc.cfg)
// in front of two real flocd replicas: sessions are routed by x-floc-session
// consistently, each stays on one replica, and when its replica leaves a
// session resumes on the other through the proxy while the rest never move.
// Skips a proxy that is not installed (scripts/setup.sh installs both).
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
#include <functional>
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

std::string Binary(const std::string& name) {
  for (const std::string dir : {"/usr/sbin/", "/usr/bin/"}) {
    if (fs::exists(dir + name)) return dir + name;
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

// Replaces the 'pattern' matches (the shipped replica lines, in order) with
// 'line(i, replica, options)' for each replica, 'options' being the shipped
// line's capture 1 (kept as shipped); extra lines are dropped.
absl::StatusOr<std::string> SwapReplicas(
    std::string conf, const std::regex& pattern, const std::vector<std::string>& replicas,
    const std::function<std::string(size_t, const std::string&, const std::string&)>& line) {
  std::smatch m;
  std::string out;
  size_t i = 0;
  while (std::regex_search(conf, m, pattern)) {
    out += m.prefix().str();
    if (i < replicas.size()) out += line(i, replicas[i], m[1].str());
    ++i;
    conf = m.suffix().str();
  }
  if (i < replicas.size()) return absl::InternalError("fewer server lines than replicas");
  return out + conf;
}

// The shipped nginx config with loopback replicas, a plaintext loopback
// listener and every path nginx writes under 'dir'; routing untouched.
absl::StatusOr<std::string> NginxConfig(const std::vector<std::string>& replicas, int port,
                                        const std::string& dir) {
  absl::StatusOr<std::string> text =
      core::ReadFile(std::string(FLOC_SOURCE_DIR) + "/deploy/nginx/floc.conf");
  if (!text.ok()) return text.status();
  // A dropped slot leaves its options behind: match the whole line.
  absl::StatusOr<std::string> swapped =
      SwapReplicas(*text, std::regex(R"(\n\s*server 10\.0\.0\.\d+:50051 ([^\n]*))"), replicas,
                   [](size_t, const std::string& r, const std::string& options) {
                     return "\n    server " + r + " " + options;
                   });
  if (!swapped.ok()) return swapped.status();
  std::string conf = *swapped;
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

// The shipped HAProxy config with loopback replicas and a plaintext h2
// loopback listener; routing untouched.
absl::StatusOr<std::string> HaproxyConfig(const std::vector<std::string>& replicas, int port,
                                          const std::string&) {
  absl::StatusOr<std::string> text =
      core::ReadFile(std::string(FLOC_SOURCE_DIR) + "/deploy/haproxy/floc.cfg");
  if (!text.ok()) return text.status();
  absl::StatusOr<std::string> swapped =
      SwapReplicas(*text, std::regex(R"(\n\s*server r\d+ 10\.0\.0\.\d+:50051 ([^\n]*))"), replicas,
                   [](size_t i, const std::string& r, const std::string& options) {
                     return absl::StrCat("\n  server r", i + 1, " ", r, " ", options);
                   });
  if (!swapped.ok()) return swapped.status();
  return std::regex_replace(*swapped, std::regex(R"(bind :443 ssl [^\n]*)"),
                            absl::StrCat("bind 127.0.0.1:", port, " proto h2"));
}

struct Proxy {
  const char* binary;
  absl::StatusOr<std::string> (*config)(const std::vector<std::string>&, int, const std::string&);
  // argv after the binary, for a config at 'conf' and a work dir 'dir'.
  std::vector<std::string> (*args)(const std::string& conf, const std::string& dir);
};

const Proxy kNginx{"nginx", NginxConfig, [](const std::string& conf, const std::string& dir) {
                     return std::vector<std::string>{
                         "-e", dir + "/error.log", "-p", dir, "-c", conf, "-g", "daemon off;"};
                   }};
const Proxy kHaproxy{"haproxy", HaproxyConfig, [](const std::string& conf, const std::string&) {
                       return std::vector<std::string>{"-db", "-f", conf};  // foreground
                     }};

class ProxyTest : public ::testing::TestWithParam<const Proxy*> {
 protected:
  void SetUp() override {
    const Proxy& proxy = *GetParam();
    binary_ = Binary(proxy.binary);
    if (binary_.empty()) {
      GTEST_SKIP() << proxy.binary << " is not installed (scripts/setup.sh installs it)";
    }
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
    const std::string ndir = dir_.path() + "/proxy";
    fs::create_directories(ndir);
    auto conf = proxy.config(addresses, port, ndir);
    ASSERT_TRUE(conf.ok()) << conf.status();
    const std::string conf_file = ndir + "/proxy.conf";
    ASSERT_TRUE(core::WriteFileAtomic(conf_file, *conf).ok());
    std::vector<std::string> args = proxy.args(conf_file, ndir);
    args.insert(args.begin(), binary_);
    std::vector<char*> argv;
    for (std::string& arg : args) argv.push_back(arg.data());
    argv.push_back(nullptr);
    pid_ = fork();
    if (pid_ == 0) {
      execv(binary_.c_str(), argv.data());
      _exit(127);
    }
    ASSERT_GT(pid_, 0);
    proxy_ = absl::StrCat("127.0.0.1:", port);
    // Up when a health check through it answers (bounded).
    for (int i = 0; i < 200; ++i) {
      FlocClient c(proxy_, std::chrono::seconds(1));
      if (c.CheckHealth("").ok()) return;
      ASSERT_EQ(waitpid(pid_, nullptr, WNOHANG), 0)
          << binary_ << " exited: " << core::ReadFile(ndir + "/error.log").value_or("");
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    FAIL() << binary_ << " did not come up: " << core::ReadFile(ndir + "/error.log").value_or("");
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
  std::string binary_, proxy_;
  pid_t pid_ = -1;
  sim::F3LocScene scene_;
  std::vector<std::unique_ptr<server::FlocServer>> replicas_;
};

TEST_P(ProxyTest, SessionsStayOnTheirReplicaAndResumeOnAnotherWhenItLeaves) {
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
  // As the clients do (client/localize_command.cc, floc_client.py): retry
  // while the proxy still answers UNAVAILABLE for the replica that left
  // (e.g. a pooled connection to it that it has not yet seen closed).
  absl::StatusOr<v1::SessionInfo> resumed = absl::UnavailableError("not tried");
  for (int attempt = 0; attempt < 4 && absl::IsUnavailable(resumed.status()); ++attempt) {
    if (attempt > 0) std::this_thread::sleep_for(std::chrono::milliseconds(200 << attempt));
    resumed = via.CreateSession(resume);
  }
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

INSTANTIATE_TEST_SUITE_P(Proxies, ProxyTest, ::testing::Values(&kNginx, &kHaproxy),
                         [](const ::testing::TestParamInfo<const Proxy*>& param) {
                           return std::string(param.param->binary);
                         });

}  // namespace
}  // namespace floc::testing
