// The learned observation model's seam: RGB frames -> rays.
//
// Implementations (the FLoc encoder with its mono / multi-view / fusion heads,
// loaded from models/; today the mono head, mono_encoder.h) plug in here; the
// server only sees this interface, so adding a model touches no server code.
// Frames: see observation.h (bearings CCW from the optical axis, image left +)
// and gravity.h (gravity in the camera frame, pointing down).
// Thread-safety: implementations must be safe for concurrent EncodeFrame
// calls (e.g. one inference context per thread).
#ifndef FLOC_CORE_RAY_ENCODER_H_
#define FLOC_CORE_RAY_ENCODER_H_

#include <Eigen/Core>
#include <memory>
#include <opencv2/core/mat.hpp>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/geometry.h"
#include "core/likelihood.h"
#include "core/model_manifest.h"
#include "core/observation.h"

namespace floc::core {

struct EncoderFrame {
  cv::Mat rgb;  // CV_8UC3, RGB order, as decoded
  PinholeIntrinsics intrinsics;
  Eigen::Vector3d gravity{0, 1, 0};
  // Relative pose of this frame to the previous one (gravity-aligned, planar),
  // for multi-frame models that keep a window of past frames.
  Pose2 relative_motion;
  // Upright-frame bearings to return rays at (radians, CCW from the optical
  // axis, image left positive); empty = core::DefaultMatchingBearings(intrinsics).
  std::vector<double> bearings;
};

// How an encoder's rays are best matched: its calibrated cost, likelihood
// sharpness (1/m) and matching-fan spacing (radians). Unset members mean the
// caller's defaults; explicit settings from a client or operator win.
struct EncoderMatching {
  std::optional<RobustCost> cost;
  std::optional<double> scale;
  std::optional<double> ray_spacing_rad;
};

class RayEncoderInterface {
 public:
  virtual ~RayEncoderInterface() = default;
  // Rays for one frame (multi-frame models may use earlier frames they kept).
  virtual absl::StatusOr<Rays> EncodeFrame(const EncoderFrame& frame) = 0;
  // Identifies the weights, reported with every estimate.
  virtual std::string version() const = 0;
  // The model's matching calibration (default: none).
  virtual EncoderMatching matching() const { return {}; }
};

// A manifest's "matching" object as EncoderMatching (unset members stay unset).
EncoderMatching MatchingFromManifest(const ModelManifest& manifest);

// Loads the encoder a model directory holds (see model_manifest.h for the
// layout), choosing the implementation from the manifest's "kind" ("mono":
// MonoRayEncoder with default options). Errors: FailedPrecondition when
// 'model_dir' is empty (no model configured: RGB cannot be localized);
// NotFound when the directory, its manifest.json or its ONNX file is missing;
// InvalidArgument for a malformed manifest or network; DataLoss when the ONNX
// file does not match the manifest's hash. Messages name the file and field.
absl::StatusOr<std::unique_ptr<RayEncoderInterface>> LoadRayEncoder(const std::string& model_dir);

}  // namespace floc::core

#endif  // FLOC_CORE_RAY_ENCODER_H_
