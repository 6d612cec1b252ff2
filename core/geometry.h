// Planar geometry shared by every floc module.
//
// Frames and units, everywhere in floc: metres and radians; the floorplan's
// world frame has x right and y up; yaw is counter-clockwise from +x.
// Thread-safety: plain value types, safe to copy across threads.
#ifndef FLOC_CORE_GEOMETRY_H_
#define FLOC_CORE_GEOMETRY_H_

#include <Eigen/Core>
#include <cmath>
#include <numbers>

namespace floc::core {

inline constexpr double kPi = std::numbers::pi;
inline constexpr double kTwoPi = 2.0 * std::numbers::pi;

// Wraps an angle to [-pi, pi).
inline double WrapAngle(double a) {
  a = std::fmod(a + kPi, kTwoPi);
  if (a < 0) a += kTwoPi;
  return a - kPi;
}

// Wraps an angle to [0, 2 pi).
inline double WrapAnglePositive(double a) {
  a = std::fmod(a, kTwoPi);
  if (a < 0) a += kTwoPi;
  return a;
}

// A rigid motion of the plane: x, y in metres, yaw in radians (CCW from +x).
// As a pose it maps body coordinates to the parent frame: p_parent = R(yaw) p_body + t.
struct Pose2 {
  double x = 0.0;
  double y = 0.0;
  double yaw = 0.0;

  Eigen::Vector2d translation() const { return {x, y}; }

  // this * other: apply 'other' in this pose's body frame.
  Pose2 operator*(const Pose2& other) const {
    const double c = std::cos(yaw), s = std::sin(yaw);
    return {x + c * other.x - s * other.y, y + s * other.x + c * other.y,
            WrapAngle(yaw + other.yaw)};
  }
  Pose2 Inverse() const {
    const double c = std::cos(yaw), s = std::sin(yaw);
    return {-(c * x + s * y), -(-s * x + c * y), WrapAngle(-yaw)};
  }
  Eigen::Vector2d Apply(const Eigen::Vector2d& p) const {
    const double c = std::cos(yaw), s = std::sin(yaw);
    return {x + c * p.x() - s * p.y(), y + s * p.x() + c * p.y()};
  }
  bool IsFinite() const { return std::isfinite(x) && std::isfinite(y) && std::isfinite(yaw); }
};

// Relative motion between two poses: a^-1 * b, expressed in a's body frame.
inline Pose2 RelativePose(const Pose2& a, const Pose2& b) { return a.Inverse() * b; }

}  // namespace floc::core

#endif  // FLOC_CORE_GEOMETRY_H_
