#include "core/ray_encoder.h"

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "core/model_manifest.h"
#include "core/mono_encoder.h"
#include "core/multiframe_encoder.h"

namespace floc::core {

EncoderMatching MatchingFromManifest(const ModelManifest& manifest) {
  const ModelManifest::Matching& m = manifest.matching;
  EncoderMatching out;
  if (m.cost == "l1") out.cost = RobustCost::kL1;
  if (m.cost == "truncated_l1") out.cost = RobustCost::kTruncatedL1;
  if (m.cost == "asymmetric") out.cost = RobustCost::kAsymmetric;
  if (m.cost == "beam_mixture") out.cost = RobustCost::kBeamMixture;
  if (m.scale > 0) out.scale = m.scale;
  if (m.ray_spacing_deg > 0) out.ray_spacing_rad = m.ray_spacing_deg * kPi / 180.0;
  if (m.range_scale_samples > 0) out.range_scale_samples = m.range_scale_samples;
  if (m.range_scale_max > 0) out.range_scale_max = m.range_scale_max;
  return out;
}

void ApplyEncoderMatching(const EncoderMatching& matching, const ExplicitMatching& keep,
                          LikelihoodOptions* options, double* ray_spacing_rad) {
  if (matching.cost.has_value() && !keep.cost) options->cost = *matching.cost;
  if (matching.scale.has_value() && !keep.scale) options->scale = *matching.scale;
  if (matching.ray_spacing_rad.has_value() && !keep.ray_spacing) {
    *ray_spacing_rad = *matching.ray_spacing_rad;
  }
  if (keep.range_scales || options->mode != MatchMode::kGeneral ||
      options->cost == RobustCost::kBeamMixture) {
    return;
  }
  if (matching.range_scale_samples.has_value()) {
    options->range_scale_samples = *matching.range_scale_samples;
  }
  if (matching.range_scale_max.has_value()) options->range_scale_max = *matching.range_scale_max;
}

std::string ObservationModelName(ObservationModel model) {
  switch (model) {
    case ObservationModel::kMono:
      return "mono";
    case ObservationModel::kMultiView:
      return "multi";
    case ObservationModel::kFused:
      return "fused";
    case ObservationModel::kHardRule:
      return "hard_rule";
  }
  return "unknown";
}

absl::StatusOr<EncodedFrame> RayEncoderInterface::Encode(const EncoderFrame& frame,
                                                         ObservationModel requested,
                                                         EncoderSession* /*session*/) {
  if (requested != ObservationModel::kMono) {
    return absl::InvalidArgumentError(absl::StrCat("the model ", version(),
                                                   " runs only the mono observation model, not ",
                                                   ObservationModelName(requested)));
  }
  absl::StatusOr<Rays> rays = EncodeFrame(frame);
  if (!rays.ok()) return rays.status();
  EncodedFrame out;
  out.rays = *std::move(rays);
  return out;
}

absl::StatusOr<std::unique_ptr<RayEncoderInterface>> LoadRayEncoder(const std::string& model_dir) {
  if (model_dir.empty()) {
    return absl::FailedPreconditionError(
        "no learned ray encoder is configured (empty model directory), so RGB observations "
        "cannot be localized; set a model directory or send depth images or rays instead");
  }
  absl::StatusOr<ModelManifest> manifest = ReadModelManifest(model_dir);
  if (!manifest.ok()) return manifest.status();
  // ReadModelManifest accepts only the kinds this build implements.
  if (manifest->kind == "mono") {
    absl::StatusOr<std::unique_ptr<MonoRayEncoder>> mono = MonoRayEncoder::Load(model_dir);
    if (!mono.ok()) return mono.status();
    return std::unique_ptr<RayEncoderInterface>(std::move(*mono));
  }
  if (manifest->kind == "fused") {
    absl::StatusOr<std::unique_ptr<MultiFrameRayEncoder>> mf =
        MultiFrameRayEncoder::Load(model_dir);
    if (!mf.ok()) return mf.status();
    return std::unique_ptr<RayEncoderInterface>(std::move(*mf));
  }
  return absl::InvalidArgumentError(
      absl::StrCat(model_dir, "/manifest.json: kind \"", manifest->kind, "\" is not supported"));
}

}  // namespace floc::core
