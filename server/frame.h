// The server's domain types for one streamed frame and for what a session
// observes, free of protobuf: the handler converts the wire message once, at
// the edge (FrameFromProto in handlers/localize_handler.h), and the session
// only ever sees these.
//
// Frames: gravity in the OpenCV camera frame (x right, y down, z forward);
// relative_pose is T_prev_curr between camera frames (metres, see
// conversions.h); ray bearings in the planar body frame (radians, CCW from
// the camera's forward axis); depths in metres.
// Thread-safety: plain values.
#ifndef FLOC_SERVER_FRAME_H_
#define FLOC_SERVER_FRAME_H_

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <variant>

#include "absl/status/statusor.h"
#include "absl/time/time.h"
#include "core/observation.h"

namespace floc::server {

// What a session observes; fixed when it is created.
enum class ObservationKind { kDepth, kRays, kRgb };
// "depth" | "rays" | "rgb": one spelling for messages and metric labels.
const char* ObservationKindName(ObservationKind kind);

// A 16-bit single-channel PNG of depth in millimetres (0 = no depth).
struct DepthPng16 {
  std::string png;
};
// Row-major float32 depth in metres; width, height in (0, max_image_dimension].
struct DepthRawFloat32 {
  int width = 0, height = 0;
  std::string data;  // width * height * 4 bytes, checked by the session
};
// An encoded colour image (PNG or JPEG); decoding runs on a worker.
struct RgbImage {
  std::string encoded;
};

// The frame's observation, still encoded where decoding is heavy. Every
// alternative is non-empty; Rays are validated (core::Rays::Validate).
using FrameObservation = std::variant<DepthPng16, DepthRawFloat32, RgbImage, core::Rays>;
ObservationKind KindOf(const FrameObservation& observation);

// A validated frame.
struct FrameInput {
  uint64_t sequence = 0;  // > 0
  double timestamp_s = 0;
  std::optional<Eigen::Vector3d> gravity;          // normalised, validated
  std::optional<Eigen::Isometry3d> relative_pose;  // T_prev_curr, validated
  FrameObservation observation;
  absl::Time received = absl::Now();
};

struct FrameLimits {
  int max_image_dimension = 4096;
  int max_matched_rays = 64;  // RAYS frames are subsampled to this many (core::SubsampleRays)
};

// The decoders a worker runs on a frame's image, for a session whose camera
// is 'k'. Each checks the size from the header first (ResourceExhausted over
// limits.max_image_dimension, InvalidArgument unless it is k's size), so no
// oversized image is ever decoded; anything malformed is InvalidArgument
// naming the part ("depth: ...", "rgb: ...").
// Depth in millimetres as CV_16UC1.
absl::StatusOr<cv::Mat> DecodeDepth(const DepthPng16& depth, const core::PinholeIntrinsics& k,
                                    const FrameLimits& limits);
// Depth in metres as CV_32FC1.
absl::StatusOr<cv::Mat> DecodeDepth(const DepthRawFloat32& depth, const core::PinholeIntrinsics& k,
                                    const FrameLimits& limits);
// RGB (not OpenCV's BGR) as CV_8UC3.
absl::StatusOr<cv::Mat> DecodeRgb(const RgbImage& image, const core::PinholeIntrinsics& k,
                                  const FrameLimits& limits);

}  // namespace floc::server

#endif  // FLOC_SERVER_FRAME_H_
