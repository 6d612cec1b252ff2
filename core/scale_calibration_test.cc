// Scale calibration on a walk through a hand-made building whose plan states
// a resolution 20 % off (and an exact one).
#include "core/scale_calibration.h"

#include <gtest/gtest.h>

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

Walk MakeWalk(const Floorplan& truth, double length_m, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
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
      r.ranges.push_back(CastRay(truth, pose.translation(), pose.yaw + b, 10.0));
    }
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

ScaleEstimate Calibrate(const Floorplan& plan, const Walk& walk) {
  auto table = RayTable::Build(plan, {});
  EXPECT_TRUE(table.ok());
  auto cal = ScaleCalibrator::Create(*table, {});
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

TEST(ScaleCalibrationTest, RejectsBadInputWithoutChangingState) {
  const Floorplan truth = testing::MakeSingleRoom(6, 4, 0.05);
  auto table = RayTable::Build(truth, {});
  ASSERT_TRUE(table.ok());
  ScaleCalibrationOptions bad;
  bad.min_scale = 2, bad.max_scale = 1;
  EXPECT_FALSE(ScaleCalibrator::Create(*table, bad).ok());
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
