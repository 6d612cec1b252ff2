// Resume tokens: what is signed comes back exactly; anything altered,
// foreign, stale or from the future is refused; the key file is private and
// stable across restarts; a token resumes only for its own principal.
#include "server/resume_token.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <filesystem>

#include "core/file_util.h"
#include "server/handlers/create_session_handler.h"
#include "server/options.h"

namespace floc::server {
namespace {

using ::testing::HasSubstr;

ResumeState Sample() {
  ResumeState s;
  s.session_id = "s-0123456789abcdef0123456789abcdef";
  s.owner = "alice";
  s.floorplan_id = "bldg";
  s.floorplan_version = std::string(64, 'c');
  s.floorplan_frame = core::WorldFrame{0.05, core::Pose2{-7.45, -8.0, 0.1}};
  s.hint = PoseHintSpec{core::Pose2{3.25, -1.5, 0.75}, 0.4, 0.12};
  s.sequence = 42;
  s.issued = absl::FromUnixMillis(1'800'000'000'000);
  s.gravity = Eigen::Vector3d(0.1, 0.99, 0.05).normalized();
  return s;
}

std::unique_ptr<ResumeSigner> Signer(char fill) {
  auto s = ResumeSigner::FromKey(std::string(ResumeSigner::kKeyBytes, fill));
  EXPECT_TRUE(s.ok());
  return std::move(*s);
}

TEST(ResumeTokenTest, RoundTripsWhatWasSigned) {
  const ResumeState in = Sample();
  auto signer = Signer('k');
  const std::string token = signer->Sign(in);
  // Compact (docs/service.md: about 260 bytes for a tracking session).
  EXPECT_LE(token.size(), 280u);
  auto out = signer->Verify(token, in.issued + absl::Seconds(5), absl::Seconds(600));
  ASSERT_TRUE(out.ok()) << out.status();
  EXPECT_EQ(out->session_id, in.session_id);
  EXPECT_EQ(out->owner, in.owner);
  EXPECT_EQ(out->floorplan_version, in.floorplan_version);
  ASSERT_TRUE(out->floorplan_frame.has_value());
  EXPECT_TRUE(core::SameWorldFrame(*out->floorplan_frame, *in.floorplan_frame));
  EXPECT_EQ(out->sequence, 42u);
  ASSERT_TRUE(out->hint.has_value());
  EXPECT_DOUBLE_EQ(out->hint->pose.x, 3.25);
  EXPECT_DOUBLE_EQ(out->hint->pose.yaw, 0.75);
  EXPECT_DOUBLE_EQ(out->hint->sigma_m, 0.4);
  EXPECT_TRUE(out->gravity.isApprox(in.gravity, 1e-12));
  ResumeState lost = in;
  lost.hint.reset();  // not tracking: resumes with global search
  auto no_pose = signer->Verify(signer->Sign(lost), in.issued, absl::Seconds(600));
  ASSERT_TRUE(no_pose.ok());
  EXPECT_FALSE(no_pose->hint.has_value());
}

TEST(ResumeTokenTest, RefusesAlteredForeignStaleAndFutureTokens) {
  const ResumeState in = Sample();
  auto signer = Signer('k');
  const std::string token = signer->Sign(in);
  const absl::Time now = in.issued + absl::Seconds(1);
  for (size_t i = 0; i < token.size(); ++i) {  // every single-bit flip of byte i
    std::string t = token;
    t[i] ^= 0x10;
    EXPECT_FALSE(signer->Verify(t, now, absl::Seconds(600)).ok()) << "byte " << i;
  }
  EXPECT_THAT(std::string(Signer('x')->Verify(token, now, absl::Seconds(600)).status().message()),
              HasSubstr("signature"));
  EXPECT_THAT(std::string(signer->Verify(token, in.issued + absl::Seconds(601), absl::Seconds(600))
                              .status()
                              .message()),
              HasSubstr("expired"));
  EXPECT_THAT(std::string(signer->Verify(token, in.issued - absl::Minutes(5), absl::Seconds(600))
                              .status()
                              .message()),
              HasSubstr("future"));
  EXPECT_FALSE(signer->Verify("", now, absl::Seconds(600)).ok());
  EXPECT_FALSE(ResumeSigner::FromKey("short").ok());
}

TEST(ResumeTokenTest, KeyFileIsPrivateAndStable) {
  const auto dir =
      std::filesystem::temp_directory_path() / ("floc-resume-key-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "resume.key").string();
  auto first = ResumeSigner::FromKeyFile(path, /*create_if_missing=*/true);
  ASSERT_TRUE(first.ok()) << first.status();
  struct stat st {};
  ASSERT_EQ(stat(path.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600u);
  // A restart reads the same key: its tokens still verify.
  auto again = ResumeSigner::FromKeyFile(path, /*create_if_missing=*/true);
  ASSERT_TRUE(again.ok());
  const ResumeState in = Sample();
  EXPECT_TRUE((*again)->Verify((*first)->Sign(in), in.issued, absl::Seconds(1)).ok());
  ASSERT_TRUE(core::WriteFileAtomic(path, "not hex\n").ok());
  EXPECT_THAT(std::string(ResumeSigner::FromKeyFile(path, false).status().message()),
              HasSubstr("64 hex digits"));
  EXPECT_EQ(ResumeSigner::FromKeyFile((dir / "absent").string(), false).status().code(),
            absl::StatusCode::kNotFound);
  std::filesystem::remove_all(dir);
}

TEST(ResumeTokenTest, OnlyItsPrincipalResumesAndTheSpecCarriesTheState) {
  ResumeState in = Sample();
  in.issued = absl::Now();
  auto signer = Signer('k');
  v1::CreateSessionRequest request;
  auto* k = request.mutable_intrinsics();
  k->set_fx(100), k->set_fy(100), k->set_cx(80), k->set_cy(60), k->set_width(160),
      k->set_height(120);
  request.set_observation_kind(v1::OBSERVATION_KIND_DEPTH);
  request.set_resume_token(signer->Sign(in));
  const v1::ServerOptions options = DefaultServerOptions();
  EXPECT_EQ(ResumedSessionSpec(request, signer.get(), "bob", options, absl::Now()).status().code(),
            absl::StatusCode::kPermissionDenied);
  EXPECT_EQ(ResumedSessionSpec(request, nullptr, "alice", options, absl::Now()).status().code(),
            absl::StatusCode::kFailedPrecondition);
  auto spec = ResumedSessionSpec(request, signer.get(), "alice", options, absl::Now());
  ASSERT_TRUE(spec.ok()) << spec.status();
  EXPECT_EQ(spec->floorplan_id, "bldg");
  EXPECT_EQ(spec->floorplan_version, in.floorplan_version);
  EXPECT_EQ(spec->session_id, in.session_id);
  ASSERT_TRUE(spec->resume.has_value());
  EXPECT_EQ(spec->resume->last_sequence, 42u);
  ASSERT_TRUE(spec->hint.has_value());
  EXPECT_DOUBLE_EQ(spec->hint->sigma_rad, 0.12);
}

}  // namespace
}  // namespace floc::server
