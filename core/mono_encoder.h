// The learned mono ray encoder: one RGB frame + intrinsics + gravity -> a
// depth distribution per image column (an ONNX network run with OpenCV's dnn
// module on the CPU) -> planar rays.
//
// Pipeline (fixtures.json in a model directory pins it against Python):
//  1-3. the inputs "image" 1x5xHxW and "mask" 1x1xHxW (encoder_input.h:
//     gravity alignment, INTER_AREA resize, normalisation, ray channels);
//  4. "prob" 1xDx1xC: per column k (left to right) a distribution over the
//     manifest's D depth hypotheses; depth_k = sum_d p[d,k] * depth_d and
//     std_k = sqrt(max(0, sum_d p[d,k] * (depth_d - depth_k)^2));
//  5. RaysFromColumnDepths(depths, K, bearings).
//
// Frames and units: column depths and spreads are camera z-depths in metres
// of the upright (gravity-aligned) camera, one per image column centred at
// u = (k + 0.5) * width / C as in ColumnBearings; bearings are upright-frame
// radians CCW from the optical axis (image left positive), see
// observation.h; gravity as in gravity.h (camera frame, pointing down).
//
// Thread-safety: EncodeFrame, PredictColumns, Prepare, Probabilities and
// version() are safe to call concurrently from any number of threads; each
// forward pass borrows a network from a DnnNetPool (dnn_pool.h) of at most
// MonoEncoderOptions::max_networks networks.
#ifndef FLOC_CORE_MONO_ENCODER_H_
#define FLOC_CORE_MONO_ENCODER_H_

#include <memory>
#include <opencv2/core/mat.hpp>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/dnn_pool.h"
#include "core/encoder_input.h"
#include "core/model_manifest.h"
#include "core/observation.h"
#include "core/ray_encoder.h"

namespace floc::core {

struct MonoEncoderOptions {
  // Most networks (inference contexts) alive at once, i.e. the most
  // concurrent forward passes; 0 = std::thread::hardware_concurrency() (at
  // least 1). Further callers wait for a free network.
  int max_networks = 0;
  // Per-ray weights from the predicted spread. Off: every valid ray has
  // weight 1 (Rays::weights left empty). On: weight = 1 / (1 + (s / (
  // uncertainty_relative_sigma * r))^2), where r is the ray's range and s
  // the column spread interpolated at its bearing and divided by
  // cos(bearing) the same way the range is (so s / r is the relative spread
  // of the interpolated column depth); a ray whose spread equals
  // uncertainty_relative_sigma of its range gets weight 0.5.
  bool weight_by_uncertainty = false;
  double uncertainty_relative_sigma = 0.1;  // dimensionless, > 0
  absl::Status Validate() const;
};

// One frame's raw network prediction.
struct MonoPrediction {
  std::vector<double> column_depths;  // metres, C columns, left to right
  std::vector<double> column_std;     // metres, spread of each column's distribution
  double preprocess_ms = 0;           // validation, alignment, resize, tensors
  double wait_ms = 0;                 // waiting for a free network (0 when one was free)
  double inference_ms = 0;            // forward pass (includes creating a network if needed)
  double total_ms = 0;                // the whole PredictColumns call
};

class MonoRayEncoder : public RayEncoderInterface {
 public:
  // Reads and validates the manifest (ReadModelManifest), reads the ONNX
  // file and checks its SHA-256, imports it and runs one forward pass on a
  // blank frame to check that the graph has inputs "image" / "mask" of the
  // manifest's size and an output of 1 x depths x 1 x columns. Errors:
  // NotFound (directory, manifest or ONNX file missing), InvalidArgument
  // (bad manifest or options, an ONNX file OpenCV cannot import or whose
  // shapes disagree with the manifest), DataLoss (hash mismatch).
  static absl::StatusOr<std::unique_ptr<MonoRayEncoder>> Load(
      const std::string& model_dir, const MonoEncoderOptions& options = {});

  ~MonoRayEncoder() override;
  MonoRayEncoder(const MonoRayEncoder&) = delete;
  MonoRayEncoder& operator=(const MonoRayEncoder&) = delete;

  // Rays at frame.bearings (default: DefaultMatchingBearings(intrinsics)).
  // InvalidArgument for a frame that fails the checks of PredictColumns.
  absl::StatusOr<Rays> EncodeFrame(const EncoderFrame& frame) override;

  // The network's column depths and spreads for one frame (steps 1-4 above).
  // InvalidArgument when frame.rgb is empty or not CV_8UC3, its size differs
  // from the intrinsics, the intrinsics or the gravity are invalid;
  // Internal if OpenCV fails.
  absl::StatusOr<MonoPrediction> PredictColumns(const EncoderFrame& frame);

  // Steps 1-3 alone (the inputs every graph of a model shares). Errors as
  // PredictColumns.
  absl::StatusOr<EncoderInputs> Prepare(const EncoderFrame& frame) { return inputs_.Build(frame); }
  // Step 4's raw output for prepared inputs: depths x columns probabilities,
  // depth-major. '*wait_ms' (optional) receives the wait for a free network.
  absl::StatusOr<std::vector<float>> Probabilities(const EncoderInputs& inputs,
                                                   double* wait_ms = nullptr);

  // The manifest's version.
  std::string version() const override { return manifest_.version; }
  // From the manifest's "matching" object.
  EncoderMatching matching() const override;
  const ModelManifest& manifest() const { return manifest_; }
  const MonoEncoderOptions& options() const { return options_; }
  // Networks created so far (<= the resolved max_networks).
  int num_networks() const;

 private:
  MonoRayEncoder(ModelManifest manifest, MonoEncoderOptions options,
                 std::unique_ptr<DnnNetPool> pool);

  const ModelManifest manifest_;
  const MonoEncoderOptions options_;
  const std::unique_ptr<DnnNetPool> pool_;
  EncoderInputBuilder inputs_;
};

}  // namespace floc::core

#endif  // FLOC_CORE_MONO_ENCODER_H_
