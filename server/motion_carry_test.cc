#include "server/motion_carry.h"

#include <gtest/gtest.h>

namespace floc::server {
namespace {

Eigen::Isometry3d Step(double forward_m, double yaw_rad) {
  // Camera frame: z forward, y down; a turn left is a rotation about -y.
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = Eigen::AngleAxisd(yaw_rad, -Eigen::Vector3d::UnitY()).toRotationMatrix();
  t.translation() = Eigen::Vector3d(0, 0, forward_m);
  return t;
}

TEST(MotionCarryTest, NothingDroppedPassesTheFramesOwnMotion) {
  MotionCarry carry;
  const Eigen::Isometry3d a = Step(0.4, 0.1);
  ASSERT_TRUE(carry.Apply(a).has_value());
  EXPECT_TRUE(carry.Apply(a)->isApprox(a));
  EXPECT_FALSE(carry.Apply(std::nullopt).has_value());
  EXPECT_EQ(carry.dropped(), 0);
}

TEST(MotionCarryTest, DroppedFramesComposeIntoTheNextProcessedFrame) {
  MotionCarry carry;
  const Eigen::Isometry3d a = Step(0.5, 0.3), b = Step(0.2, -0.1), c = Step(0.7, 0.2);
  carry.Drop(a);
  carry.Drop(b);
  EXPECT_EQ(carry.dropped(), 2);
  const MotionCarry::Motion m = carry.Apply(c);
  ASSERT_TRUE(m.has_value());
  EXPECT_TRUE(m->isApprox(a * b * c, 1e-12));
  // Not the same as dropping the motion: the composed step is longer than c.
  EXPECT_GT(m->translation().norm(), c.translation().norm() + 0.5);
  carry.Clear();
  EXPECT_TRUE(carry.Apply(c)->isApprox(c));
}

TEST(MotionCarryTest, AMissingLinkMeansNoOdometry) {
  MotionCarry carry;
  carry.Drop(std::nullopt);
  EXPECT_FALSE(carry.Apply(Step(0.3, 0)).has_value());
  carry.Clear();
  carry.Drop(Step(0.3, 0));
  EXPECT_FALSE(carry.Apply(std::nullopt).has_value());
  carry.Drop(std::nullopt);
  carry.Drop(Step(0.3, 0));  // the chain stays broken until a frame is processed
  EXPECT_FALSE(carry.Apply(Step(0.3, 0)).has_value());
  carry.Clear();
  EXPECT_TRUE(carry.Apply(Step(0.3, 0)).has_value());
}

}  // namespace
}  // namespace floc::server
