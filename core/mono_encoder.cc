#include "core/mono_encoder.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <utility>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "core/stopwatch.h"

namespace floc::core {
namespace {

using Clock = StopwatchClock;

// Checks a probability blob against the manifest's 1 x D x 1 x C.
absl::Status CheckProbabilities(const cv::Mat& prob, const ModelManifest& m) {
  const int num_depths = static_cast<int>(m.output.depths_m.size());
  const int columns = m.output.columns;
  if (prob.type() != CV_32F || prob.dims != 4 || prob.size[0] != 1 || prob.size[1] != num_depths ||
      prob.size[2] != 1 || prob.size[3] != columns || !prob.isContinuous()) {
    return absl::InvalidArgumentError(
        absl::StrCat("network output '", m.output.name, "' is ", MatShapeString(prob), " (type ",
                     cv::typeToString(prob.type()), ") but the manifest says 1x", num_depths, "x1x",
                     columns, " float32 (output.depths_m count x output.columns)"));
  }
  return absl::OkStatus();
}

}  // namespace

absl::Status MonoEncoderOptions::Validate() const {
  if (max_networks < 0 || max_networks > 1024) {
    return absl::InvalidArgumentError(absl::StrCat(
        "MonoEncoderOptions.max_networks must be in [0, 1024] (0 = one per hardware thread), got ",
        max_networks));
  }
  if (!std::isfinite(uncertainty_relative_sigma) || !(uncertainty_relative_sigma > 0)) {
    return absl::InvalidArgumentError(
        "MonoEncoderOptions.uncertainty_relative_sigma must be finite and > 0");
  }
  return absl::OkStatus();
}

absl::StatusOr<std::unique_ptr<MonoRayEncoder>> MonoRayEncoder::Load(
    const std::string& model_dir, const MonoEncoderOptions& options) {
  if (absl::Status s = options.Validate(); !s.ok()) return s;
  absl::StatusOr<ModelManifest> manifest = ReadModelManifest(model_dir);
  if (!manifest.ok()) return manifest.status();
  absl::StatusOr<std::string> onnx = ReadVerifiedModelFile(*manifest);
  if (!onnx.ok()) return onnx.status();
  const std::string where = manifest->onnx_path();
  absl::StatusOr<std::unique_ptr<DnnNetPool>> pool = DnnNetPool::Create(
      std::move(*onnx), DnnNetPool::ResolveMaxNetworks(options.max_networks), where);
  if (!pool.ok()) return pool.status();
  auto enc = std::unique_ptr<MonoRayEncoder>(
      new MonoRayEncoder(std::move(*manifest), options, std::move(*pool)));
  // One forward pass on a blank frame checks the graph against the manifest
  // (input names and sizes, output name and shape) and does OpenCV's
  // one-time layer setup, so the first real frame does not pay for it.
  const int H = enc->manifest_.input.height, W = enc->manifest_.input.width;
  EncoderInputs blank{cv::Mat(std::vector<int>{1, 5, H, W}, CV_32F, cv::Scalar(0)),
                      cv::Mat(std::vector<int>{1, 1, H, W}, CV_32F, cv::Scalar(1))};
  if (absl::StatusOr<std::vector<float>> p = enc->Probabilities(blank); !p.ok()) {
    return absl::InvalidArgumentError(absl::StrCat(
        where, ": the network does not run as the manifest describes (inputs \"image\" 1x5x", H,
        "x", W, " and \"mask\" 1x1x", H, "x", W, "): ", p.status().message()));
  }
  return enc;
}

MonoRayEncoder::MonoRayEncoder(ModelManifest manifest, MonoEncoderOptions options,
                               std::unique_ptr<DnnNetPool> pool)
    : manifest_(std::move(manifest)),
      options_(options),
      pool_(std::move(pool)),
      inputs_(manifest_.input) {}

MonoRayEncoder::~MonoRayEncoder() = default;

int MonoRayEncoder::num_networks() const { return pool_->size(); }

absl::StatusOr<std::vector<float>> MonoRayEncoder::Probabilities(const EncoderInputs& inputs,
                                                                 double* wait_ms) {
  absl::StatusOr<cv::Mat> prob =
      pool_->Run({{"image", inputs.image}, {"mask", inputs.mask}}, manifest_.output.name, wait_ms);
  if (!prob.ok()) return prob.status();
  if (absl::Status s = CheckProbabilities(*prob, manifest_); !s.ok()) return s;
  const float* p = prob->ptr<float>();
  return std::vector<float>(p, p + prob->total());
}

absl::StatusOr<MonoPrediction> MonoRayEncoder::PredictColumns(const EncoderFrame& frame) {
  const auto start = Clock::now();
  absl::StatusOr<EncoderInputs> in = inputs_.Build(frame);
  if (!in.ok()) return in.status();
  MonoPrediction out;
  out.preprocess_ms = MsSince(start);
  const auto t_net = Clock::now();
  absl::StatusOr<std::vector<float>> prob = Probabilities(*in, &out.wait_ms);
  if (!prob.ok()) return absl::InternalError(prob.status().message());
  out.inference_ms = MsSince(t_net) - out.wait_ms;
  ColumnExpectation(prob->data(), manifest_.output.depths_m, manifest_.output.columns,
                    &out.column_depths, &out.column_std);
  out.total_ms = MsSince(start);
  return out;
}

absl::StatusOr<Rays> MonoRayEncoder::EncodeFrame(const EncoderFrame& frame) {
  absl::StatusOr<MonoPrediction> pred = PredictColumns(frame);
  if (!pred.ok()) return pred.status();
  const std::vector<double> bearings =
      frame.bearings.empty() ? DefaultMatchingBearings(frame.intrinsics) : frame.bearings;
  absl::StatusOr<Rays> rays = RaysFromColumnDepths(pred->column_depths, frame.intrinsics, bearings);
  if (!rays.ok()) return rays.status();
  if (options_.weight_by_uncertainty) {
    // The spreads go through the same interpolation and 1 / cos(bearing) as
    // the depths (floored so that a zero spread is not read as invalid).
    std::vector<double> spread = pred->column_std;
    for (double& v : spread) v = std::max(v, 1e-12);
    absl::StatusOr<Rays> sr = RaysFromColumnDepths(spread, frame.intrinsics, bearings);
    if (!sr.ok()) return sr.status();
    rays->weights.assign(rays->size(), 0.0f);
    for (size_t r = 0; r < rays->size(); ++r) {
      if (!rays->is_valid(r) || !sr->is_valid(r) || !(rays->ranges[r] > 0)) continue;
      const double rel = sr->ranges[r] / (options_.uncertainty_relative_sigma * rays->ranges[r]);
      rays->weights[r] = static_cast<float>(1.0 / (1.0 + rel * rel));
    }
  }
  return rays;
}

EncoderMatching MonoRayEncoder::matching() const { return MatchingFromManifest(manifest_); }

}  // namespace floc::core
