#include "server/conversions.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/gravity.h"

namespace floc::server {
namespace {

constexpr double kTol = 1e-9;

// T_prev_curr for a planar motion seen by cameras tilted by 'g_prev'/'g_curr'.
Eigen::Isometry3d CameraMotion(const core::Pose2& planar, const Eigen::Vector3d& g_prev,
                               const Eigen::Vector3d& g_curr) {
  const Eigen::Matrix3d up = core::UprightFromCamera(g_prev), uc = core::UprightFromCamera(g_curr);
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = up.transpose() * Eigen::AngleAxisd(-planar.yaw, Eigen::Vector3d::UnitY()) * uc;
  t.translation() = up.transpose() * Eigen::Vector3d(-planar.y, 0, planar.x);
  return t;
}

TEST(ConversionsTest, UprightForwardAndTurn) {
  const Eigen::Vector3d down(0, 1, 0);
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.translation() = Eigen::Vector3d(0, 0, 1.0);  // 1 m along the optical axis
  core::Pose2 p = ProjectMotionToFloor(t, down, down);
  EXPECT_NEAR(p.x, 1.0, kTol);
  EXPECT_NEAR(p.y, 0.0, kTol);
  EXPECT_NEAR(p.yaw, 0.0, kTol);
  // Turning left (CCW from above) = rotating about the camera's -y axis.
  t = Eigen::Isometry3d::Identity();
  t.linear() = Eigen::AngleAxisd(-0.3, Eigen::Vector3d::UnitY()).toRotationMatrix();
  t.translation() = Eigen::Vector3d(-0.2, 0, 0);  // camera -x = left
  p = ProjectMotionToFloor(t, down, down);
  EXPECT_NEAR(p.yaw, 0.3, kTol);
  EXPECT_NEAR(p.y, 0.2, kTol);
}

TEST(ConversionsTest, TiltedCamerasRoundTrip) {
  const core::Pose2 planar{0.4, -0.1, 0.25};
  const Eigen::Vector3d g1 = core::GravityFromRollPitch(0.1, -0.15);
  const Eigen::Vector3d g2 = core::GravityFromRollPitch(-0.05, 0.2);
  const core::Pose2 p = ProjectMotionToFloor(CameraMotion(planar, g1, g2), g1, g2);
  EXPECT_NEAR(p.x, planar.x, 1e-9);
  EXPECT_NEAR(p.y, planar.y, 1e-9);
  EXPECT_NEAR(p.yaw, planar.yaw, 1e-9);
}

TEST(ConversionsTest, Pose3Validation) {
  v1::Pose3 p;
  p.mutable_rotation()->set_w(1);
  EXPECT_TRUE(Pose3FromProto(p).ok());
  p.mutable_rotation()->set_w(0.5);
  EXPECT_EQ(Pose3FromProto(p).status().code(), absl::StatusCode::kInvalidArgument);
  p.mutable_rotation()->set_w(1);
  p.mutable_translation_m()->set_x(std::nan(""));
  EXPECT_EQ(Pose3FromProto(p).status().code(), absl::StatusCode::kInvalidArgument);
}

TEST(ConversionsTest, GravityValidation) {
  v1::Vector3 g;
  g.set_y(1.0);
  EXPECT_TRUE(GravityFromProto(g).ok());
  g.set_y(9.81);  // m/s^2, not unit
  EXPECT_EQ(GravityFromProto(g).status().code(), absl::StatusCode::kInvalidArgument);
  g.set_y(std::nan(""));
  EXPECT_EQ(GravityFromProto(g).status().code(), absl::StatusCode::kInvalidArgument);
}

TEST(ConversionsTest, IntrinsicsValidation) {
  v1::CameraIntrinsics k;
  k.set_fx(100), k.set_fy(100), k.set_cx(80), k.set_cy(60), k.set_width(160), k.set_height(120);
  EXPECT_TRUE(IntrinsicsFromProto(k, 4096).ok());
  EXPECT_EQ(IntrinsicsFromProto(k, 100).status().code(), absl::StatusCode::kResourceExhausted);
  k.set_cx(500);
  EXPECT_EQ(IntrinsicsFromProto(k, 4096).status().code(), absl::StatusCode::kInvalidArgument);
}

TEST(ConversionsTest, RaysValidation) {
  v1::RayObservation r;
  r.add_bearings_rad(0.1);
  r.add_ranges_m(2.0);
  EXPECT_TRUE(RaysFromProto(r, 10).ok());
  r.add_bearings_rad(0.2);
  EXPECT_EQ(RaysFromProto(r, 10).status().code(), absl::StatusCode::kInvalidArgument);
  r.add_ranges_m(2.0);
  EXPECT_EQ(RaysFromProto(r, 1).status().code(), absl::StatusCode::kResourceExhausted);
}

}  // namespace
}  // namespace floc::server
