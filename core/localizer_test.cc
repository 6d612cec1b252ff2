#include "core/localizer.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "core/parallel.h"
#include "core/testing/matchers.h"
#include "core/testing/test_maps.h"

namespace floc::core {
namespace {

using ::floc::core::testing::IsOk;
using ::floc::core::testing::PoseNear;
using ::floc::core::testing::StatusIs;

constexpr double kDeg = kPi / 180.0;

Rays ExactRays(const Floorplan& map, const Pose2& world_pose, const std::vector<double>& bearings) {
  const Pose2 p = map.WorldToMap(world_pose);
  Rays r;
  r.bearings = bearings;
  for (double b : bearings) r.ranges.push_back(CastRay(map, p.translation(), p.yaw + b, 10.0));
  return r;
}

struct Fixture {
  explicit Fixture(Floorplan map, const Pose2& unused = {}) {
    (void)unused;
    floorplan = std::make_shared<Floorplan>(std::move(map));
    table = std::make_shared<RayTable>(*RayTable::Build(*floorplan, {}, &pool));
  }
  ThreadPool pool{2};
  std::shared_ptr<const Floorplan> floorplan;
  std::shared_ptr<const RayTable> table;
};

TEST(LocalizerTest, SingleRoomExactRaysRecoverThePose) {
  // The room's world frame is offset from its map frame, as ROS maps are.
  const Floorplan room = testing::MakeFloorplan(
      6.2, 4.2, 0.01,
      [](double x, double y) {
        return x < 0.1 || y < 0.1 || x >= 6.1 || y >= 4.1 ||
               (x > 4.3 && x < 4.6 && y > 1.1 && y < 1.6);
      },
      Pose2{-3.0, -2.0, 0.0});
  Fixture fx(room);
  // A panoramic scan: a camera's narrow view of a near-symmetric room is
  // ambiguous from one frame, which is what the filter is for.
  const auto bearings = EquiangularBearings(36, 10 * kDeg);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> ux(-2.4, 2.4), uy(-1.5, 1.5), uyaw(-kPi, kPi);
  int tested = 0;
  while (tested < 8) {
    const Pose2 truth{ux(rng), uy(rng), uyaw(rng)};
    const Pose2 m = room.WorldToMap(truth);
    if (m.x > 4.0 && m.x < 4.9 && m.y > 0.8 && m.y < 1.9) continue;  // pillar
    auto loc = Localizer::Create(fx.floorplan, fx.table, {}, &fx.pool);
    ASSERT_THAT(loc, IsOk());
    auto result = (*loc)->Step(std::nullopt, ExactRays(room, truth, bearings));
    ASSERT_THAT(result, IsOk());
    EXPECT_THAT(result->estimate.pose, PoseNear(truth, 0.05, 2 * kDeg)) << "case " << tested;
    ++tested;
  }
}

// Waypoints through the multi-room map's doors (map frame = world frame).
std::vector<Pose2> TourOfMultiRoom(double step_m) {
  const std::vector<Eigen::Vector2d> waypoints = {
      {1.0, 2.5},  {4.5, 1.45}, {7.5, 1.45}, {9.6, 1.8}, {10.6, 3.5}, {10.6, 4.75},
      {4.5, 4.75}, {4.5, 6.5},  {2.0, 6.3},  {2.0, 7.8}, {2.6, 8.5},  {7.5, 8.5}};
  std::vector<Pose2> poses;
  for (size_t i = 0; i + 1 < waypoints.size(); ++i) {
    const Eigen::Vector2d& a = waypoints[i];
    const Eigen::Vector2d& b = waypoints[i + 1];
    const double yaw = std::atan2(b.y() - a.y(), b.x() - a.x());
    const int n = static_cast<int>(std::ceil((b - a).norm() / step_m));
    for (int k = 0; k < n; ++k) {
      const Eigen::Vector2d p = a + (b - a) * (double(k) / n);
      poses.push_back({p.x(), p.y(), WrapAngle(yaw + 0.15 * std::sin(0.3 * poses.size()))});
    }
  }
  return poses;
}

TEST(LocalizerTest, OracleTrackingConvergesAndStaysWithin20cm) {
  Fixture fx(testing::MakeMultiRoom(0.02));
  const auto bearings = EquiangularBearings(11, 10 * kDeg);
  auto loc = Localizer::Create(fx.floorplan, fx.table, {}, &fx.pool);
  ASSERT_THAT(loc, IsOk());
  const std::vector<Pose2> tour = TourOfMultiRoom(0.15);
  ASSERT_GT(tour.size(), 150u);
  for (const Pose2& p : tour) {  // the tour itself must stay clear of walls
    for (int k = 0; k < 8; ++k) {
      ASSERT_GT(CastRay(*fx.floorplan, p.translation(), k * kPi / 4, 1.0), 0.15)
          << p.x << "," << p.y;
    }
  }
  std::mt19937 rng(5);
  std::normal_distribution<double> n01(0.0, 1.0);
  int converged_at = -1;
  double worst_after = 0;
  for (size_t i = 0; i < tour.size(); ++i) {
    std::optional<Pose2> odom;
    if (i > 0) {
      const Pose2 rel = RelativePose(tour[i - 1], tour[i]);
      // Odometry noise: 3% of the step and 1 degree.
      odom = Pose2{rel.x * (1 + 0.03 * n01(rng)), rel.y + 0.005 * n01(rng),
                   rel.yaw + 1 * kDeg * n01(rng)};
    }
    auto result = (*loc)->Step(odom, ExactRays(*fx.floorplan, tour[i], bearings));
    ASSERT_THAT(result, IsOk());
    const double err =
        std::hypot(result->estimate.pose.x - tour[i].x, result->estimate.pose.y - tour[i].y);
    if (converged_at < 0 && result->estimate.status == TrackStatus::kTracking && err < 0.2) {
      converged_at = static_cast<int>(i);
    }
    if (converged_at >= 0) worst_after = std::max(worst_after, err);
  }
  ASSERT_GE(converged_at, 0) << "never converged";
  EXPECT_LT(converged_at, 30);
  EXPECT_LT(worst_after, 0.2);
}

// A frame the localizer rejects (here a 200 m step, beyond what Predict
// accepts) must leave it exactly as it was: every later estimate is
// bit-identical to a localizer that never saw the frame.
TEST(LocalizerTest, RejectedFrameLeavesLaterEstimatesBitIdentical) {
  Fixture fx(testing::MakeMultiRoom(0.02));
  const auto bearings = EquiangularBearings(11, 10 * kDeg);
  auto a = Localizer::Create(fx.floorplan, fx.table, {}, &fx.pool);
  auto b = Localizer::Create(fx.floorplan, fx.table, {}, &fx.pool);
  ASSERT_THAT(a, IsOk());
  ASSERT_THAT(b, IsOk());
  const std::vector<Pose2> tour = TourOfMultiRoom(0.15);
  Rays bad_rays = ExactRays(*fx.floorplan, tour[0], bearings);
  bad_rays.ranges[0] = -1.0;  // rejected by Rays::Validate
  int compared = 0;
  for (size_t i = 0; i < 60; ++i) {
    std::optional<Pose2> odom;
    if (i > 0) odom = RelativePose(tour[i - 1], tour[i]);
    const Rays rays = ExactRays(*fx.floorplan, tour[i], bearings);
    if (i == 20 || i == 35) {
      EXPECT_THAT((*b)->Step(Pose2{200.0, 0.0, 0.1}, rays),
                  StatusIs(absl::StatusCode::kInvalidArgument));
      EXPECT_THAT((*b)->Step(Pose2{std::nan(""), 0.0, 0.0}, rays),
                  StatusIs(absl::StatusCode::kInvalidArgument));
      EXPECT_THAT((*b)->Step(odom, bad_rays), StatusIs(absl::StatusCode::kInvalidArgument));
    }
    auto ra = (*a)->Step(odom, rays);
    auto rb = (*b)->Step(odom, rays);
    ASSERT_THAT(ra, IsOk());
    ASSERT_THAT(rb, IsOk());
    const PoseEstimate& ea = ra->estimate;
    const PoseEstimate& eb = rb->estimate;
    ASSERT_EQ(ea.pose.x, eb.pose.x) << "frame " << i;
    ASSERT_EQ(ea.pose.y, eb.pose.y) << "frame " << i;
    ASSERT_EQ(ea.pose.yaw, eb.pose.yaw) << "frame " << i;
    ASSERT_EQ(ea.status, eb.status) << "frame " << i;
    ASSERT_EQ(ea.fit_residual_m, eb.fit_residual_m) << "frame " << i;
    ASSERT_EQ(ea.covariance, eb.covariance) << "frame " << i;
    ++compared;
  }
  EXPECT_EQ(compared, 60);
}

class KidnapTest : public ::testing::TestWithParam<double> {};

// With the default uniform floor the belief jumps to the new place at once
// (rule b); without a floor it takes lost_frames bad updates and a reset (a).
TEST_P(KidnapTest, KidnappedCameraIsDeclaredLostAndRelocalizes) {
  Fixture fx(testing::MakeMultiRoom(0.02));
  const auto bearings = EquiangularBearings(11, 10 * kDeg);
  LocalizerOptions options;
  options.filter.uniform_floor = GetParam();
  auto loc = Localizer::Create(fx.floorplan, fx.table, options, &fx.pool);
  ASSERT_THAT(loc, IsOk());
  const std::vector<Pose2> tour = TourOfMultiRoom(0.15);
  size_t i = 0;
  for (; i < 60; ++i) {
    auto r =
        (*loc)->Step(i ? std::optional<Pose2>(RelativePose(tour[i - 1], tour[i])) : std::nullopt,
                     ExactRays(*fx.floorplan, tour[i], bearings));
    ASSERT_THAT(r, IsOk());
  }
  ASSERT_EQ((*loc)->filter().status(), TrackStatus::kTracking);
  // Teleport to room D while the odometry reports standing still.
  Pose2 kidnapped{12.0, 7.0, 2.0};
  bool lost = false, recovered = false;
  for (int k = 0; k < 40 && !recovered; ++k) {
    kidnapped = kidnapped * Pose2{0.05, 0.0, 0.05};
    auto r = (*loc)->Step(Pose2{0.05, 0.0, 0.05}, ExactRays(*fx.floorplan, kidnapped, bearings));
    ASSERT_THAT(r, IsOk());
    lost |= r->estimate.status == TrackStatus::kLost;
    recovered =
        lost && r->estimate.status == TrackStatus::kTracking &&
        std::hypot(r->estimate.pose.x - kidnapped.x, r->estimate.pose.y - kidnapped.y) < 0.2;
  }
  EXPECT_TRUE(lost);
  EXPECT_TRUE(recovered);
}

INSTANTIATE_TEST_SUITE_P(Floors, KidnapTest, ::testing::Values(1e-6, 0.0));

TEST(LocalizerTest, RaysThePoseCannotExplainRarelyReportTracking) {
  // Every range comes back at 60%: furniture everywhere, or a bad model. The
  // filter still settles somewhere, but its pose does not explain the rays.
  Fixture fx(testing::MakeMultiRoom(0.02));
  const auto bearings = EquiangularBearings(11, 10 * kDeg);
  auto loc = Localizer::Create(fx.floorplan, fx.table, {}, &fx.pool);
  ASSERT_THAT(loc, IsOk());
  const std::vector<Pose2> tour = TourOfMultiRoom(0.15);
  int tracking_exact = 0, tracking_bad = 0;
  double residual_bad = 0;
  for (size_t i = 0; i < 80; ++i) {
    Rays rays = ExactRays(*fx.floorplan, tour[i], bearings);
    for (double& r : rays.ranges) r *= 0.6;
    auto r = (*loc)->Step(
        i ? std::optional<Pose2>(RelativePose(tour[i - 1], tour[i])) : std::nullopt, rays);
    ASSERT_THAT(r, IsOk());
    tracking_bad += r->estimate.status == TrackStatus::kTracking;
    residual_bad = std::max(residual_bad, r->estimate.fit_residual_m);
    // The gate's contract. It can fail: with the gate disabled in
    // Localizer::Step, tracking frames here reach residuals of 0.34-0.55 m.
    if (r->estimate.status == TrackStatus::kTracking) {
      EXPECT_LE(r->estimate.fit_residual_m, LocalizerOptions{}.max_tracking_residual_m);
    }
  }
  auto exact = Localizer::Create(fx.floorplan, fx.table, {}, &fx.pool);
  ASSERT_THAT(exact, IsOk());
  for (size_t i = 0; i < 80; ++i) {
    auto r =
        (*exact)->Step(i ? std::optional<Pose2>(RelativePose(tour[i - 1], tour[i])) : std::nullopt,
                       ExactRays(*fx.floorplan, tour[i], bearings));
    ASSERT_THAT(r, IsOk());
    tracking_exact += r->estimate.status == TrackStatus::kTracking;
    if (r->estimate.status == TrackStatus::kTracking) {
      EXPECT_LT(r->estimate.fit_residual_m, 0.1);  // exact rays: measured <= 0.066 m
    }
  }
  EXPECT_GT(tracking_exact, 60);
  // Where the scaled rays happen to fit some pose (near walls the 40% error
  // is small in metres) the gate cannot tell; elsewhere it withholds the fix.
  EXPECT_LT(tracking_bad, tracking_exact / 2) << "max residual " << residual_bad;
}

TEST(LocalizerTest, RejectsMismatchedTableAndBadInput) {
  Fixture a(testing::MakeSingleRoom(3.0, 3.0, 0.05));
  Fixture b(testing::MakeSingleRoom(4.0, 3.0, 0.05));
  EXPECT_THAT(Localizer::Create(a.floorplan, b.table, {}),
              StatusIs(absl::StatusCode::kInvalidArgument));
  auto loc = Localizer::Create(a.floorplan, a.table, {});
  ASSERT_THAT(loc, IsOk());
  Rays rays;
  rays.bearings = {0.0};
  rays.ranges = {1.0};
  EXPECT_THAT((*loc)->Step(Pose2{std::nan(""), 0, 0}, rays),
              StatusIs(absl::StatusCode::kInvalidArgument));
  rays.ranges = {-1.0};
  EXPECT_THAT((*loc)->Step(std::nullopt, rays), StatusIs(absl::StatusCode::kInvalidArgument));
}

TEST(LocalizerTest, PlanTolerantMatchingPassesPlanWallsWithTheTablesLayer) {
  ThreadPool pool(2);
  auto floorplan = std::make_shared<const Floorplan>(testing::MakeSingleRoom());
  auto table = std::make_shared<RayTable>(*RayTable::Build(*floorplan, {}, &pool));
  LocalizerOptions options;
  ApplyPlanTolerant({}, &options);
  EXPECT_EQ(options.likelihood.pass_through_penalty_m, PlanTolerantPreset::kPassThroughPenaltyM);
  // The preset's matching reads the pass-through layer: refused without it.
  const absl::StatusOr<std::unique_ptr<Localizer>> refused =
      Localizer::Create(floorplan, table, options, &pool);
  EXPECT_THAT(refused, StatusIs(absl::StatusCode::kInvalidArgument));
  EXPECT_THAT(std::string(refused.status().message()), ::testing::HasSubstr("pass-through"));
  ASSERT_THAT(table->BuildPassThrough(*floorplan, PlanTolerantPreset::kPassWallM, "", &pool),
              IsOk());
  auto loc = Localizer::Create(floorplan, table, options, &pool);
  ASSERT_THAT(loc, IsOk());
  const Pose2 truth{2.0, 1.5, 0.4};
  auto r =
      (*loc)->Step(std::nullopt, ExactRays(*floorplan, truth, EquiangularBearings(36, 10 * kDeg)));
  ASSERT_THAT(r, IsOk());
  EXPECT_THAT(r->estimate.pose, PoseNear(truth, 0.1, 5 * kDeg));
}

}  // namespace
}  // namespace floc::core
