// Turns frames of an F3Loc-format dataset scene (sim/dataset_f3loc.h, as
// floc-synth writes them) into floc.v1 Frames: the depth PNG as stored
// (16-bit millimetres), the RGB image file as stored (PNG/JPEG, for the
// server's learned encoder), or rays from the depth40 columns; the camera's
// gravity; and the VIO motion since the previous frame, rebuilt as the SE(3)
// camera motion a phone would report (T_prev_curr, OpenCV camera frames)
// from the planar odometry and the two frames' gravity.
// Frames: world poses in metres / radians, x right, y up, yaw CCW from +x.
// Thread-safety: free functions, reentrant.
#ifndef FLOC_SDK_DATASET_FRAMES_H_
#define FLOC_SDK_DATASET_FRAMES_H_

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <optional>

#include "absl/status/statusor.h"
#include "core/geometry.h"
#include "floc/v1/localization.pb.h"
#include "sim/dataset_f3loc.h"

namespace floc::sdk {

// T_prev_curr (metres, OpenCV camera frames) as the wire's Pose3; the planar
// motions clients synthesise come from core::CameraMotionFromFloor.
void ToProto(const Eigen::Isometry3d& pose, v1::Pose3* out);

struct FrameBuildOptions {
  v1::ObservationKind kind = v1::OBSERVATION_KIND_DEPTH;
  bool use_odometry = true;
};

// Builds frame 'index' of 'scene' with sequence number index + 1. Depth
// needs the scene's depth/ images, RGB its rgb/ images; rays need depth40
// columns.
absl::StatusOr<v1::Frame> BuildFrame(const sim::F3LocScene& scene, size_t index,
                                     const FrameBuildOptions& options);

}  // namespace floc::sdk

#endif  // FLOC_SDK_DATASET_FRAMES_H_
