// The multi-frame ray encoder (the paper's Ours_m and Ours_f): the mono
// network, F3Loc's multi-view network over a per-session window of frames,
// and the learned selection that fuses them (training/floc_train/multiview.py
// is the reference; a model directory's fixtures.json pins the two against
// each other).
//
// Per frame (kind "fused" manifest, model_manifest.h):
//  1. the shared inputs (encoder_input.h) from the RGB frame;
//  2. the frame graph -> C x W column features (W = multiview.columns); a
//     shared-trunk model's frame graph (multiview.frame_mono_output) also
//     gives the mono distribution, so the mono graph does not run again for
//     this frame;
//  3. the session window is moved by the frame's relative motion (poses of
//     the kept frames in the new frame's body frame) and reset when the
//     motion is a gap (MultiFrameOptions) or the camera changed;
//  4. with a full window (multiview.sources earlier frames): the plane sweep
//     (plane_sweep.h) -> the cost graph -> D x W multi-view probabilities;
//  5. fused: the mono probabilities resized to W columns and blended with
//     the selection MLP's weights; hard rule: mono when the window's
//     positions barely moved, else multi-view;
//  6. expected column depths -> rays at the frame's bearings.
// A model that cannot run yet (window filling, after a reset) falls back to
// mono and says why (EncodedFrame::fallback_reason).
//
// Frames and units: as mono_encoder.h; relative motions are core::Pose2 of
// the new frame in the previous frame's body frame (x forward, y left, yaw
// CCW; metres, radians), as EncoderFrame::relative_motion.
//
// Memory: a session holds its window (the last frames' column features,
// ~62 KB for the shipped model), freed with the session. The encoder itself
// keeps one plane-sweep volume ((C + 1) x D x W floats, 2.7 MB for the
// shipped model) per frame it has encoded concurrently, reused by every
// session for its lifetime: at most one per worker thread.
//
// Thread-safety: the encoder is safe for concurrent use (each graph has a
// DnnNetPool); a session (NewSession) is used by one thread at a time.
#ifndef FLOC_CORE_MULTIFRAME_ENCODER_H_
#define FLOC_CORE_MULTIFRAME_ENCODER_H_

#include <atomic>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"
#include "core/dnn_pool.h"
#include "core/model_manifest.h"
#include "core/mono_encoder.h"
#include "core/ray_encoder.h"
#include "core/scratch_pool.h"

namespace floc::core {

struct MultiFrameOptions {
  MonoEncoderOptions mono;  // max_networks also bounds the frame and cost graphs' pools
  // A relative motion longer than this (metres) or turning more (radians)
  // resets the window: the earlier frames no longer overlap the new one
  // usefully, or the client's motion is wrong.
  double max_step_m = 2.0;
  double max_turn_rad = 1.2;
  absl::Status Validate() const;
};

// The multi-view half's output for one frame, for tests and diagnostics.
struct MultiFramePrediction {
  ObservationModel model = ObservationModel::kMono;
  std::string fallback_reason;
  std::vector<double> column_depths;  // metres, 40 (mono) or multiview.columns columns
  std::vector<double> column_std;
  std::vector<double> mono_depths;   // the mono network's 40 columns (when it ran)
  std::vector<double> multi_depths;  // the multi-view network's columns (when it ran)
  std::optional<std::pair<double, double>> selection_weights;  // (mono, multi-view)

  // Where the time went, milliseconds of this call (0 for a stage that did not
  // run): shared inputs (alignment, resize, tensors), the mono graph, the frame
  // graph, the C++ plane sweep, the cost graph, and the whole Predict call. A
  // shared-trunk model's frame graph computes the mono distribution too: its
  // time is in frame_ms and mono_ms stays 0 unless only mono was asked for.
  struct Timings {
    double prepare_ms = 0, mono_ms = 0, frame_ms = 0, sweep_ms = 0, cost_ms = 0, total_ms = 0;
  } timings;
};

class MultiFrameRayEncoder : public RayEncoderInterface {
 public:
  // Loads a kind "fused" model directory: the manifest, the three ONNX
  // files (each checked against its SHA-256) and one forward pass of each
  // graph on blank inputs to check their shapes. Errors as
  // MonoRayEncoder::Load, naming the file and field.
  static absl::StatusOr<std::unique_ptr<MultiFrameRayEncoder>> Load(
      const std::string& model_dir, const MultiFrameOptions& options = {});
  ~MultiFrameRayEncoder() override;

  // Single frame: the mono network alone.
  absl::StatusOr<Rays> EncodeFrame(const EncoderFrame& frame) override;
  std::string version() const override { return mono_->version(); }
  EncoderMatching matching() const override { return mono_->matching(); }
  std::vector<ObservationModel> models() const override;
  ObservationModel default_model() const override { return ObservationModel::kFused; }
  std::unique_ptr<EncoderSession> NewSession() const override;
  int64_t live_sessions() const override { return live_sessions_.load(); }
  // 'session' must come from this encoder's NewSession (InvalidArgument if
  // null or foreign for a model other than mono).
  absl::StatusOr<EncodedFrame> Encode(const EncoderFrame& frame, ObservationModel requested,
                                      EncoderSession* session) override;

  // Steps 1-6 without the rays.
  absl::StatusOr<MultiFramePrediction> Predict(const EncoderFrame& frame,
                                               ObservationModel requested, EncoderSession* session);

  const ModelManifest& manifest() const { return mono_->manifest(); }

 private:
  MultiFrameRayEncoder(MultiFrameOptions options, std::unique_ptr<MonoRayEncoder> mono,
                       std::unique_ptr<DnnNetPool> frame, std::unique_ptr<DnnNetPool> cost);
  // Predict without its total time.
  absl::StatusOr<MultiFramePrediction> RunStages(const EncoderFrame& frame,
                                                 ObservationModel requested,
                                                 EncoderSession* session);
  // The frame graph's outputs: column features, and for a shared-trunk model
  // the mono probabilities (D x 40, depth-major; empty otherwise).
  struct FrameOutputs {
    std::vector<float> features;
    std::vector<float> mono_probabilities;
  };
  absl::StatusOr<FrameOutputs> Features(const EncoderInputs& in);
  // Plane sweep and cost graph; adds their times to '*timings' (may be null).
  absl::StatusOr<std::vector<float>> MultiViewProbabilities(
      const std::vector<float>& features, const EncoderFrame& frame, EncoderSession* session,
      MultiFramePrediction::Timings* timings = nullptr);
  std::pair<double, double> Selection(const std::vector<double>& inputs) const;

  const MultiFrameOptions options_;
  const std::unique_ptr<MonoRayEncoder> mono_;
  const std::unique_ptr<DnnNetPool> frame_pool_;
  const std::unique_ptr<DnnNetPool> cost_pool_;
  mutable std::atomic<int64_t> live_sessions_{0};
  ScratchPool cost_volumes_;  // the plane sweep's (C + 1) x D x W volume, reused across frames
};

}  // namespace floc::core

#endif  // FLOC_CORE_MULTIFRAME_ENCODER_H_
