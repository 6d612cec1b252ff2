#include "eval/sources.h"

#include <algorithm>
#include <cmath>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "core/raymap.h"

namespace floc::eval {

absl::Status BearingOptions::Validate() const {
  for (double b : bearings) {
    if (!std::isfinite(b) || std::abs(b) >= core::kPi) {
      return absl::InvalidArgumentError(
          "BearingOptions.bearings: each must be finite, in (-pi, pi)");
    }
  }
  if (bearings.empty() && !(spacing_rad > 0 && spacing_rad < core::kPi)) {
    return absl::InvalidArgumentError("BearingOptions.spacing_rad must be in (0, pi)");
  }
  return absl::OkStatus();
}

std::vector<double> ResolveBearings(const BearingOptions& options,
                                    const core::PinholeIntrinsics& intrinsics) {
  if (!options.bearings.empty()) return options.bearings;
  return core::DefaultMatchingBearings(intrinsics, options.spacing_rad);
}

absl::Status OracleOptions::Validate() const {
  if (absl::Status s = bearings.Validate(); !s.ok()) return s;
  if (!(max_range_m > 0))
    return absl::InvalidArgumentError("OracleOptions.max_range_m must be > 0");
  if (!(range_noise_m >= 0)) {
    return absl::InvalidArgumentError("OracleOptions.range_noise_m must be >= 0");
  }
  return absl::OkStatus();
}

absl::StatusOr<std::unique_ptr<OracleRaySource>> OracleRaySource::Create(
    const OracleOptions& options) {
  if (absl::Status s = options.Validate(); !s.ok()) return s;
  return std::unique_ptr<OracleRaySource>(new OracleRaySource(options));
}

absl::StatusOr<core::Rays> OracleRaySource::RaysFor(const SceneInterface& scene,
                                                    const EvalFrame& frame) {
  const std::shared_ptr<const core::Floorplan> floorplan = scene.building_floorplan();
  if (floorplan == nullptr) return absl::FailedPreconditionError("scene has no floorplan");
  const core::Pose2 map_pose = floorplan->WorldToMap(frame.world_pose);
  core::Rays rays;
  rays.bearings = ResolveBearings(options_.bearings, frame.intrinsics);
  rays.ranges.reserve(rays.bearings.size());
  std::normal_distribution<double> noise(0.0, options_.range_noise_m);
  for (double b : rays.bearings) {
    double r =
        core::CastRay(*floorplan, map_pose.translation(), map_pose.yaw + b, options_.max_range_m);
    if (options_.range_noise_m > 0) r = std::max(0.0, r + noise(rng_));
    rays.ranges.push_back(r);
  }
  return rays;
}

absl::Status DepthImageSourceOptions::Validate() const {
  if (absl::Status s = bearings.Validate(); !s.ok()) return s;
  return depth.Validate();
}

absl::StatusOr<std::unique_ptr<DepthImageRaySource>> DepthImageRaySource::Create(
    const DepthImageSourceOptions& options) {
  if (absl::Status s = options.Validate(); !s.ok()) return s;
  return std::unique_ptr<DepthImageRaySource>(new DepthImageRaySource(options));
}

absl::StatusOr<core::Rays> DepthImageRaySource::RaysFor(const SceneInterface& /*scene*/,
                                                        const EvalFrame& frame) {
  if (frame.depth.empty()) return absl::FailedPreconditionError("frame has no depth image");
  return core::RaysFromDepthImage(frame.depth, frame.intrinsics, frame.gravity,
                                  ResolveBearings(options_.bearings, frame.intrinsics),
                                  options_.depth);
}

absl::Status DepthScanOptions::Validate() const {
  if (absl::Status s = bearings.Validate(); !s.ok()) return s;
  if (!(band_low_m < band_high_m)) {
    return absl::InvalidArgumentError("DepthScanOptions: band_low_m must be < band_high_m");
  }
  if (!(range_quantile >= 0 && range_quantile <= 1)) {
    return absl::InvalidArgumentError("DepthScanOptions.range_quantile must be in [0, 1]");
  }
  if (min_pixels_per_ray < 1) {
    return absl::InvalidArgumentError("DepthScanOptions.min_pixels_per_ray must be >= 1");
  }
  return absl::OkStatus();
}

absl::StatusOr<std::unique_ptr<DepthScanRaySource>> DepthScanRaySource::Create(
    const DepthScanOptions& options) {
  if (absl::Status s = options.Validate(); !s.ok()) return s;
  return std::unique_ptr<DepthScanRaySource>(new DepthScanRaySource(options));
}

absl::StatusOr<core::Rays> DepthScanRaySource::RaysFor(const SceneInterface& /*scene*/,
                                                       const EvalFrame& frame) {
  if (frame.depth.empty()) return absl::FailedPreconditionError("frame has no depth image");
  const cv::Mat& depth = frame.depth;
  const core::PinholeIntrinsics& k = frame.intrinsics;
  if (depth.cols != k.width || depth.rows != k.height ||
      (depth.type() != CV_16UC1 && depth.type() != CV_32FC1)) {
    return absl::InvalidArgumentError("depth image does not match the intrinsics or type");
  }
  if (absl::Status s = core::ValidateGravity(frame.gravity); !s.ok()) return s;
  core::Rays rays;
  rays.bearings = ResolveBearings(options_.bearings, k);
  const size_t n = rays.bearings.size();
  if (n == 0) return absl::InvalidArgumentError("no bearings");
  // Strips as in core::RaysFromDepthImage: 0.75 pixel wide, capped at half
  // the bearing spacing.
  double half_width = 0.75 / k.fx;
  for (size_t i = 1; i < n; ++i) {
    half_width = std::min(half_width, 0.5 * std::abs(rays.bearings[i] - rays.bearings[i - 1]));
  }
  const Eigen::Matrix3d R = core::UprightFromCamera(frame.gravity);
  std::vector<std::vector<float>> strips(n);
  const bool metres = depth.type() == CV_32FC1;
  for (int v = 0; v < depth.rows; ++v) {
    for (int u = 0; u < depth.cols; ++u) {
      const double z = metres ? depth.at<float>(v, u) : depth.at<uint16_t>(v, u) * 1e-3;
      if (!(z > 0.05 && z < 30.0)) continue;
      const Eigen::Vector3d p =
          R * Eigen::Vector3d((u + 0.5 - k.cx) / k.fx * z, (v + 0.5 - k.cy) / k.fy * z, z);
      const double height = -p.y();  // upright y points down
      if (height < options_.band_low_m || height > options_.band_high_m || p.z() <= 0) continue;
      const double bearing = std::atan2(-p.x(), p.z());
      for (size_t r = 0; r < n; ++r) {
        if (std::abs(bearing - rays.bearings[r]) <= half_width) {
          strips[r].push_back(static_cast<float>(std::hypot(p.x(), p.z())));
          break;
        }
      }
    }
  }
  rays.ranges.assign(n, 0.0);
  rays.valid.assign(n, 0);
  for (size_t r = 0; r < n; ++r) {
    std::vector<float>& s = strips[r];
    if (static_cast<int>(s.size()) < options_.min_pixels_per_ray) continue;
    const size_t q =
        std::min(s.size() - 1, static_cast<size_t>(options_.range_quantile * (s.size() - 1) + 0.5));
    std::nth_element(s.begin(), s.begin() + q, s.end());
    rays.ranges[r] = s[q];
    rays.valid[r] = 1;
  }
  if (std::find(rays.valid.begin(), rays.valid.end(), 1) == rays.valid.end()) {
    return absl::InvalidArgumentError("no ray has depth in the scan band");
  }
  return rays;
}

absl::StatusOr<std::unique_ptr<ColumnDepthRaySource>> ColumnDepthRaySource::Create(
    const BearingOptions& options) {
  if (absl::Status s = options.Validate(); !s.ok()) return s;
  return std::unique_ptr<ColumnDepthRaySource>(new ColumnDepthRaySource(options));
}

absl::StatusOr<core::Rays> ColumnDepthRaySource::RaysFor(const SceneInterface& /*scene*/,
                                                         const EvalFrame& frame) {
  if (frame.column_depths.empty()) {
    return absl::FailedPreconditionError("frame has no column depths (depth40)");
  }
  return core::RaysFromColumnDepths(frame.column_depths, frame.intrinsics,
                                    ResolveBearings(options_, frame.intrinsics));
}

EncoderRaySource::EncoderRaySource(std::string name,
                                   std::shared_ptr<core::RayEncoderInterface> encoder,
                                   BearingOptions bearings,
                                   std::optional<core::ObservationModel> model)
    : name_(std::move(name)),
      encoder_(std::move(encoder)),
      bearings_(std::move(bearings)),
      model_(model.value_or(encoder_->default_model())),
      session_(model_ == core::ObservationModel::kMono ? nullptr : encoder_->NewSession()) {}

void EncoderRaySource::BeginSequence() {
  if (session_ != nullptr) session_->Reset();
  has_previous_ = false;
}

int EncoderRaySource::context_frames() const {
  return model_ == core::ObservationModel::kMono ? 0 : 3;
}

absl::StatusOr<core::Rays> EncoderRaySource::RaysFor(const SceneInterface& /*scene*/,
                                                     const EvalFrame& frame) {
  if (frame.rgb.empty()) return absl::FailedPreconditionError("frame has no RGB image");
  core::EncoderFrame in;
  in.rgb = frame.rgb;
  in.intrinsics = frame.intrinsics;
  in.gravity = frame.gravity;
  in.bearings = ResolveBearings(bearings_, frame.intrinsics);
  // Multi-frame models get ground-truth relative motion, as in F3Loc's eval.
  in.relative_motion =
      has_previous_ ? core::RelativePose(previous_pose_, frame.world_pose) : core::Pose2{};
  previous_pose_ = frame.world_pose;
  has_previous_ = true;
  absl::StatusOr<core::EncodedFrame> out = encoder_->Encode(in, model_, session_.get());
  if (!out.ok()) return out.status();
  ++models_used_[core::ObservationModelName(out->model)];
  return std::move(out->rays);
}

absl::StatusOr<SourceKind> ParseSourceKind(const std::string& name) {
  if (name == "oracle") return SourceKind::kOracle;
  if (name == "depth") return SourceKind::kDepthImage;
  if (name == "depth40") return SourceKind::kColumnDepth;
  if (name == "depth-scan") return SourceKind::kDepthScan;
  if (name == "encoder") return SourceKind::kEncoder;
  return absl::InvalidArgumentError(absl::StrCat(
      "unknown source '", name, "' (oracle | depth | depth-scan | depth40 | encoder)"));
}

const char* SourceKindName(SourceKind kind) {
  switch (kind) {
    case SourceKind::kOracle:
      return "oracle";
    case SourceKind::kDepthImage:
      return "depth";
    case SourceKind::kColumnDepth:
      return "depth40";
    case SourceKind::kDepthScan:
      return "depth-scan";
    case SourceKind::kEncoder:
      return "encoder";
  }
  return "unknown";
}

}  // namespace floc::eval
