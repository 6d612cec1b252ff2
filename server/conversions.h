// Proto <-> core conversions and the validation that goes with them. Each
// function that takes client input returns InvalidArgument (or
// ResourceExhausted for size limits) naming the offending field.
//
// Frames: see proto/floc/v1/types.proto. Poses are in the floorplan world
// frame (metres, x right, y up, yaw CCW from +x); cameras are OpenCV (x right,
// y down, z forward); the planar body frame is x forward, y left.
// Thread-safety: free functions, reentrant.
#ifndef FLOC_SERVER_CONVERSIONS_H_
#define FLOC_SERVER_CONVERSIONS_H_

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <optional>
#include <string>

#include "absl/status/statusor.h"
#include "core/filter.h"
#include "core/geometry.h"
#include "core/localizer.h"
#include "core/observation.h"
#include "core/ray_encoder.h"
#include "floc/v1/localization.pb.h"
#include "floc/v1/types.pb.h"
#include "server/frame.h"

namespace floc::server {

void ToProto(const core::Pose2& pose, v1::Pose2* out);
core::Pose2 FromProto(const v1::Pose2& pose);
// InvalidArgument naming 'field' when any component is not finite.
absl::StatusOr<core::Pose2> Pose2FromProto(const v1::Pose2& pose, const std::string& field);

v1::TrackStatus ToProto(core::TrackStatus status);

v1::ObservationModel ToProto(core::ObservationModel model);
// UNSPECIFIED -> unset (the encoder's default); InvalidArgument naming
// observation_model for values outside the enum.
absl::StatusOr<std::optional<core::ObservationModel>> ObservationModelFromProto(int value);

// Checks fx, fy > 0, sizes in (0, max_dimension], principal point inside.
absl::StatusOr<core::PinholeIntrinsics> IntrinsicsFromProto(const v1::CameraIntrinsics& in,
                                                            int max_dimension);
void ToProto(const core::PinholeIntrinsics& in, v1::CameraIntrinsics* out);

// Gravity in the camera frame; finite, |g| in [0.5, 1.5], within 60 degrees
// of the camera's +y (core::ValidateGravity). Returned normalised.
absl::StatusOr<Eigen::Vector3d> GravityFromProto(const v1::Vector3& g);

// T_prev_curr; translation finite, quaternion finite with | |q| - 1 | <= 1e-3.
absl::StatusOr<Eigen::Isometry3d> Pose3FromProto(const v1::Pose3& pose);

v1::ObservationKind ToProto(ObservationKind kind);
// InvalidArgument naming observation_kind unless DEPTH, RAYS or RGB.
absl::StatusOr<ObservationKind> ObservationKindFromProto(int value);

// Rays from the wire; at most 'max_rays'; then core::Rays::Validate().
absl::StatusOr<core::Rays> RaysFromProto(const v1::RayObservation& in, int max_rays);
void ToProto(const core::Rays& rays, v1::RayObservation* out);

// Fills pose, accuracy, status, modes and the core stage timings.
void ToProto(const core::PoseEstimate& estimate, v1::Estimate* out);
void ToProto(const core::StageTimings& timings, v1::StageTimings* out);

}  // namespace floc::server

#endif  // FLOC_SERVER_CONVERSIONS_H_
