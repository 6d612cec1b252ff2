#include "server/conversions.h"

#include <cmath>
#include <string>

#include "absl/strings/str_cat.h"
#include "core/gravity.h"

namespace floc::server {
namespace {

bool Finite(double v) { return std::isfinite(v); }

}  // namespace

void ToProto(const core::Pose2& pose, v1::Pose2* out) {
  out->set_x_m(pose.x);
  out->set_y_m(pose.y);
  out->set_yaw_rad(pose.yaw);
}

core::Pose2 FromProto(const v1::Pose2& pose) { return {pose.x_m(), pose.y_m(), pose.yaw_rad()}; }

absl::StatusOr<core::Pose2> Pose2FromProto(const v1::Pose2& pose, const std::string& field) {
  if (!Finite(pose.x_m()) || !Finite(pose.y_m()) || !Finite(pose.yaw_rad())) {
    return absl::InvalidArgumentError(absl::StrCat(field, ": x_m, y_m and yaw_rad must be finite"));
  }
  return core::Pose2{pose.x_m(), pose.y_m(), core::WrapAngle(pose.yaw_rad())};
}

v1::TrackStatus ToProto(core::TrackStatus status) {
  switch (status) {
    case core::TrackStatus::kConverging:
      return v1::TRACK_STATUS_CONVERGING;
    case core::TrackStatus::kAmbiguous:
      return v1::TRACK_STATUS_AMBIGUOUS;
    case core::TrackStatus::kTracking:
      return v1::TRACK_STATUS_TRACKING;
    case core::TrackStatus::kLost:
      return v1::TRACK_STATUS_LOST;
  }
  return v1::TRACK_STATUS_UNSPECIFIED;
}

absl::StatusOr<core::PinholeIntrinsics> IntrinsicsFromProto(const v1::CameraIntrinsics& in,
                                                            int max_dimension) {
  if (!Finite(in.fx()) || !Finite(in.fy()) || in.fx() <= 0 || in.fy() <= 0) {
    return absl::InvalidArgumentError("intrinsics.fx and intrinsics.fy must be finite and > 0");
  }
  if (in.width() == 0 || in.height() == 0) {
    return absl::InvalidArgumentError("intrinsics.width and intrinsics.height must be > 0");
  }
  if (in.width() > static_cast<uint32_t>(max_dimension) ||
      in.height() > static_cast<uint32_t>(max_dimension)) {
    return absl::ResourceExhaustedError(
        absl::StrCat("intrinsics: image size ", in.width(), "x", in.height(),
                     " exceeds limits.max_image_dimension = ", max_dimension));
  }
  if (!Finite(in.cx()) || !Finite(in.cy()) || in.cx() < 0 || in.cy() < 0 || in.cx() > in.width() ||
      in.cy() > in.height()) {
    return absl::InvalidArgumentError(
        "intrinsics.cx/cy must be finite and inside [0, width] x [0, height]");
  }
  core::PinholeIntrinsics k;
  k.fx = in.fx();
  k.fy = in.fy();
  k.cx = in.cx();
  k.cy = in.cy();
  k.width = static_cast<int>(in.width());
  k.height = static_cast<int>(in.height());
  if (absl::Status s = k.Validate(); !s.ok()) {
    return absl::InvalidArgumentError(absl::StrCat("intrinsics: ", s.message()));
  }
  return k;
}

void ToProto(const core::PinholeIntrinsics& in, v1::CameraIntrinsics* out) {
  out->set_fx(in.fx);
  out->set_fy(in.fy);
  out->set_cx(in.cx);
  out->set_cy(in.cy);
  out->set_width(static_cast<uint32_t>(in.width));
  out->set_height(static_cast<uint32_t>(in.height));
}

absl::StatusOr<Eigen::Vector3d> GravityFromProto(const v1::Vector3& g) {
  const Eigen::Vector3d v(g.x(), g.y(), g.z());
  if (absl::Status s = core::ValidateGravity(v); !s.ok()) {
    return absl::InvalidArgumentError(absl::StrCat("gravity: ", s.message()));
  }
  return v.normalized();
}

absl::StatusOr<Eigen::Isometry3d> Pose3FromProto(const v1::Pose3& pose) {
  const auto& t = pose.translation_m();
  const auto& q = pose.rotation();
  if (!Finite(t.x()) || !Finite(t.y()) || !Finite(t.z())) {
    return absl::InvalidArgumentError("relative_pose.translation_m must be finite");
  }
  if (!Finite(q.w()) || !Finite(q.x()) || !Finite(q.y()) || !Finite(q.z())) {
    return absl::InvalidArgumentError("relative_pose.rotation must be finite");
  }
  const Eigen::Quaterniond quat(q.w(), q.x(), q.y(), q.z());
  if (std::abs(quat.norm() - 1.0) > 1e-3) {
    return absl::InvalidArgumentError(
        absl::StrCat("relative_pose.rotation must be a unit quaternion (norm ", quat.norm(), ")"));
  }
  Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
  out.linear() = quat.normalized().toRotationMatrix();
  out.translation() = Eigen::Vector3d(t.x(), t.y(), t.z());
  return out;
}

v1::ObservationKind ToProto(ObservationKind kind) {
  switch (kind) {
    case ObservationKind::kDepth:
      return v1::OBSERVATION_KIND_DEPTH;
    case ObservationKind::kRays:
      return v1::OBSERVATION_KIND_RAYS;
    case ObservationKind::kRgb:
      return v1::OBSERVATION_KIND_RGB;
  }
  return v1::OBSERVATION_KIND_UNSPECIFIED;
}

absl::StatusOr<ObservationKind> ObservationKindFromProto(int value) {
  switch (value) {
    case v1::OBSERVATION_KIND_DEPTH:
      return ObservationKind::kDepth;
    case v1::OBSERVATION_KIND_RAYS:
      return ObservationKind::kRays;
    case v1::OBSERVATION_KIND_RGB:
      return ObservationKind::kRgb;
    default:
      return absl::InvalidArgumentError("observation_kind must be DEPTH, RAYS or RGB");
  }
}

absl::StatusOr<core::Rays> RaysFromProto(const v1::RayObservation& in, int max_rays) {
  const int n = in.bearings_rad_size();
  if (n > max_rays) {
    return absl::ResourceExhaustedError(
        absl::StrCat("rays: ", n, " rays exceed limits.max_rays = ", max_rays));
  }
  if (in.ranges_m_size() != n) {
    return absl::InvalidArgumentError(
        absl::StrCat("rays: ", n, " bearings_rad but ", in.ranges_m_size(), " ranges_m"));
  }
  if (in.weights_size() != 0 && in.weights_size() != n) {
    return absl::InvalidArgumentError("rays.weights must be empty or as long as bearings_rad");
  }
  if (in.valid_size() != 0 && in.valid_size() != n) {
    return absl::InvalidArgumentError("rays.valid must be empty or as long as bearings_rad");
  }
  if (in.no_return_size() != 0 && in.no_return_size() != n) {
    return absl::InvalidArgumentError("rays.no_return must be empty or as long as bearings_rad");
  }
  core::Rays rays;
  rays.bearings.assign(in.bearings_rad().begin(), in.bearings_rad().end());
  rays.ranges.assign(in.ranges_m().begin(), in.ranges_m().end());
  rays.weights.assign(in.weights().begin(), in.weights().end());
  rays.valid.reserve(in.valid_size());
  for (bool v : in.valid()) rays.valid.push_back(v ? 1 : 0);
  rays.no_return.reserve(in.no_return_size());
  for (bool v : in.no_return()) rays.no_return.push_back(v ? 1 : 0);
  if (absl::Status s = rays.Validate(); !s.ok()) {
    return absl::InvalidArgumentError(absl::StrCat("rays: ", s.message()));
  }
  return rays;
}

void ToProto(const core::Rays& rays, v1::RayObservation* out) {
  out->Clear();
  for (size_t k = 0; k < rays.size(); ++k) {
    out->add_bearings_rad(rays.bearings[k]);
    out->add_ranges_m(rays.ranges[k]);
    if (!rays.weights.empty()) out->add_weights(rays.weights[k]);
    if (!rays.valid.empty()) out->add_valid(rays.valid[k] != 0);
    if (!rays.no_return.empty()) out->add_no_return(rays.no_return[k] != 0);
  }
}

void ToProto(const core::StageTimings& timings, v1::StageTimings* out) {
  out->set_likelihood_ms(timings.likelihood_ms);
  out->set_predict_ms(timings.predict_ms);
  out->set_update_ms(timings.update_ms);
  out->set_estimate_ms(timings.estimate_ms);
}

void ToProto(const core::PoseEstimate& estimate, v1::Estimate* out) {
  ToProto(estimate.pose, out->mutable_pose());
  out->set_horizontal_radius_68_m(estimate.horizontal_radius_68_m);
  out->set_heading_accuracy_68_rad(estimate.heading_accuracy_68_rad);
  out->set_status(ToProto(estimate.status));
  out->clear_modes();
  for (const core::PoseMode& mode : estimate.modes) {
    v1::PoseMode* m = out->add_modes();
    ToProto(mode.pose, m->mutable_pose());
    m->set_mass(mode.mass);
  }
  out->set_relocalized(estimate.relocalized);
  out->set_filter_steps(estimate.steps);
  out->set_entropy_nats(estimate.entropy_nats);
  ToProto(estimate.argmax_pose, out->mutable_argmax_pose());
  out->set_fit_residual_m(estimate.fit_residual_m);
}

v1::ObservationModel ToProto(core::ObservationModel model) {
  switch (model) {
    case core::ObservationModel::kMono:
      return v1::OBSERVATION_MODEL_MONO;
    case core::ObservationModel::kMultiView:
      return v1::OBSERVATION_MODEL_MULTI;
    case core::ObservationModel::kFused:
      return v1::OBSERVATION_MODEL_FUSED;
    case core::ObservationModel::kHardRule:
      return v1::OBSERVATION_MODEL_HARD_RULE;
  }
  return v1::OBSERVATION_MODEL_UNSPECIFIED;
}

absl::StatusOr<std::optional<core::ObservationModel>> ObservationModelFromProto(int value) {
  switch (value) {
    case v1::OBSERVATION_MODEL_UNSPECIFIED:
      return std::nullopt;
    case v1::OBSERVATION_MODEL_MONO:
      return core::ObservationModel::kMono;
    case v1::OBSERVATION_MODEL_MULTI:
      return core::ObservationModel::kMultiView;
    case v1::OBSERVATION_MODEL_FUSED:
      return core::ObservationModel::kFused;
    case v1::OBSERVATION_MODEL_HARD_RULE:
      return core::ObservationModel::kHardRule;
    default:
      return absl::InvalidArgumentError(
          absl::StrCat("observation_model ", value, " is not a known ObservationModel"));
  }
}

}  // namespace floc::server
