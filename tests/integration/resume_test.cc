// Session resume across replicas (CreateSessionRequest.resume_token) and
// client-chosen session ids, against real in-process flocd servers. Two
// servers with separate data directories and one shared resume key stand for
// two replicas behind a proxy.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <opencv2/imgcodecs.hpp>  // the IMREAD_* flags only
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/str_cat.h"
#include "client/commands.h"
#include "core/file_util.h"
#include "core/image_io.h"
#include "sdk/dataset_frames.h"
#include "sdk/floc_client.h"
#include "tests/integration/test_env.h"

namespace floc::testing {
namespace {

using sdk::FlocClient;
using ::testing::HasSubstr;
constexpr auto kTimeout = std::chrono::seconds(30);
// The bound on the pose error right after a resume.
constexpr double kResumedErrorM = 0.3;

class ResumeTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto scene = LoadFirstScene(TestDataset());
    ASSERT_TRUE(scene.ok()) << scene.status();
    scene_ = std::move(*scene);
    // The resume key the replicas share (Replica's default key_file).
    ASSERT_TRUE(core::WriteFileAtomic(KeyFile(), std::string(64, 'a') + "\n").ok());
  }
  // A replica on its own data directory 'name' with the shared key.
  std::unique_ptr<server::FlocServer> Replica(const std::string& name,
                                              const std::string& key_file = "",
                                              double max_age_s = 600, bool enabled = true) {
    v1::ServerOptions o = TestServerOptions(absl::StrCat(dir_.path(), "/", name));
    o.mutable_resume()->set_key_file(key_file.empty() ? KeyFile() : key_file);
    o.mutable_resume()->set_max_age_s(max_age_s);
    o.mutable_resume()->set_enabled(enabled);
    return StartServer(o);
  }
  // A replica (as Replica) with the scene's floorplan uploaded as "bldg"
  // (the same content on every replica: the same version); null on failure.
  std::unique_ptr<server::FlocServer> ReplicaWithPlan(const std::string& name,
                                                      const std::string& key_file = "",
                                                      double max_age_s = 600, bool enabled = true) {
    auto r = Replica(name, key_file, max_age_s, enabled);
    if (r == nullptr) return r;
    FlocClient c(r->address(), kTimeout);
    if (!UploadScene(c, scene_, "bldg").ok()) return nullptr;
    return r;
  }
  std::string KeyFile() const { return dir_.path() + "/shared.key"; }
  v1::CreateSessionRequest Request() const {
    return SessionRequest("bldg", scene_.intrinsics, v1::OBSERVATION_KIND_DEPTH);
  }
  double Error(const v1::Estimate& e, size_t frame) const {
    return std::hypot(e.pose().x_m() - scene_.frames[frame].pose.x,
                      e.pose().y_m() - scene_.frames[frame].pose.y);
  }
  // Streams frames [begin, end) and returns their estimates (stops at the
  // first error, which it returns).
  absl::StatusOr<std::vector<v1::Estimate>> Stream(FlocClient& c, const std::string& session,
                                                   size_t begin, size_t end) {
    auto stream = c.OpenLocalize(session, kTimeout);
    if (!stream.ok()) return stream.status();
    std::vector<v1::Estimate> out;
    for (size_t i = begin; i < end; ++i) {
      auto frame = sdk::BuildFrame(scene_, i, sdk::FrameBuildOptions{});
      if (!frame.ok()) return frame.status();
      auto e = (*stream)->Step(*frame);
      if (!e.ok()) return e.status();
      out.push_back(*e);
    }
    if (absl::Status s = (*stream)->Finish(); !s.ok()) return s;
    return out;
  }

  // A session on a replica "a" with the plan, streamed until converged and a
  // few frames more (3/4 of the scene), then the replica is lost.
  struct LostSession {
    std::string id;
    v1::Estimate last;  // the last estimate the client received
    size_t cut = 0;     // frames streamed
  };
  absl::StatusOr<LostSession> TrackThenLoseReplica() {
    auto a = ReplicaWithPlan("a");
    if (a == nullptr) return absl::InternalError("replica a did not start");
    FlocClient ca(a->address(), kTimeout);
    auto session = ca.CreateSession(Request());
    if (!session.ok()) return session.status();
    auto before = Stream(ca, session->session_id(), 0, scene_.frames.size() * 3 / 4);
    if (!before.ok()) return before.status();
    if (before->back().status() != v1::TRACK_STATUS_TRACKING ||
        before->back().resume_token().empty()) {
      return absl::InternalError("the scene should converge by 3/4, with a resume token");
    }
    return LostSession{session->session_id(), before->back(), before->size()};
  }

  TempDir dir_;
  sim::F3LocScene scene_;
};

TEST_F(ResumeTest, ASessionResumesOnAnotherReplicaWithItsPoseAndNumbering) {
  auto lost = TrackThenLoseReplica();
  ASSERT_TRUE(lost.ok()) << lost.status();
  const std::string& id = lost->id;
  const v1::Estimate& last = lost->last;
  const std::string& token = last.resume_token();
  EXPECT_LT(token.size(), 280u);
  const size_t cut = lost->cut;
  const size_t total = scene_.frames.size();

  auto b = ReplicaWithPlan("b");  // same content: same version
  ASSERT_NE(b, nullptr);
  FlocClient cb(b->address(), kTimeout);
  v1::CreateSessionRequest resume = Request();
  resume.clear_floorplan_id();  // the token's
  resume.set_resume_token(token);
  auto resumed = cb.CreateSession(resume);
  ASSERT_TRUE(resumed.ok()) << resumed.status();
  EXPECT_EQ(resumed->session_id(), id);  // routable by the same x-floc-session
  EXPECT_EQ(resumed->last_sequence(), last.sequence());

  // Numbering continues: an old sequence number is refused...
  auto stale = Stream(cb, id, cut - 1, cut);
  EXPECT_EQ(stale.status().code(), absl::StatusCode::kInvalidArgument);
  // (the refused frame ends that stream; the session keeps its state)
  // ...and the next frames pick up where the old replica left off.
  auto after = Stream(cb, id, cut, total);
  ASSERT_TRUE(after.ok()) << after.status();
  for (size_t i = 0; i < after->size(); ++i) {
    EXPECT_LT(Error((*after)[i], cut + i), kResumedErrorM) << "frame " << cut + i;
  }
  EXPECT_EQ(after->front().status(), v1::TRACK_STATUS_TRACKING);
  EXPECT_THAT(b->metrics()->Text(), HasSubstr("floc_sessions_resumed_total 1"));
}

TEST_F(ResumeTest, TokensAreCheckedBeforeAnythingResumes) {
  auto a = ReplicaWithPlan("a");
  ASSERT_NE(a, nullptr);
  FlocClient ca(a->address(), kTimeout);
  auto session = ca.CreateSession(Request());
  ASSERT_TRUE(session.ok());
  auto first = Stream(ca, session->session_id(), 0, 1);
  ASSERT_TRUE(first.ok()) << first.status();
  const std::string token = first->back().resume_token();
  ASSERT_FALSE(token.empty());
  auto with = [&](const std::string& t) {
    v1::CreateSessionRequest r = Request();
    r.set_resume_token(t);
    return r;
  };
  const auto kInvalid = absl::StatusCode::kInvalidArgument;

  // The session still lives here: reopen its stream instead.
  auto here = ca.CreateSession(with(token));
  EXPECT_EQ(here.status().code(), absl::StatusCode::kAlreadyExists);
  EXPECT_THAT(std::string(here.status().message()), HasSubstr("reopen"));
  // Altered, truncated or garbage tokens.
  std::string altered = token;
  altered[altered.size() / 2] ^= 0x01;
  auto forged = ca.CreateSession(with(altered));
  EXPECT_EQ(forged.status().code(), kInvalid);
  EXPECT_THAT(std::string(forged.status().message()), HasSubstr("signature"));
  EXPECT_EQ(ca.CreateSession(with(token.substr(0, 10))).status().code(), kInvalid);
  EXPECT_EQ(ca.CreateSession(with(std::string(2000, 'x'))).status().code(), kInvalid);
  // Mixed with a pose hint, or for another floorplan.
  v1::CreateSessionRequest hinted = with(token);
  hinted.mutable_initial_pose()->set_sigma_xy_m(1);
  hinted.mutable_initial_pose()->set_sigma_yaw_rad(1);
  EXPECT_EQ(ca.CreateSession(hinted).status().code(), kInvalid);
  v1::CreateSessionRequest other = with(token);
  other.set_floorplan_id("elsewhere");
  EXPECT_EQ(ca.CreateSession(other).status().code(), kInvalid);

  // A replica with another key cannot be fooled into resuming it.
  const std::string other_key = dir_.path() + "/other.key";
  ASSERT_TRUE(core::WriteFileAtomic(other_key, std::string(64, 'b') + "\n").ok());
  auto c = ReplicaWithPlan("c", other_key);
  ASSERT_NE(c, nullptr);
  FlocClient cc(c->address(), kTimeout);
  EXPECT_EQ(cc.CreateSession(with(token)).status().code(), kInvalid);
  c.reset();
  // Resume turned off.
  auto d = ReplicaWithPlan("d", "", 600, /*enabled=*/false);
  ASSERT_NE(d, nullptr);
  FlocClient cd(d->address(), kTimeout);
  EXPECT_EQ(cd.CreateSession(with(token)).status().code(), absl::StatusCode::kFailedPrecondition);
  auto no_token = Stream(cd, cd.CreateSession(Request())->session_id(), 0, 1);
  ASSERT_TRUE(no_token.ok());
  EXPECT_TRUE(no_token->back().resume_token().empty());
  d.reset();
  // Expired.
  auto e = ReplicaWithPlan("e", "", /*max_age_s=*/0.05);
  ASSERT_NE(e, nullptr);
  FlocClient ce(e->address(), kTimeout);
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  auto expired = ce.CreateSession(with(token));
  EXPECT_EQ(expired.status().code(), kInvalid);
  EXPECT_THAT(std::string(expired.status().message()), HasSubstr("expired"));
}

// A new version of the floorplan (an edit) replaced the token's on every
// replica. In the same world frame the session resumes onto it and keeps
// tracking; with another origin, or with follow_new_versions off, the token
// is refused as NOT_FOUND (the client then starts afresh).
TEST_F(ResumeTest, AResumeFollowsANewVersionOnlyInTheSameWorldFrame) {
  auto lost = TrackThenLoseReplica();
  ASSERT_TRUE(lost.ok()) << lost.status();
  const std::string& id = lost->id;
  const std::string& token = lost->last.resume_token();
  const std::string& old_version = lost->last.floorplan_version();
  const size_t cut = lost->cut;
  const size_t total = scene_.frames.size();

  // The edit: one corner pixel of the plan changes class (new content, new
  // version); the YAML, so the world frame, is the same.
  auto png = core::ReadFile(scene_.path + "/map_ros.png");
  auto yaml = core::ReadFile(scene_.path + "/map_ros.yaml");
  ASSERT_TRUE(png.ok() && yaml.ok());
  auto image = core::DecodeImage(*png, 1 << 26, cv::IMREAD_GRAYSCALE);
  ASSERT_TRUE(image.ok()) << image.status();
  image->at<uint8_t>(0, 0) = image->at<uint8_t>(0, 0) == 0 ? 205 : 0;
  auto edited = core::EncodePng(*image);
  ASSERT_TRUE(edited.ok()) << edited.status();
  // The same edit with the origin 1 m further along x.
  const size_t at = yaml->find("origin: [");
  ASSERT_NE(at, std::string::npos) << *yaml;
  const size_t x_begin = at + 9, x_end = yaml->find(',', x_begin);
  ASSERT_NE(x_end, std::string::npos) << *yaml;
  const double x = std::stod(yaml->substr(x_begin, x_end - x_begin));
  const std::string shifted_yaml =
      absl::StrCat(yaml->substr(0, x_begin), x + 1.0, yaml->substr(x_end));
  v1::UploadMetadata meta;
  meta.set_id("bldg");
  meta.set_format(v1::FLOORPLAN_FORMAT_ROS_YAML);
  auto replica = [&](const std::string& name, const std::string& plan_yaml,
                     bool follow) -> std::unique_ptr<server::FlocServer> {
    v1::ServerOptions o = TestServerOptions(absl::StrCat(dir_.path(), "/", name));
    o.mutable_resume()->set_key_file(KeyFile());
    o.mutable_resume()->set_follow_new_versions(follow);
    auto r = StartServer(o);
    if (r == nullptr) return r;
    FlocClient c(r->address(), kTimeout);
    auto up = c.UploadFloorplan(meta, *edited, plan_yaml, 64 << 10);
    if (!up.ok()) return nullptr;
    return r;
  };
  v1::CreateSessionRequest resume = Request();
  resume.set_resume_token(token);

  // Another origin: the token's pose would land elsewhere.
  auto moved = replica("moved", shifted_yaml, /*follow=*/true);
  ASSERT_NE(moved, nullptr);
  auto refused = FlocClient(moved->address(), kTimeout).CreateSession(resume);
  EXPECT_EQ(refused.status().code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(std::string(refused.status().message()), HasSubstr("world frame"));
  moved.reset();
  // Following turned off: the token pins its version.
  auto pinned = replica("pinned", *yaml, /*follow=*/false);
  ASSERT_NE(pinned, nullptr);
  EXPECT_EQ(FlocClient(pinned->address(), kTimeout).CreateSession(resume).status().code(),
            absl::StatusCode::kNotFound);
  // As does a resume request that names the version itself.
  auto named = replica("named", *yaml, /*follow=*/true);
  ASSERT_NE(named, nullptr);
  v1::CreateSessionRequest named_request = resume;
  named_request.set_floorplan_version(old_version);
  EXPECT_EQ(FlocClient(named->address(), kTimeout).CreateSession(named_request).status().code(),
            absl::StatusCode::kNotFound);
  named.reset();
  pinned.reset();

  // Same frame: resumes onto the edit and keeps tracking.
  auto b = replica("b", *yaml, /*follow=*/true);
  ASSERT_NE(b, nullptr);
  FlocClient cb(b->address(), kTimeout);
  auto resumed = cb.CreateSession(resume);
  ASSERT_TRUE(resumed.ok()) << resumed.status();
  EXPECT_EQ(resumed->session_id(), id);
  EXPECT_NE(resumed->floorplan_version(), old_version);
  auto after = Stream(cb, id, cut, total);
  ASSERT_TRUE(after.ok()) << after.status();
  EXPECT_EQ(after->front().status(), v1::TRACK_STATUS_TRACKING);
  EXPECT_EQ(after->front().floorplan_version(), resumed->floorplan_version());
  for (size_t i = 0; i < after->size(); ++i) {
    EXPECT_LT(Error((*after)[i], cut + i), kResumedErrorM) << "frame " << cut + i;
  }
  EXPECT_THAT(b->metrics()->Text(), HasSubstr("floc_sessions_resumed_onto_new_version_total 1"));
}

// The floc CLI's walk survives its server being replaced mid-stream (a
// drain, then a new process on the same address and data directory): it
// resumes from the last token and ends tracking, close to the truth.
TEST_F(ResumeTest, TheCliResumesItsWalkWhenTheServerIsReplaced) {
  auto a = ReplicaWithPlan("a");
  ASSERT_NE(a, nullptr);
  const int port = a->port();
  client::LocalizeArgs args;
  args.session_flags.floorplan = "bldg";
  args.session_flags.kind = "depth";
  args.dataset = TestDataset();
  args.rate_hz = 20;  // 2 s for the 40 frames: the replacement lands mid-walk
  args.quiet = true;
  args.max_resumes = 3;
  FlocClient cli(absl::StrCat("127.0.0.1:", port), kTimeout);
  int rc = -1;
  ::testing::internal::CaptureStdout();
  std::thread walk([&] { rc = client::RunLocalize(cli, args, /*timeout_s=*/10); });
  std::this_thread::sleep_for(std::chrono::milliseconds(700));
  a.reset();  // drains its streams (they are told to resume), then exits
  v1::ServerOptions o = TestServerOptions(dir_.path() + "/a");
  o.set_listen_address(absl::StrCat("127.0.0.1:", port));
  o.mutable_resume()->set_key_file(KeyFile());
  auto b = StartServer(o);
  walk.join();
  const std::string out = ::testing::internal::GetCapturedStdout();
  ASSERT_NE(b, nullptr) << "could not rebind port " << port;
  EXPECT_EQ(rc, 0) << out;
  EXPECT_THAT(out, HasSubstr("resumed session")) << out;
  double final_error = -1;
  const size_t at = out.find("final error ");
  ASSERT_NE(at, std::string::npos) << out;
  ASSERT_EQ(std::sscanf(out.c_str() + at, "final error %lf", &final_error), 1);
  EXPECT_LT(final_error, kResumedErrorM) << out;
}

TEST_F(ResumeTest, ClientsMayChooseTheSessionId) {
  auto a = ReplicaWithPlan("a", "", 600, /*enabled=*/false);
  ASSERT_NE(a, nullptr);
  FlocClient c(a->address(), kTimeout);
  v1::CreateSessionRequest r = Request();
  r.set_session_id("c-4f1d2b6a9e8c7d3f0a1b2c3d");
  auto s = c.CreateSession(r);
  ASSERT_TRUE(s.ok()) << s.status();
  EXPECT_EQ(s->session_id(), r.session_id());
  EXPECT_TRUE(Stream(c, r.session_id(), 0, 2).ok());
  EXPECT_EQ(c.CreateSession(r).status().code(), absl::StatusCode::kAlreadyExists);
  for (const char* bad : {"short", "has/slash-0123456789abcdef", "has space 0123456789abcdef"}) {
    r.set_session_id(bad);
    EXPECT_EQ(c.CreateSession(r).status().code(), absl::StatusCode::kInvalidArgument) << bad;
  }
}

}  // namespace
}  // namespace floc::testing
