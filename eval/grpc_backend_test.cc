#include "eval/grpc_backend.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>

namespace floc::eval {
namespace {

// Rotates camera-frame vector 'v' by the message's quaternion.
Eigen::Vector3d Rotate(const v1::Pose3& p, const Eigen::Vector3d& v) {
  const Eigen::Quaterniond q(p.rotation().w(), p.rotation().x(), p.rotation().y(),
                             p.rotation().z());
  return q * v;
}

TEST(GrpcBackendTest, PlanarMotionBecomesCameraFrameMotion) {
  // 1 m forward, 0.5 m to the left, turning 90 degrees left (CCW from above).
  const v1::Pose3 p = GrpcBackend::CameraMotion({1.0, 0.5, core::kPi / 2});
  // Forward is camera +z, left is camera -x, no vertical motion.
  EXPECT_NEAR(p.translation_m().z(), 1.0, 1e-12);
  EXPECT_NEAR(p.translation_m().x(), -0.5, 1e-12);
  EXPECT_NEAR(p.translation_m().y(), 0.0, 1e-12);
  // The new optical axis (current z) points to the previous frame's left (-x).
  const Eigen::Vector3d z = Rotate(p, {0, 0, 1});
  EXPECT_NEAR(z.x(), -1.0, 1e-12);
  EXPECT_NEAR(z.z(), 0.0, 1e-12);
  // Down stays down: the motion is planar.
  const Eigen::Vector3d y = Rotate(p, {0, 1, 0});
  EXPECT_NEAR(y.y(), 1.0, 1e-12);
  const double norm = std::hypot(p.rotation().w(), p.rotation().y());
  EXPECT_NEAR(norm, 1.0, 1e-12);
}

}  // namespace
}  // namespace floc::eval
