// Scale calibration on a walk through a hand-made building whose plan states
// a resolution 20 % off (and an exact one).
#include "core/scale_calibration.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <random>

#include "core/ray_caster.h"
#include "core/testing/test_maps.h"

namespace floc::core {
namespace {

// A ~50 m walk through free space with metric rays (40 over 90 deg, cast in
// the true building) and the metric motion between frames.
struct Walk {
  std::vector<Rays> rays;
  std::vector<Pose2> motion;  // motion[i]: frame i-1 -> i (motion[0] unused)
};

// Rays with nothing within 'sensor_range_m' are invalid (no return), as a
// depth sensor reports them; 'noise_m' is Gaussian range noise.
Walk MakeWalk(const Floorplan& truth, double length_m, uint32_t seed, double sensor_range_m = 10.0,
              double noise_m = 0.0) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  std::normal_distribution<double> noise(0.0, noise_m > 0 ? noise_m : 1.0);
  auto clearance = [&](double x, double y) {
    double best = 1e9;
    for (int k = 0; k < 16; ++k)
      best = std::min(best, CastRay(truth, {x, y}, k * kTwoPi / 16, 2.0));
    return best;
  };
  Pose2 pose{2.0, 2.0, 0.3};
  while (clearance(pose.x, pose.y) < 0.4) pose.x += 0.1;
  Walk walk;
  Pose2 prev = pose;
  double travelled = 0;
  while (travelled < length_m) {
    Rays r;
    for (int k = 0; k < 40; ++k) {
      const double b = (k - 19.5) / 39.0 * (kPi / 2);
      r.bearings.push_back(b);
      const double range = CastRay(truth, pose.translation(), pose.yaw + b, sensor_range_m);
      r.valid.push_back(range < sensor_range_m - 1e-6 ? 1 : 0);
      r.ranges.push_back(noise_m > 0 ? std::max(0.05, range + noise_m * noise(rng)) : range);
    }
    if (std::find(r.valid.begin(), r.valid.end(), 1) == r.valid.end()) r.valid.clear();
    walk.rays.push_back(std::move(r));
    walk.motion.push_back(RelativePose(prev, pose));
    prev = pose;
    // Step 0.4 m ahead, turning away from walls.
    for (int tries = 0; tries < 50; ++tries) {
      const double yaw = pose.yaw + (tries == 0 ? 0.2 * (u(rng) - 0.5) : kTwoPi * u(rng));
      const Pose2 next{pose.x + 0.4 * std::cos(yaw), pose.y + 0.4 * std::sin(yaw), WrapAngle(yaw)};
      if (clearance(next.x, next.y) >= 0.4) {
        pose = next;
        break;
      }
    }
    travelled += std::hypot(pose.x - prev.x, pose.y - prev.y);
  }
  return walk;
}

// As a session does: the calibrator builds its own longer-range table from
// the plan, the session's 10 m table being too short.
ScaleEstimate Calibrate(const Floorplan& plan, const Walk& walk) {
  auto table = RayTable::Build(plan, {});
  EXPECT_TRUE(table.ok());
  auto cal = ScaleCalibrator::Create(plan, *table, {});
  EXPECT_TRUE(cal.ok()) << cal.status();
  for (size_t i = 0; i < walk.rays.size(); ++i)
    EXPECT_TRUE((*cal)->Step(walk.rays[i], walk.motion[i]).ok());
  return (*cal)->Estimate();
}

TEST(ScaleCalibrationTest, RecoversAPlanScaleOffBy20PercentWithin3Percent) {
  const Floorplan truth = testing::MakeMultiRoom(0.05);
  const Walk walk = MakeWalk(truth, 50.0, 7);
  // The plan: the same pixels at a stated resolution 1 / 1.2 of the truth
  // (the building is 1.2 x what the plan says).
  auto plan = Floorplan::FromImage(truth.ToImage(), 0.05 / 1.2, {}, true);
  ASSERT_TRUE(plan.ok());
  const ScaleEstimate e = Calibrate(*plan, walk);
  EXPECT_GE(e.travelled_m, 49.0);
  std::printf("scale %.4f [%.3f, %.3f] over %d frames, %.1f m\n", e.scale, e.interval_low,
              e.interval_high, e.frames, e.travelled_m);
  EXPECT_NEAR(e.scale, 1.2, 1.2 * 0.03);
  EXPECT_TRUE(e.resolved);
  EXPECT_LE(e.interval_low, e.scale);
  EXPECT_GE(e.interval_high, e.scale);
}

TEST(ScaleCalibrationTest, AnExactPlanCalibratesToOne) {
  const Floorplan truth = testing::MakeMultiRoom(0.05);
  const ScaleEstimate e = Calibrate(truth, MakeWalk(truth, 50.0, 11));
  EXPECT_NEAR(e.scale, 1.0, 0.03);
  EXPECT_TRUE(e.resolved);
}

// An open hall: most walls are beyond the 7.1 m a 10 m table keeps
// unclipped at the smallest scale, so the calibration needs its own table.
TEST(ScaleCalibrationTest, AnOpenHallCalibratesWithItsOwnLongerTable) {
  const Floorplan truth = testing::MakeRandomBoxes(17, 0.1, 4, 3);
  const Walk walk = MakeWalk(truth, 40.0, 5, 15.0);
  auto plan = Floorplan::FromImage(truth.ToImage(), 0.1 / 1.2, {}, true);
  ASSERT_TRUE(plan.ok());
  auto short_table = RayTable::Build(*plan, {});
  ASSERT_TRUE(short_table.ok());
  EXPECT_GT(ScaleCalibrator::TableBytesFor(*plan, *short_table, {}), 0);
  const RayTableOptions long_options = CalibrationTableOptions({}, {});
  EXPECT_NEAR(long_options.max_range_m, 15.0 / (0.95 * 0.75), 1e-9);
  auto long_table = RayTable::Build(*plan, long_options);
  ASSERT_TRUE(long_table.ok());
  EXPECT_EQ(ScaleCalibrator::TableBytesFor(*plan, *long_table, {}), 0);

  const ScaleEstimate e = Calibrate(*plan, walk);
  std::printf("open hall: scale %.4f [%.3f, %.3f]%s\n", e.scale, e.interval_low, e.interval_high,
              e.resolved ? " resolved" : "");
  EXPECT_NEAR(e.scale, 1.2, 1.2 * 0.03);
  EXPECT_TRUE(e.resolved);
}

// Noisy metric rays (0.5 m; learned ones err 0.3 m at the median): every hypothesis charges the
// residuals per metric metre, so noise does not favour the larger scales.
TEST(ScaleCalibrationTest, NoisyRaysDoNotPullTheScaleUp) {
  const Floorplan truth = testing::MakeMultiRoom(0.05);
  const ScaleEstimate e = Calibrate(truth, MakeWalk(truth, 50.0, 11, 10.0, 0.5));
  std::printf("noisy rays, exact plan: scale %.4f [%.3f, %.3f]%s\n", e.scale, e.interval_low,
              e.interval_high, e.resolved ? " resolved" : "");
  EXPECT_NEAR(e.scale, 1.0, 0.03);
}

TEST(ScaleCalibrationTest, RejectsBadInputWithoutChangingState) {
  const Floorplan truth = testing::MakeSingleRoom(6, 4, 0.05);
  auto table = RayTable::Build(truth, {});
  ASSERT_TRUE(table.ok());
  ScaleCalibrationOptions bad;
  bad.min_scale = 2, bad.max_scale = 1;
  EXPECT_FALSE(ScaleCalibrator::Create(*table, bad).ok());
  ScaleCalibrationOptions short_rays;
  short_rays.max_ray_range_m = 0.5;
  EXPECT_FALSE(ScaleCalibrator::Create(truth, *table, short_rays).ok());
  auto cal = ScaleCalibrator::Create(*table, {});
  ASSERT_TRUE(cal.ok());
  Rays empty;
  EXPECT_FALSE((*cal)->Step(empty, {}).ok());
  EXPECT_EQ((*cal)->Estimate().frames, 0);
  Rays one;
  one.bearings = {0.0};
  one.ranges = {2.0};
  ASSERT_TRUE((*cal)->Step(one, {}).ok());
  EXPECT_FALSE((*cal)->Step(one, {1e6, 0, 0}).ok());
  EXPECT_EQ((*cal)->Estimate().frames, 1);
}

}  // namespace
}  // namespace floc::core
