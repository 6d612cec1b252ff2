#include "server/motion_carry.h"

namespace floc::server {

MotionCarry::Motion MotionCarry::Apply(const Motion& own) const {
  if (dropped_ == 0) return own;
  if (!carried_.has_value() || !own.has_value()) return std::nullopt;
  return Eigen::Isometry3d(*carried_ * *own);
}

void MotionCarry::Drop(const Motion& own) {
  carried_ = Apply(own);
  ++dropped_;
}

void MotionCarry::Clear() {
  dropped_ = 0;
  carried_.reset();
}

}  // namespace floc::server
