#include "server/frame.h"

#include <cstring>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "absl/strings/str_cat.h"
#include "core/image_io.h"

namespace floc::server {
namespace {

// Checks an image's size (from its header, before decoding) against the
// limit and the session's camera.
absl::Status CheckFrameImageSize(int width, int height, const core::PinholeIntrinsics& k,
                                 const FrameLimits& limits, const char* what) {
  if (width > limits.max_image_dimension || height > limits.max_image_dimension) {
    return absl::ResourceExhaustedError(
        absl::StrCat(what, " image is ", width, "x", height,
                     ", over limits.max_image_dimension = ", limits.max_image_dimension));
  }
  if (width != k.width || height != k.height) {
    return absl::InvalidArgumentError(absl::StrCat(what, " image is ", width, "x", height,
                                                   " but the session's intrinsics are ", k.width,
                                                   "x", k.height));
  }
  return absl::OkStatus();
}

}  // namespace

const char* ObservationKindName(ObservationKind kind) {
  switch (kind) {
    case ObservationKind::kDepth:
      return "depth";
    case ObservationKind::kRays:
      return "rays";
    case ObservationKind::kRgb:
      return "rgb";
  }
  return "unknown";
}

ObservationKind KindOf(const FrameObservation& observation) {
  struct Kind {
    ObservationKind operator()(const DepthPng16&) const { return ObservationKind::kDepth; }
    ObservationKind operator()(const DepthRawFloat32&) const { return ObservationKind::kDepth; }
    ObservationKind operator()(const RgbImage&) const { return ObservationKind::kRgb; }
    ObservationKind operator()(const core::Rays&) const { return ObservationKind::kRays; }
  };
  return std::visit(Kind{}, observation);
}

absl::StatusOr<cv::Mat> DecodeDepth(const DepthPng16& d, const core::PinholeIntrinsics& k,
                                    const FrameLimits& limits) {
  absl::StatusOr<core::ImageHeader> header = core::ProbeImage(d.png);
  if (!header.ok()) {
    return absl::InvalidArgumentError(absl::StrCat("depth: ", header.status().message()));
  }
  if (header->format != core::ImageFormat::kPng || header->bit_depth != 16) {
    return absl::InvalidArgumentError("depth: ENCODING_PNG16_MM needs a 16-bit PNG");
  }
  if (absl::Status s = CheckFrameImageSize(header->width, header->height, k, limits, "depth");
      !s.ok())
    return s;
  absl::StatusOr<cv::Mat> decoded =
      core::DecodeImage(d.png, static_cast<int64_t>(k.width) * k.height, cv::IMREAD_ANYDEPTH);
  if (!decoded.ok()) {
    return absl::InvalidArgumentError(absl::StrCat("depth: ", decoded.status().message()));
  }
  if (decoded->type() != CV_16UC1) {
    return absl::InvalidArgumentError("depth: PNG must be single-channel 16-bit");
  }
  return *decoded;
}

absl::StatusOr<cv::Mat> DecodeDepth(const DepthRawFloat32& d, const core::PinholeIntrinsics& k,
                                    const FrameLimits& limits) {
  if (absl::Status s = CheckFrameImageSize(d.width, d.height, k, limits, "depth"); !s.ok())
    return s;
  const size_t expected = static_cast<size_t>(d.width) * d.height * 4;
  if (d.data.size() != expected) {
    return absl::InvalidArgumentError(
        absl::StrCat("depth: RAW_FLOAT32 data has ", d.data.size(),
                     " bytes, expected width * height * 4 = ", expected));
  }
  cv::Mat depth(d.height, d.width, CV_32FC1);
  std::memcpy(depth.data, d.data.data(), expected);
  return depth;
}

absl::StatusOr<cv::Mat> DecodeRgb(const RgbImage& image, const core::PinholeIntrinsics& k,
                                  const FrameLimits& limits) {
  absl::StatusOr<core::ImageHeader> header = core::ProbeImage(image.encoded);
  if (!header.ok())
    return absl::InvalidArgumentError(absl::StrCat("rgb: ", header.status().message()));
  if (absl::Status s = CheckFrameImageSize(header->width, header->height, k, limits, "rgb");
      !s.ok())
    return s;
  absl::StatusOr<cv::Mat> bgr =
      core::DecodeImage(image.encoded, static_cast<int64_t>(k.width) * k.height, cv::IMREAD_COLOR);
  if (!bgr.ok()) return absl::InvalidArgumentError(absl::StrCat("rgb: ", bgr.status().message()));
  cv::Mat rgb;
  cv::cvtColor(*bgr, rgb, cv::COLOR_BGR2RGB);
  return rgb;
}

}  // namespace floc::server
