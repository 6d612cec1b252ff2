// Gravity alignment: removing a camera's roll and pitch so that image columns
// become vertical planes through the camera centre (what ray prediction and
// F3Loc's networks assume), and depth images -> planar rays.
//
// Frames. Camera frame: x right, y down, z forward (OpenCV). 'gravity' is the
// direction of gravity (pointing DOWN, towards the floor) expressed in the
// camera frame, as a phone's accelerometer-derived gravity vector is; any
// positive length, normalised internally. The upright camera frame shares the
// camera centre and yaw, with y along gravity. An upright camera has gravity
// (0, 1, 0).
// Thread-safety: free functions, reentrant.
#ifndef FLOC_CORE_GRAVITY_H_
#define FLOC_CORE_GRAVITY_H_

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/core/mat.hpp>

#include "absl/status/statusor.h"
#include "core/geometry.h"
#include "core/observation.h"

namespace floc::core {

// Checks that 'gravity' is finite, has length in [0.5, 1.5] (a unit vector
// with sensor noise; m/s^2 vectors must be divided by 9.81 first) and is
// within 60 degrees of the camera's +y (image down) axis.
absl::Status ValidateGravity(const Eigen::Vector3d& gravity);

// The rotation R_upright_camera: p_upright = R * p_camera, equal to
// Rx(pitch) * Rz(roll) for the roll and pitch of 'gravity' (see below), so
// that the camera's yaw is the yaw of its upright frame, as in F3Loc.
Eigen::Matrix3d UprightFromCamera(const Eigen::Vector3d& gravity);

// The camera orientation floc uses everywhere (renderer, datasets, server):
// p_upright = Rx(pitch) * Rz(roll) * p_camera, i.e. an upright camera is
// rolled by 'roll' about its optical axis (positive turns the camera's x
// axis, image right, towards the floor) and then pitched by 'pitch' about its
// x axis (positive looks up). Its gravity is
// (sin(roll) cos(pitch), cos(roll) cos(pitch), -sin(pitch)).
Eigen::Vector3d GravityFromRollPitch(double roll_rad, double pitch_rad);
// Inverse of GravityFromRollPitch (for a unit or near-unit gravity).
void RollPitchFromGravity(const Eigen::Vector3d& gravity, double* roll_rad, double* pitch_rad);

// Camera motion <-> planar motion on the floor. 'prev_from_curr' is the
// current camera's pose in the previous camera's frame (OpenCV camera frames,
// metres), as a phone's VIO reports it. Both cameras are rotated upright with
// their gravity vectors; the planar body frame is x forward (upright z),
// y left (upright -x), yaw CCW seen from above (a rotation by -yaw about the
// upright y axis). ProjectMotionToFloor drops what is not planar (height
// change, residual tilt); CameraMotionFromFloor is its exact inverse for a
// planar motion (used by clients and tests that synthesise VIO poses).
Pose2 ProjectMotionToFloor(const Eigen::Isometry3d& prev_from_curr,
                           const Eigen::Vector3d& gravity_prev,
                           const Eigen::Vector3d& gravity_curr);
Eigen::Isometry3d CameraMotionFromFloor(const Pose2& planar, const Eigen::Vector3d& gravity_prev,
                                        const Eigen::Vector3d& gravity_curr);

// Warps an image into the upright camera with the homography K R K^-1 (same
// intrinsics). Bilinear for 'interpolate_linear', else nearest (for depth or
// ids). 'valid_mask' (optional) receives 255 where the output saw the input.
absl::StatusOr<cv::Mat> GravityAlignImage(const cv::Mat& image, const PinholeIntrinsics& intrinsics,
                                          const Eigen::Vector3d& gravity, bool interpolate_linear,
                                          cv::Mat* valid_mask = nullptr);

struct DepthToRaysOptions {
  // Each ray collects the pixels whose upright bearing lies in a thin strip
  // around it. Within a strip the range is this quantile of the
  // horizontal distances: walls are the farthest surface in a vertical slice
  // (floor, ceiling and furniture lie in front), so a high quantile recovers
  // the wall behind low furniture while ignoring a few outliers.
  double range_quantile = 0.98;
  int min_pixels_per_ray = 4;
  double min_depth_m = 0.05;
  double max_depth_m = 30.0;
  // Half width of each ray's vertical strip, radians; 0 = 0.75 pixel
  // (0.75 / fx), capped at half the smallest bearing spacing. Narrow strips
  // keep the range bias of oblique walls small (range varies across a strip).
  double strip_half_width_rad = 0.0;
  int pixel_stride = 1;  // use every n-th row and column
  absl::Status Validate() const;
};

// A metric depth image (CV_32F metres, or CV_16U millimetres with 0 = no
// depth; z-depth along the optical axis) + intrinsics + gravity -> planar rays
// at 'bearings' (upright-frame bearings, image left positive). Rays with too
// few pixels are marked invalid.
absl::StatusOr<Rays> RaysFromDepthImage(const cv::Mat& depth, const PinholeIntrinsics& intrinsics,
                                        const Eigen::Vector3d& gravity,
                                        const std::vector<double>& bearings,
                                        const DepthToRaysOptions& options = {});

}  // namespace floc::core

#endif  // FLOC_CORE_GRAVITY_H_
