#include "core/gravity.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numeric>
#include <opencv2/imgproc.hpp>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "core/geometry.h"

namespace floc::core {

absl::Status ValidateGravity(const Eigen::Vector3d& g) {
  if (!g.allFinite()) return absl::InvalidArgumentError("gravity must be finite");
  const double n = g.norm();
  if (n < 0.5 || n > 1.5) {
    return absl::InvalidArgumentError(
        absl::StrCat("gravity must be a unit vector (length in [0.5, 1.5]), got length ", n));
  }
  if (g.y() / n < std::cos(60.0 * kPi / 180.0)) {
    return absl::InvalidArgumentError(
        "gravity must be within 60 degrees of the camera's +y (image down) axis");
  }
  return absl::OkStatus();
}

Pose2 ProjectMotionToFloor(const Eigen::Isometry3d& prev_from_curr,
                           const Eigen::Vector3d& gravity_prev,
                           const Eigen::Vector3d& gravity_curr) {
  const Eigen::Matrix3d up_prev = UprightFromCamera(gravity_prev);
  const Eigen::Matrix3d up_curr = UprightFromCamera(gravity_curr);
  const Eigen::Matrix3d r = up_prev * prev_from_curr.linear() * up_curr.transpose();
  const Eigen::Vector3d t = up_prev * prev_from_curr.translation();
  const Eigen::Vector3d forward = r * Eigen::Vector3d::UnitZ();
  return {t.z(), -t.x(), std::atan2(-forward.x(), forward.z())};
}

Eigen::Isometry3d CameraMotionFromFloor(const Pose2& planar, const Eigen::Vector3d& gravity_prev,
                                        const Eigen::Vector3d& gravity_curr) {
  const Eigen::Matrix3d up_prev = UprightFromCamera(gravity_prev);
  const Eigen::Matrix3d up_curr = UprightFromCamera(gravity_curr);
  Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
  out.linear() = up_prev.transpose() *
                 Eigen::AngleAxisd(-planar.yaw, Eigen::Vector3d::UnitY()).toRotationMatrix() *
                 up_curr;
  out.translation() = up_prev.transpose() * Eigen::Vector3d(-planar.y, 0.0, planar.x);
  return out;
}

Eigen::Vector3d GravityFromRollPitch(double roll, double pitch) {
  return {std::sin(roll) * std::cos(pitch), std::cos(roll) * std::cos(pitch), -std::sin(pitch)};
}

void RollPitchFromGravity(const Eigen::Vector3d& gravity, double* roll, double* pitch) {
  const Eigen::Vector3d g = gravity.normalized();
  *pitch = std::asin(std::clamp(-g.z(), -1.0, 1.0));
  *roll = std::atan2(g.x(), g.y());
}

Eigen::Matrix3d UprightFromCamera(const Eigen::Vector3d& gravity) {
  double roll = 0, pitch = 0;
  RollPitchFromGravity(gravity, &roll, &pitch);
  return (Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitX()) *
          Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitZ()))
      .toRotationMatrix();
}

absl::StatusOr<cv::Mat> GravityAlignImage(const cv::Mat& image, const PinholeIntrinsics& k,
                                          const Eigen::Vector3d& gravity, bool interpolate_linear,
                                          cv::Mat* valid_mask) {
  if (auto s = k.Validate(); !s.ok()) return s;
  if (auto s = ValidateGravity(gravity); !s.ok()) return s;
  if (image.empty() || image.cols != k.width || image.rows != k.height) {
    return absl::InvalidArgumentError(absl::StrCat("image is ", image.cols, "x", image.rows,
                                                   " but the intrinsics say ", k.width, "x",
                                                   k.height));
  }
  Eigen::Matrix3d K;
  // OpenCV's warp uses pixel-centre coordinates (centre of pixel 0 at 0), so
  // shift floc's corner-origin principal point by half a pixel.
  K << k.fx, 0, k.cx - 0.5, 0, k.fy, k.cy - 0.5, 0, 0, 1;
  const Eigen::Matrix3d H = K * UprightFromCamera(gravity) * K.inverse();
  cv::Mat h(3, 3, CV_64F);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) h.at<double>(r, c) = H(r, c);
  cv::Mat out;
  try {
    cv::warpPerspective(image, out, h, image.size(),
                        interpolate_linear ? cv::INTER_LINEAR : cv::INTER_NEAREST,
                        cv::BORDER_CONSTANT, cv::Scalar::all(0));
    if (valid_mask != nullptr) {
      cv::Mat ones(image.size(), CV_8U, cv::Scalar(255));
      cv::warpPerspective(ones, *valid_mask, h, image.size(), cv::INTER_NEAREST,
                          cv::BORDER_CONSTANT, cv::Scalar(0));
    }
  } catch (const cv::Exception& e) {
    return absl::InternalError(absl::StrCat("gravity alignment failed: ", e.what()));
  }
  return out;
}

absl::Status DepthToRaysOptions::Validate() const {
  if (!(range_quantile > 0 && range_quantile <= 1)) {
    return absl::InvalidArgumentError("DepthToRaysOptions.range_quantile must be in (0, 1]");
  }
  if (min_pixels_per_ray < 1) {
    return absl::InvalidArgumentError("DepthToRaysOptions.min_pixels_per_ray must be >= 1");
  }
  if (!(min_depth_m >= 0 && max_depth_m > min_depth_m)) {
    return absl::InvalidArgumentError("DepthToRaysOptions needs 0 <= min_depth_m < max_depth_m");
  }
  if (!(strip_half_width_rad >= 0)) {
    return absl::InvalidArgumentError("DepthToRaysOptions.strip_half_width_rad must be >= 0");
  }
  if (pixel_stride < 1 || pixel_stride > 64) {
    return absl::InvalidArgumentError("DepthToRaysOptions.pixel_stride must be in [1, 64]");
  }
  return absl::OkStatus();
}

absl::StatusOr<Rays> RaysFromDepthImage(const cv::Mat& depth, const PinholeIntrinsics& k,
                                        const Eigen::Vector3d& gravity,
                                        const std::vector<double>& bearings,
                                        const DepthToRaysOptions& options) {
  if (auto s = options.Validate(); !s.ok()) return s;
  if (auto s = k.Validate(); !s.ok()) return s;
  if (auto s = ValidateGravity(gravity); !s.ok()) return s;
  if (depth.empty() || depth.cols != k.width || depth.rows != k.height) {
    return absl::InvalidArgumentError(absl::StrCat("depth image is ", depth.cols, "x", depth.rows,
                                                   " but the intrinsics say ", k.width, "x",
                                                   k.height));
  }
  if (depth.type() != CV_32FC1 && depth.type() != CV_16UC1) {
    return absl::InvalidArgumentError("depth image must be CV_32F metres or CV_16U millimetres");
  }
  if (bearings.empty()) return absl::InvalidArgumentError("no bearings requested");
  for (double b : bearings) {
    if (!std::isfinite(b) || std::abs(b) >= 0.5 * kPi) {
      return absl::InvalidArgumentError("bearings must be finite and within (-pi/2, pi/2)");
    }
  }
  // Sorted bearings for a binary search per pixel.
  std::vector<int> order(bearings.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](int a, int b) { return bearings[a] < bearings[b]; });
  std::vector<double> sorted(bearings.size());
  double min_spacing = kPi;
  for (size_t i = 0; i < order.size(); ++i) {
    sorted[i] = bearings[order[i]];
    if (i > 0) min_spacing = std::min(min_spacing, sorted[i] - sorted[i - 1]);
  }
  double half_width = options.strip_half_width_rad > 0 ? options.strip_half_width_rad : 0.75 / k.fx;
  if (sorted.size() > 1) half_width = std::min(half_width, 0.5 * min_spacing);

  const Eigen::Matrix3d R = UprightFromCamera(gravity);
  std::vector<std::vector<float>> strips(bearings.size());
  const bool metres = depth.type() == CV_32FC1;
  const int stride = options.pixel_stride;
  for (int v = 0; v < depth.rows; v += stride) {
    const double ray_y = (v + 0.5 - k.cy) / k.fy;
    for (int u = 0; u < depth.cols; u += stride) {
      const double z = metres ? depth.at<float>(v, u) : depth.at<uint16_t>(v, u) * 1e-3;
      if (!(z >= options.min_depth_m && z <= options.max_depth_m)) continue;
      const Eigen::Vector3d p = R * Eigen::Vector3d((u + 0.5 - k.cx) / k.fx * z, ray_y * z, z);
      if (p.z() <= 0) continue;
      const double bearing = std::atan2(-p.x(), p.z());
      auto it = std::lower_bound(sorted.begin(), sorted.end(), bearing);
      size_t best =
          it == sorted.end() ? sorted.size() - 1 : static_cast<size_t>(it - sorted.begin());
      if (best > 0 && (it == sorted.end() || bearing - sorted[best - 1] < sorted[best] - bearing)) {
        --best;
      }
      if (std::abs(bearing - sorted[best]) > half_width) continue;
      strips[order[best]].push_back(static_cast<float>(std::hypot(p.x(), p.z())));
    }
  }
  Rays rays;
  rays.bearings = bearings;
  rays.ranges.assign(bearings.size(), 0.0);
  rays.valid.assign(bearings.size(), 0);
  for (size_t r = 0; r < bearings.size(); ++r) {
    auto& s = strips[r];
    if (static_cast<int>(s.size()) < options.min_pixels_per_ray) continue;
    const size_t q =
        std::min(s.size() - 1, static_cast<size_t>(options.range_quantile * (s.size() - 1) + 0.5));
    std::nth_element(s.begin(), s.begin() + q, s.end());
    rays.ranges[r] = s[q];
    rays.valid[r] = 1;
  }
  return rays;
}

}  // namespace floc::core
