// The learned observation model's seam: RGB frames -> rays.
//
// Implementations (mono_encoder.h: one frame; multiframe_encoder.h: mono,
// multi-view and their learned fusion over a per-session window) plug in
// here; the server only sees this interface, so adding a model touches no
// server code.
// Frames: see observation.h (bearings CCW from the optical axis, image left +)
// and gravity.h (gravity in the camera frame, pointing down).
// Thread-safety: implementations must be safe for concurrent EncodeFrame
// calls (e.g. one inference context per thread).
#ifndef FLOC_CORE_RAY_ENCODER_H_
#define FLOC_CORE_RAY_ENCODER_H_

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <opencv2/core/mat.hpp>
#include <optional>
#include <string>
#include <utility>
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
// sharpness (1/m), matching-fan spacing (radians) and range-scale search
// (LikelihoodOptions::range_scale_samples / range_scale_max). Unset members
// mean the caller's defaults; explicit settings from a client or operator win.
struct EncoderMatching {
  std::optional<RobustCost> cost;
  std::optional<double> scale;
  std::optional<double> ray_spacing_rad;
  std::optional<int> range_scale_samples;
  std::optional<double> range_scale_max;
};

// What a caller set explicitly; those members of EncoderMatching are not
// applied (a client's, operator's or experiment's choice wins).
struct ExplicitMatching {
  bool cost = false, scale = false, ray_spacing = false, range_scales = false;
};
// Applies the model's matching to 'options' and '*ray_spacing_rad' (which
// keeps its value when the model has no spacing), except what 'keep' marks.
// The range-scale search is applied only where 'options' can run it (general
// mode, an arithmetic cost): a session that asked for F3Loc matching or the
// beam model keeps it, without the search.
void ApplyEncoderMatching(const EncoderMatching& matching, const ExplicitMatching& keep,
                          LikelihoodOptions* options, double* ray_spacing_rad);

// Which observation model turns frames into rays (the paper's Ours_s, Ours_m,
// Ours_f, and F3Loc's hard mono/multi-view rule as a baseline).
enum class ObservationModel { kMono, kMultiView, kFused, kHardRule };
// "mono", "multi", "fused", "hard_rule".
std::string ObservationModelName(ObservationModel model);

// Per-session state of a multi-frame encoder: the window of the session's
// recent frames (their column features and poses, never images). Created by
// RayEncoderInterface::NewSession, owned by the session, dropped with it.
// Thread-safety: not thread-safe; a session encodes one frame at a time.
class EncoderSession {
 public:
  virtual ~EncoderSession() = default;
  // Forgets the window (e.g. on a sequence gap: frames before it are unrelated).
  virtual void Reset() = 0;
  // Frames in the window now.
  virtual int window_frames() const = 0;
  // Heap bytes held (features, poses), for session memory accounting.
  virtual size_t MemoryBytes() const = 0;
};

// One encoded frame: its rays and what produced them.
struct EncodedFrame {
  Rays rays;
  ObservationModel model = ObservationModel::kMono;  // what ran
  // Why a different model than the requested one ran ("" when it is the
  // requested one), e.g. "window filling: 1 of 3 earlier frames".
  std::string fallback_reason;
  // kFused: the selection weights (mono, multi-view); unset otherwise.
  std::optional<std::pair<double, double>> selection_weights;
};

class RayEncoderInterface {
 public:
  virtual ~RayEncoderInterface() = default;
  // Rays for one frame on its own (the mono model; no session state).
  virtual absl::StatusOr<Rays> EncodeFrame(const EncoderFrame& frame) = 0;
  // Identifies the weights, reported with every estimate.
  virtual std::string version() const = 0;
  // The model's matching calibration (default: none).
  virtual EncoderMatching matching() const { return {}; }

  // The observation models this encoder runs (default: mono only) and the
  // one a session gets when it asks for none.
  virtual std::vector<ObservationModel> models() const { return {ObservationModel::kMono}; }
  virtual ObservationModel default_model() const { return ObservationModel::kMono; }
  // A new per-session state; nullptr for stateless (mono-only) encoders. The
  // encoder must outlive its sessions.
  virtual std::unique_ptr<EncoderSession> NewSession() const { return nullptr; }
  // Sessions of this encoder alive now (created and not yet destroyed).
  virtual int64_t live_sessions() const { return 0; }
  // One frame of a session with the requested model, reading and updating
  // 'session' (from this encoder's NewSession; may be null for stateless
  // encoders). The default runs EncodeFrame and reports kMono; it is
  // InvalidArgument for a model not in models().
  virtual absl::StatusOr<EncodedFrame> Encode(const EncoderFrame& frame, ObservationModel requested,
                                              EncoderSession* session);
};

// A manifest's "matching" object as EncoderMatching (unset members stay unset).
EncoderMatching MatchingFromManifest(const ModelManifest& manifest);

// Loads the encoder a model directory holds (see model_manifest.h for the
// layout), choosing the implementation from the manifest's "kind" ("mono":
// MonoRayEncoder, "fused": MultiFrameRayEncoder, both with default options). Errors:
// FailedPrecondition when 'model_dir' is empty (no model configured: RGB cannot be localized);
// NotFound when the directory, its manifest.json or its ONNX file is missing;
// InvalidArgument for a malformed manifest or network; DataLoss when the ONNX
// file does not match the manifest's hash. Messages name the file and field.
absl::StatusOr<std::unique_ptr<RayEncoderInterface>> LoadRayEncoder(const std::string& model_dir);

}  // namespace floc::core

#endif  // FLOC_CORE_RAY_ENCODER_H_
