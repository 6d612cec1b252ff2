#include "core/filter.h"

#include <gtest/gtest.h>

#include <random>

#include "core/parallel.h"
#include "core/testing/matchers.h"
#include "core/testing/test_maps.h"

namespace floc::core {
namespace {

using ::floc::core::testing::IsOk;
using ::floc::core::testing::StatusIs;

class FilterTest : public ::testing::Test {
 protected:
  void SetUp() override {
    map_ = std::make_unique<Floorplan>(testing::MakeSingleRoom(20.0, 20.0, 0.05));
    table_ = std::make_unique<RayTable>(*RayTable::Build(*map_, {}, &pool_));
  }
  struct Moments {
    double x = 0, y = 0, yaw = 0, mass = 0;
  };
  Moments Mean(const HistogramFilter& f) const {
    Moments m;
    const int64_t n = table_->num_cells();
    const std::vector<float> belief = f.DenseBelief();
    double c = 0, s = 0;
    for (int o = 0; o < table_->num_headings(); ++o) {
      for (int64_t i = 0; i < n; ++i) {
        const double p = belief[o * n + i];
        const Eigen::Vector2d q = table_->CellCentre(i % table_->width(), i / table_->width());
        m.x += p * q.x();
        m.y += p * q.y();
        c += p * std::cos(o * table_->heading_step());
        s += p * std::sin(o * table_->heading_step());
        m.mass += p;
      }
    }
    m.x /= m.mass;
    m.y /= m.mass;
    m.yaw = std::atan2(s, c);
    return m;
  }
  ThreadPool pool_{2};
  std::unique_ptr<Floorplan> map_;
  std::unique_ptr<RayTable> table_;
};

FilterOptions NoNoise() {
  FilterOptions o;
  o.motion = {0, 0, 0, 0, 0};
  o.uniform_floor = 0;
  return o;
}

TEST_F(FilterTest, PredictMovesMassBySubCellAmounts) {
  auto f = HistogramFilter::Create(*table_, NoNoise(), &pool_);
  ASSERT_THAT(f, IsOk());
  (*f)->ResetToPose({10.0, 10.0, 0.0}, 0.1, 0.02);
  const Moments before = Mean(**f);
  ASSERT_THAT((*f)->Predict({0.037, 0.0, 0.0}), IsOk());  // a third of a cell
  const Moments after = Mean(**f);
  EXPECT_NEAR(after.x - before.x, 0.037, 0.003);
  EXPECT_NEAR(after.y - before.y, 0.0, 0.003);
  EXPECT_NEAR(after.mass, 1.0, 1e-4);
}

TEST_F(FilterTest, PredictHandlesLargeMotionsInTheHeadingFrame) {
  auto f = HistogramFilter::Create(*table_, NoNoise(), &pool_);
  ASSERT_THAT(f, IsOk());
  // Facing +y (yaw 90 deg): body-frame forward 2.5 m and left 1 m is world
  // (-1, +2.5); then a 1.2 rad turn. Far beyond F3Loc's 0.3 m / 30 deg kernel.
  (*f)->ResetToPose({10.0, 8.0, kPi / 2}, 0.1, 0.02);
  const Moments before = Mean(**f);
  ASSERT_THAT((*f)->Predict({2.5, 1.0, 1.2}), IsOk());
  const Moments after = Mean(**f);
  EXPECT_NEAR(after.x - before.x, -1.0, 0.02);
  EXPECT_NEAR(after.y - before.y, 2.5, 0.02);
  EXPECT_NEAR(WrapAngle(after.yaw - before.yaw), 1.2, 0.02);
  EXPECT_NEAR(after.mass, 1.0, 1e-4);
}

TEST_F(FilterTest, MotionNoiseSpreadsTheBelief) {
  FilterOptions opt = NoNoise();
  opt.motion.sigma_xy_m = 0.3;
  auto f = HistogramFilter::Create(*table_, opt, &pool_);
  ASSERT_THAT(f, IsOk());
  (*f)->ResetToPose({10.0, 10.0, 0.0}, 0.05, 0.02);
  const double r_before = (*f)->Estimate().horizontal_radius_68_m;
  ASSERT_THAT((*f)->Predict({0.0, 0.0, 0.0}), IsOk());
  const PoseEstimate e = (*f)->Estimate();
  // A 2-D Gaussian holds 68% within 1.51 sigma; sigma^2 = 0.05^2 + 0.3^2.
  EXPECT_GT(e.horizontal_radius_68_m, r_before);
  EXPECT_NEAR(e.horizontal_radius_68_m, 1.51 * std::hypot(0.05, 0.3), 0.06);
  EXPECT_NEAR(std::sqrt(e.covariance(0, 0)), std::hypot(0.05, 0.3), 0.03);
}

TEST_F(FilterTest, StableOverThousandsOfSteps) {
  FilterOptions opt;
  auto f = HistogramFilter::Create(*table_, opt, &pool_);
  ASSERT_THAT(f, IsOk());
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, 1.0);
  LikelihoodVolume vol;
  const std::vector<double> bearings = EquiangularBearings(9, 0.15);
  Pose2 truth{5.0, 5.0, 0.3};
  for (int step = 0; step < 2000; ++step) {
    const Pose2 motion{0.05 + 0.02 * noise(rng), 0.01 * noise(rng), 0.05 * noise(rng)};
    Pose2 next = truth * motion;
    if (next.x < 1 || next.y < 1 || next.x > 19 || next.y > 19 ||
        !table_->IsFreeCell(static_cast<int>(next.x / 0.1), static_cast<int>(next.y / 0.1))) {
      next = truth * Pose2{0, 0, 1.0};  // turn away from the wall
    }
    ASSERT_THAT((*f)->Predict(RelativePose(truth, next)), IsOk());
    truth = next;
    Rays rays;
    rays.bearings = bearings;
    for (double b : bearings) {
      rays.ranges.push_back(CastRay(*map_, truth.translation(), truth.yaw + b, 10) +
                            0.05 * noise(rng));
      rays.ranges.back() = std::max(0.0, rays.ranges.back());
    }
    ASSERT_THAT(ComputeLikelihood(*table_, rays, {}, &vol, &pool_), IsOk());
    ASSERT_THAT((*f)->Update(vol), IsOk());
    if (step % 250 == 0 || step == 1999) {
      double sum = 0;
      for (float p : (*f)->DenseBelief()) {
        ASSERT_TRUE(std::isfinite(p));
        ASSERT_GE(p, 0.0f);
        sum += p;
      }
      EXPECT_NEAR(sum, 1.0, 1e-4) << "step " << step;
    }
  }
  const PoseEstimate e = (*f)->Estimate();
  EXPECT_LT(std::hypot(e.pose.x - truth.x, e.pose.y - truth.y), 0.3);
}

TEST_F(FilterTest, UniformStartIsConvergingWithFullEntropy) {
  auto f = HistogramFilter::Create(*table_, {}, &pool_);
  ASSERT_THAT(f, IsOk());
  const PoseEstimate e = (*f)->Estimate();
  EXPECT_EQ(e.status, TrackStatus::kConverging);
  const double expected = std::log(double(table_->num_free_cells()) * table_->num_headings());
  EXPECT_NEAR(e.entropy_nats, expected, 1e-3 * expected);
  EXPECT_GT(e.horizontal_radius_68_m, 5.0);
  EXPECT_GT(e.heading_accuracy_68_rad, 2.0);
}

TEST_F(FilterTest, RejectsBadInput) {
  auto f = HistogramFilter::Create(*table_, {}, &pool_);
  ASSERT_THAT(f, IsOk());
  EXPECT_THAT((*f)->Predict({std::nan(""), 0, 0}), StatusIs(absl::StatusCode::kInvalidArgument));
  EXPECT_THAT((*f)->Predict({1e6, 0, 0}), StatusIs(absl::StatusCode::kInvalidArgument));
  LikelihoodVolume wrong;
  EXPECT_THAT((*f)->Update(wrong), StatusIs(absl::StatusCode::kInvalidArgument));
  FilterOptions bad;
  bad.motion.sigma_xy_m = -1;
  EXPECT_THAT(HistogramFilter::Create(*table_, bad), StatusIs(absl::StatusCode::kInvalidArgument));
  bad = {};
  bad.lost_frames = 0;
  EXPECT_THAT(HistogramFilter::Create(*table_, bad), StatusIs(absl::StatusCode::kInvalidArgument));
}

TEST_F(FilterTest, RejectedRayUpdateLeavesTheBeliefUntouched) {
  auto f = HistogramFilter::Create(*table_, NoNoise(), &pool_);
  ASSERT_THAT(f, IsOk());
  Rays good;
  for (int k = 0; k < 8; ++k) {
    good.bearings.push_back(k * 0.3);
    good.ranges.push_back(2.0 + 0.1 * k);
  }
  ASSERT_THAT((*f)->UpdateWithRays(good, {}), IsOk());
  const std::vector<float> before = (*f)->DenseBelief();
  Rays mismatched = good;
  mismatched.ranges.pop_back();  // bearings and ranges differ in length
  EXPECT_THAT((*f)->UpdateWithRays(mismatched, {}), StatusIs(absl::StatusCode::kInvalidArgument));
  LikelihoodOptions bad;
  bad.scale = -1;
  EXPECT_THAT((*f)->UpdateWithRays(good, bad), StatusIs(absl::StatusCode::kInvalidArgument));
  EXPECT_EQ((*f)->DenseBelief(), before);
}

// The belief's mass beyond x = 'x_m' after walking 'steps' steps of 'step_m'
// along +x from (3, 1.5) in a corridor that a wall from x = 4 to 4 + 'wall_m'
// closes, with 'crossing' as the filter's option. Predict does not
// renormalise, so this is the share of the start's mass that got through
// (without an update in between, the deleted rest would make any survivor
// look like all of it).
double MassBeyondAfterWalkingThroughAWall(double wall_m, double step_m, int steps,
                                          const WallCrossingOptions& crossing, double x_m) {
  const Floorplan map = testing::MakeFloorplan(8.0, 3.0, 0.05, [&](double x, double y) {
    return x < 0.1 || y < 0.1 || x > 7.9 || y > 2.9 || (x >= 4.0 && x < 4.0 + wall_m);
  });
  absl::StatusOr<RayTable> table = RayTable::Build(map, {});
  if (!table.ok()) return -1;
  FilterOptions options;
  options.wall_crossing = crossing;
  options.uniform_floor = 0;
  auto f = HistogramFilter::Create(*table, options);
  if (!f.ok()) return -1;
  (*f)->ResetToPose({3.0, 1.5, 0.0}, 0.1, 0.02);
  for (int i = 0; i < steps; ++i) {
    if (!(*f)->Predict({step_m, 0.0, 0.0}).ok()) return -1;
  }
  const std::vector<float> belief = (*f)->DenseBelief();
  const int64_t n = table->num_cells();
  double beyond = 0;
  for (size_t i = 0; i < belief.size(); ++i) {
    const int64_t c = static_cast<int64_t>(i) % n;
    if (table->CellCentre(c % table->width(), c / table->width()).x() > x_m) beyond += belief[i];
  }
  return beyond;
}

TEST(FilterWallCrossingTest, MassFollowsTheCameraThroughAThinPlanWallOnlyWhenAllowed) {
  // Steps of 0.15 m never jump a 0.2 m wall: without crossing only the
  // blur's tail gets behind it (4 % here), the rest walks into the wall and
  // is deleted.
  const double closed = MassBeyondAfterWalkingThroughAWall(0.2, 0.15, 14, {}, 4.2);
  ASSERT_GE(closed, 0);
  EXPECT_LT(closed, 0.1);
  WallCrossingOptions open;
  open.crossing_probability = 0.5;
  const double crossed = MassBeyondAfterWalkingThroughAWall(0.2, 0.15, 14, open, 4.2);
  EXPECT_GT(crossed, 0.35);
  EXPECT_GT(crossed, 5 * closed);
  // A wall thicker than max_wall_m (0.3 m) is left as it was, even at
  // probability 1.
  open.crossing_probability = 1.0;
  const double thick_open = MassBeyondAfterWalkingThroughAWall(0.5, 0.15, 14, open, 4.5);
  const double thick_closed = MassBeyondAfterWalkingThroughAWall(0.5, 0.15, 14, {}, 4.5);
  ASSERT_GE(thick_closed, 0);
  EXPECT_NEAR(thick_open, thick_closed, 1e-9);
}

TEST(FilterWallCrossingTest, OptionsAreValidated) {
  FilterOptions o;
  o.wall_crossing.crossing_probability = 1.5;
  absl::Status s = o.Validate();
  EXPECT_THAT(s, StatusIs(absl::StatusCode::kInvalidArgument));
  EXPECT_THAT(std::string(s.message()), ::testing::HasSubstr("wall_crossing.crossing_probability"));
  o.wall_crossing.crossing_probability = 0.2;
  o.wall_crossing.max_wall_m = 0;
  s = o.Validate();
  EXPECT_THAT(s, StatusIs(absl::StatusCode::kInvalidArgument));
  EXPECT_THAT(std::string(s.message()), ::testing::HasSubstr("wall_crossing.max_wall_m"));
}

TEST_F(FilterTest, TwoEqualHypothesesAreAmbiguous) {
  auto f = HistogramFilter::Create(*table_, {}, &pool_);
  ASSERT_THAT(f, IsOk());
  // A likelihood with two equal peaks 8 m apart.
  LikelihoodVolume vol;
  vol.width = table_->width();
  vol.height = table_->height();
  vol.num_headings = table_->num_headings();
  vol.log_likelihood.assign(table_->num_cells() * vol.num_headings, -50.0f);
  for (int cx : {60, 140}) {
    vol.log_likelihood[static_cast<size_t>(100) * vol.width + cx] = 0.0f;
  }
  vol.max_log_likelihood = 0.0f;
  ASSERT_THAT((*f)->Update(vol), IsOk());
  const PoseEstimate e = (*f)->Estimate();
  EXPECT_EQ(e.status, TrackStatus::kAmbiguous);
  ASSERT_GE(e.modes.size(), 2u);
  EXPECT_NEAR(e.modes[0].mass, 0.5, 0.01);
  EXPECT_NEAR(e.modes[1].mass, 0.5, 0.01);
  EXPECT_NEAR(std::abs(e.modes[0].pose.x - e.modes[1].pose.x), 8.0, 0.11);
}

}  // namespace
}  // namespace floc::core
