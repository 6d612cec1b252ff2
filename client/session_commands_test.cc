// MakeSessionRequest: the session flags of `floc session create` and
// `floc localize` as a CreateSessionRequest, and the plan-tolerant preset.
// Units: metres, 1/m.
#include <gtest/gtest.h>

#include "client/commands.h"
#include "core/testing/matchers.h"

namespace floc::client {
namespace {

using ::floc::core::testing::IsOk;
using ::floc::core::testing::StatusIs;

core::PinholeIntrinsics Camera() {
  return core::PinholeIntrinsics::FromHorizontalFov(640, 480, 1.8);
}

TEST(MakeSessionRequestTest, LeavesTheServerDefaultsAlone) {
  SessionFlags f;
  f.floorplan = "office";
  f.kind = "rgb";
  absl::StatusOr<v1::CreateSessionRequest> req = MakeSessionRequest(f, Camera());
  ASSERT_THAT(req, IsOk());
  EXPECT_EQ(req->floorplan_id(), "office");
  EXPECT_EQ(req->observation_kind(), v1::OBSERVATION_KIND_RGB);
  EXPECT_EQ(req->filter().likelihood_scale(), 0);
  EXPECT_EQ(req->filter().cost(), v1::ROBUST_COST_UNSPECIFIED);
  EXPECT_EQ(req->filter().truncation_m(), 0);
  EXPECT_EQ(req->filter().wall_crossing_probability(), 0);
  EXPECT_EQ(req->intrinsics().width(), 640);
}

TEST(MakeSessionRequestTest, PlanTolerantPresetFillsWhatIsNotGiven) {
  SessionFlags f;
  f.floorplan = "office";
  f.plan_tolerant = true;
  absl::StatusOr<v1::CreateSessionRequest> req = MakeSessionRequest(f, Camera());
  ASSERT_THAT(req, IsOk());
  EXPECT_EQ(req->filter().likelihood_scale(), 1.0);
  EXPECT_EQ(req->filter().cost(), v1::ROBUST_COST_TRUNCATED_L1);
  EXPECT_EQ(req->filter().truncation_m(), 1.0);
  EXPECT_EQ(req->filter().wall_crossing_probability(), 0.3);

  f.likelihood_scale = 2;  // an explicit value wins
  f.cost = "asymmetric";
  req = MakeSessionRequest(f, Camera());
  ASSERT_THAT(req, IsOk());
  EXPECT_EQ(req->filter().likelihood_scale(), 2.0);
  EXPECT_EQ(req->filter().cost(), v1::ROBUST_COST_ASYMMETRIC);
  EXPECT_EQ(req->filter().truncation_m(), 1.0);
}

TEST(MakeSessionRequestTest, BadFlagsAreNamed) {
  SessionFlags f;
  f.floorplan = "office";
  f.kind = "lidar";
  EXPECT_THAT(MakeSessionRequest(f, Camera()), StatusIs(absl::StatusCode::kInvalidArgument));
  f.kind = "depth";
  f.wall_crossing = 1.5;
  f.plan_tolerant = true;
  absl::StatusOr<v1::CreateSessionRequest> req = MakeSessionRequest(f, Camera());
  ASSERT_FALSE(req.ok());
  EXPECT_NE(req.status().message().find("--wall-crossing"), std::string::npos);
}

}  // namespace
}  // namespace floc::client
