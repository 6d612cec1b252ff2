// Domain matchers for floc tests: IsOk(), StatusIs(code), PoseNear(...).
// Frames: poses in metres and radians; heading differences are wrapped.
#ifndef FLOC_CORE_TESTING_MATCHERS_H_
#define FLOC_CORE_TESTING_MATCHERS_H_

#include <gmock/gmock.h>

#include <cmath>
#include <ostream>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/geometry.h"

namespace floc::core {

inline void PrintTo(const Pose2& p, std::ostream* os) {
  *os << "(x=" << p.x << ", y=" << p.y << ", yaw=" << p.yaw << ")";
}

namespace testing {

inline const absl::Status& GetStatus(const absl::Status& s) { return s; }
template <typename T>
const absl::Status& GetStatus(const absl::StatusOr<T>& s) {
  return s.status();
}

MATCHER(IsOk, "is OK") {
  const absl::Status& s = GetStatus(arg);
  if (!s.ok()) *result_listener << "status: " << s;
  return s.ok();
}

MATCHER_P(StatusIs, code, "has status code " + absl::StatusCodeToString(code)) {
  const absl::Status& s = GetStatus(arg);
  *result_listener << "status: " << s;
  return s.code() == code;
}

MATCHER_P3(PoseNear, expected, trans_tol_m, rot_tol_rad,
           "is within " + ::testing::PrintToString(trans_tol_m) + " m and " +
               ::testing::PrintToString(rot_tol_rad) + " rad of " +
               ::testing::PrintToString(expected)) {
  const double dt = std::hypot(arg.x - expected.x, arg.y - expected.y);
  const double dr = std::abs(WrapAngle(arg.yaw - expected.yaw));
  *result_listener << "translation error " << dt << " m, heading error " << dr << " rad";
  return dt <= trans_tol_m && dr <= rot_tol_rad;
}

}  // namespace testing
}  // namespace floc::core

#endif  // FLOC_CORE_TESTING_MATCHERS_H_
