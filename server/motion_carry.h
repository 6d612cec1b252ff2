// MotionCarry: keeps the client's odometry whole across frames the server
// drops under overload (Localize answers them FRAME_DISPOSITION_DROPPED_BUSY
// without showing them to the session).
//
// Frames: relative poses are T_prev_curr, the pose of a frame's camera in the
// previous frame's camera frame (camera x right, y down, z forward; metres),
// as in floc.v1.Frame.relative_pose. Composing them in 3D before the session
// projects the result onto the floor with the two processed frames' gravity
// is exact: the session sees the motion between the frames it processed.
//
// Thread-safety: none; one instance per stream, used under the stream's lock.
#ifndef FLOC_SERVER_MOTION_CARRY_H_
#define FLOC_SERVER_MOTION_CARRY_H_

#include <Eigen/Geometry>
#include <optional>

namespace floc::server {

class MotionCarry {
 public:
  using Motion = std::optional<Eigen::Isometry3d>;  // nullopt = no odometry

  // The relative pose to hand the session for a frame whose own relative
  // pose is 'own' (relative to the frame just before it, dropped or not):
  // 'own' itself when nothing was dropped since the last processed frame,
  // the dropped frames' motion composed with it otherwise, and nullopt when
  // any link of that chain had no odometry.
  Motion Apply(const Motion& own) const;
  // The frame with relative pose 'own' was dropped: remember its motion.
  void Drop(const Motion& own);
  // The last frame was processed: nothing is carried any more.
  void Clear();
  // Frames dropped since the last processed one.
  int dropped() const { return dropped_; }

 private:
  int dropped_ = 0;
  Motion carried_;  // T_processed_lastdropped; meaningful when dropped_ > 0
};

}  // namespace floc::server

#endif  // FLOC_SERVER_MOTION_CARRY_H_
