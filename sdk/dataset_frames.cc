#include "sdk/dataset_frames.h"

#include <cmath>

#include "absl/strings/str_cat.h"
#include "core/file_util.h"
#include "core/gravity.h"
#include "core/observation.h"

namespace floc::sdk {

void ToProto(const Eigen::Isometry3d& pose, v1::Pose3* out) {
  const Eigen::Quaterniond q(pose.linear());
  out->mutable_translation_m()->set_x(pose.translation().x());
  out->mutable_translation_m()->set_y(pose.translation().y());
  out->mutable_translation_m()->set_z(pose.translation().z());
  out->mutable_rotation()->set_w(q.w());
  out->mutable_rotation()->set_x(q.x());
  out->mutable_rotation()->set_y(q.y());
  out->mutable_rotation()->set_z(q.z());
}

absl::StatusOr<v1::Frame> BuildFrame(const sim::F3LocScene& scene, size_t index,
                                     const FrameBuildOptions& options) {
  if (index >= scene.frames.size()) return absl::OutOfRangeError("frame index out of range");
  const sim::F3LocFrame& f = scene.frames[index];
  v1::Frame frame;
  frame.set_sequence(index + 1);
  frame.set_timestamp_s(static_cast<double>(index) / 10.0);
  const Eigen::Vector3d g = f.gravity.value_or(Eigen::Vector3d(0, 1, 0));
  frame.mutable_gravity()->set_x(g.x());
  frame.mutable_gravity()->set_y(g.y());
  frame.mutable_gravity()->set_z(g.z());
  if (options.use_odometry && index > 0) {
    const sim::F3LocFrame& p = scene.frames[index - 1];
    if (p.odometry.has_value() && f.odometry.has_value()) {
      const core::Pose2 planar = core::RelativePose(*p.odometry, *f.odometry);
      const Eigen::Vector3d gp = p.gravity.value_or(Eigen::Vector3d(0, 1, 0));
      ToProto(core::CameraMotionFromFloor(planar, gp, g), frame.mutable_relative_pose());
    }
  }
  switch (options.kind) {
    case v1::OBSERVATION_KIND_DEPTH: {
      if (f.depth_path.empty()) {
        return absl::FailedPreconditionError(absl::StrCat(
            "scene ", scene.name,
            " has no depth images (depth/); regenerate it with depth or use --kind rays"));
      }
      absl::StatusOr<std::string> bytes = core::ReadFile(f.depth_path, 256 << 20);
      if (!bytes.ok()) return bytes.status();
      frame.mutable_depth()->set_encoding(v1::DepthImage::ENCODING_PNG16_MM);
      frame.mutable_depth()->set_data(std::move(*bytes));
      break;
    }
    case v1::OBSERVATION_KIND_RAYS: {
      if (f.depth40.empty()) {
        return absl::FailedPreconditionError(
            absl::StrCat("scene ", scene.name, " has no depth40.txt"));
      }
      const std::vector<double> bearings = core::DefaultMatchingBearings(scene.intrinsics);
      absl::StatusOr<core::Rays> rays =
          core::RaysFromColumnDepths(f.depth40, scene.intrinsics, bearings);
      if (!rays.ok()) return rays.status();
      v1::RayObservation* out = frame.mutable_rays();
      for (size_t k = 0; k < rays->size(); ++k) {
        out->add_bearings_rad(rays->bearings[k]);
        out->add_ranges_m(rays->is_valid(k) ? rays->ranges[k] : 0.0);
        out->add_valid(rays->is_valid(k));
      }
      break;
    }
    case v1::OBSERVATION_KIND_RGB: {
      // The image file as stored (PNG or JPEG): the server decodes it, so the
      // client sends exactly what a phone would.
      if (f.rgb_path.empty()) {
        return absl::FailedPreconditionError(
            absl::StrCat("scene ", scene.name, " frame ", f.name, " has no RGB image (rgb/)"));
      }
      absl::StatusOr<std::string> bytes = core::ReadFile(f.rgb_path, 256 << 20);
      if (!bytes.ok()) return bytes.status();
      frame.mutable_rgb()->set_data(std::move(*bytes));
      break;
    }
    default:
      return absl::InvalidArgumentError("--kind must be depth, rays or rgb");
  }
  return frame;
}

}  // namespace floc::sdk
