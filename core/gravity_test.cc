#include "core/gravity.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include "core/geometry.h"
#include "core/testing/matchers.h"

namespace floc::core {
namespace {

using ::floc::core::testing::IsOk;
using ::floc::core::testing::PoseNear;
using ::floc::core::testing::StatusIs;

constexpr double kDeg = kPi / 180.0;

TEST(GravityTest, UprightRotationMapsGravityDownAndRoundTrips) {
  for (double roll : {-0.3, 0.0, 0.1, 0.25}) {
    for (double pitch : {-0.3, 0.0, 0.2}) {
      const Eigen::Vector3d g = GravityFromRollPitch(roll, pitch);
      EXPECT_NEAR(g.norm(), 1.0, 1e-12);
      const Eigen::Matrix3d R = UprightFromCamera(g);
      EXPECT_TRUE((R * g).isApprox(Eigen::Vector3d(0, 1, 0), 1e-9));
      double r2 = 0, p2 = 0;
      RollPitchFromGravity(g, &r2, &p2);
      EXPECT_NEAR(r2, roll, 1e-12);
      EXPECT_NEAR(p2, pitch, 1e-12);
    }
  }
  // Positive pitch looks up: the optical axis gains an upward (-y) component.
  const Eigen::Vector3d axis =
      UprightFromCamera(GravityFromRollPitch(0, 0.2)) * Eigen::Vector3d::UnitZ();
  EXPECT_LT(axis.y(), 0);
}

TEST(GravityTest, ValidatesGravity) {
  EXPECT_THAT(ValidateGravity({0, 1, 0}), IsOk());
  EXPECT_THAT(ValidateGravity({0, 9.81, 0}), StatusIs(absl::StatusCode::kInvalidArgument));
  EXPECT_THAT(ValidateGravity({0, std::nan(""), 0}), StatusIs(absl::StatusCode::kInvalidArgument));
  EXPECT_THAT(ValidateGravity({0, 0, 1}), StatusIs(absl::StatusCode::kInvalidArgument));
  EXPECT_THAT(ValidateGravity({0, 0, 0}), StatusIs(absl::StatusCode::kInvalidArgument));
}

// Analytic depth image of a camera facing a wall 'd' metres ahead (upright
// frame: wall plane z = d), floor 1.5 m below and ceiling 1.0 m above the
// camera, seen with 'roll' and 'pitch'.
cv::Mat WallDepth(const PinholeIntrinsics& k, double d, double roll, double pitch) {
  const Eigen::Matrix3d R = UprightFromCamera(GravityFromRollPitch(roll, pitch));
  cv::Mat depth(k.height, k.width, CV_32F);
  for (int v = 0; v < k.height; ++v) {
    for (int u = 0; u < k.width; ++u) {
      const Eigen::Vector3d ray_c((u + 0.5 - k.cx) / k.fx, (v + 0.5 - k.cy) / k.fy, 1.0);
      const Eigen::Vector3d ray_u = R * ray_c;
      double t = ray_u.z() > 0 ? d / ray_u.z() : 1e9;
      if (ray_u.y() > 0) t = std::min(t, 1.5 / ray_u.y());
      if (ray_u.y() < 0) t = std::min(t, -1.0 / ray_u.y());
      depth.at<float>(v, u) = static_cast<float>(t);  // z-depth = t (ray_c.z = 1)
    }
  }
  return depth;
}

TEST(GravityTest, DepthImageGivesWallRangesDespiteRollAndPitch) {
  const auto k = PinholeIntrinsics::FromHorizontalFov(160, 120, 90 * kDeg);
  const std::vector<double> bearings = EquiangularBearings(7, 10 * kDeg);
  for (auto [roll, pitch] : {std::pair{0.0, 0.0}, {0.15, -0.1}, {-0.2, 0.15}}) {
    auto rays = RaysFromDepthImage(WallDepth(k, 3.0, roll, pitch), k,
                                   GravityFromRollPitch(roll, pitch), bearings);
    ASSERT_THAT(rays, IsOk());
    for (size_t i = 0; i < bearings.size(); ++i) {
      ASSERT_TRUE(rays->is_valid(i)) << i;
      EXPECT_NEAR(rays->ranges[i], 3.0 / std::cos(bearings[i]), 0.03)
          << "roll " << roll << " pitch " << pitch << " ray " << i;
    }
  }
}

TEST(GravityTest, MillimetreDepthAndBadInputs) {
  const auto k = PinholeIntrinsics::FromHorizontalFov(80, 60, 90 * kDeg);
  cv::Mat mm;
  WallDepth(k, 2.0, 0, 0).convertTo(mm, CV_16U, 1000.0);
  auto rays = RaysFromDepthImage(mm, k, {0, 1, 0}, {0.0});
  ASSERT_THAT(rays, IsOk());
  EXPECT_NEAR(rays->ranges[0], 2.0, 0.01);
  EXPECT_THAT(RaysFromDepthImage(cv::Mat(10, 10, CV_32F), k, {0, 1, 0}, {0.0}),
              StatusIs(absl::StatusCode::kInvalidArgument));
  EXPECT_THAT(RaysFromDepthImage(mm, k, {0, 1, 0}, {2.0}),
              StatusIs(absl::StatusCode::kInvalidArgument));
  cv::Mat rgb(60, 80, CV_8UC3);
  EXPECT_THAT(RaysFromDepthImage(rgb, k, {0, 1, 0}, {0.0}),
              StatusIs(absl::StatusCode::kInvalidArgument));
}

TEST(GravityTest, AlignedImageMatchesUprightView) {
  // A vertical stripe pattern on the wall: after alignment the stripes are
  // vertical again, so each column of the aligned image is constant where
  // valid.
  const auto k = PinholeIntrinsics::FromHorizontalFov(160, 120, 80 * kDeg);
  const double roll = 0.12, pitch = -0.08;
  const Eigen::Matrix3d R = UprightFromCamera(GravityFromRollPitch(roll, pitch));
  cv::Mat img(k.height, k.width, CV_8U);
  for (int v = 0; v < k.height; ++v) {
    for (int u = 0; u < k.width; ++u) {
      const Eigen::Vector3d r =
          R * Eigen::Vector3d((u + 0.5 - k.cx) / k.fx, (v + 0.5 - k.cy) / k.fy, 1);
      const double x_on_wall = r.x() / r.z();  // upright image x / f
      img.at<uint8_t>(v, u) =
          static_cast<uint8_t>(std::fmod(std::floor(x_on_wall * 20 + 100), 2) * 255);
    }
  }
  cv::Mat mask;
  auto aligned = GravityAlignImage(img, k, GravityFromRollPitch(roll, pitch), false, &mask);
  ASSERT_THAT(aligned, IsOk());
  int mismatches = 0, checked = 0;
  for (int u = 0; u < k.width; ++u) {
    const double x = (u + 0.5 - k.cx) / k.fx;
    const uint8_t expected = static_cast<uint8_t>(std::fmod(std::floor(x * 20 + 100), 2) * 255);
    // Skip columns right at a stripe edge (nearest-neighbour sampling).
    if (std::abs(x * 20 - std::round(x * 20)) < 0.15) continue;
    for (int v = 0; v < k.height; ++v) {
      if (!mask.at<uint8_t>(v, u)) continue;
      ++checked;
      mismatches += aligned->at<uint8_t>(v, u) != expected;
    }
  }
  EXPECT_GT(checked, 5000);
  EXPECT_LT(mismatches, checked / 100);
}

TEST(FloorMotionTest, UprightForwardAndTurn) {
  const Eigen::Vector3d down(0, 1, 0);
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.translation() = Eigen::Vector3d(0, 0, 1.0);  // 1 m along the optical axis
  Pose2 p = ProjectMotionToFloor(t, down, down);
  EXPECT_THAT(p, PoseNear(Pose2{1.0, 0.0, 0.0}, 1e-12, 1e-12));
  // Turning left (CCW from above) = rotating about the camera's -y axis;
  // camera -x is left.
  t = Eigen::Isometry3d::Identity();
  t.linear() = Eigen::AngleAxisd(-0.3, Eigen::Vector3d::UnitY()).toRotationMatrix();
  t.translation() = Eigen::Vector3d(-0.2, 0, 0);
  p = ProjectMotionToFloor(t, down, down);
  EXPECT_THAT(p, PoseNear(Pose2{0.0, 0.2, 0.3}, 1e-12, 1e-12));
}

TEST(FloorMotionTest, CameraMotionFromFloorIsTheExactInverseForTiltedCameras) {
  const Eigen::Vector3d g1 = GravityFromRollPitch(0.1, -0.15);
  const Eigen::Vector3d g2 = GravityFromRollPitch(-0.05, 0.2);
  for (const Pose2& planar : {Pose2{0.4, -0.1, 0.25}, Pose2{-1.2, 0.7, -2.9}, Pose2{0, 0, 3.1}}) {
    const Eigen::Isometry3d t = CameraMotionFromFloor(planar, g1, g2);
    EXPECT_THAT(ProjectMotionToFloor(t, g1, g2), PoseNear(planar, 1e-9, 1e-9));
    // The camera motion keeps the floor level: the upright cameras' down
    // axes agree, and the upright translation has no vertical part.
    const Eigen::Matrix3d r =
        UprightFromCamera(g1) * t.linear() * UprightFromCamera(g2).transpose();
    EXPECT_NEAR((r * Eigen::Vector3d::UnitY() - Eigen::Vector3d::UnitY()).norm(), 0.0, 1e-12);
    EXPECT_NEAR((UprightFromCamera(g1) * t.translation()).y(), 0.0, 1e-12);
  }
  // An upright camera's motion is planar in the camera frame itself.
  const Eigen::Vector3d up(0, 1, 0);
  const Eigen::Isometry3d u = CameraMotionFromFloor({1.0, 0.5, kPi / 2}, up, up);
  EXPECT_NEAR((u.translation() - Eigen::Vector3d(-0.5, 0, 1.0)).norm(), 0.0, 1e-12);
  EXPECT_NEAR((u.linear() * Eigen::Vector3d::UnitZ() - Eigen::Vector3d(-1, 0, 0)).norm(), 0.0,
              1e-12);
}

TEST(FloorMotionTest, ProjectionDropsHeightChangeAndKeepsPlanarPart) {
  const Eigen::Vector3d g = GravityFromRollPitch(0.05, 0.1);
  Eigen::Isometry3d t = CameraMotionFromFloor({0.3, 0.1, 0.2}, g, g);
  // Step up 0.2 m (against gravity, i.e. camera -g).
  t.translation() += -0.2 * g.normalized();
  EXPECT_THAT(ProjectMotionToFloor(t, g, g), PoseNear(Pose2{0.3, 0.1, 0.2}, 1e-9, 1e-9));
}

}  // namespace
}  // namespace floc::core
