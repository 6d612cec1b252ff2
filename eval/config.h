// Evaluation configuration: names for the engine's enums, and benchmark
// suite files (JSON) that list scenes (the floc-synth arguments that make
// them) and experiments (source x ray table x matching options).
//
// Suite file schema (eval/suites/benchmark.json is the reference instance):
//   { "name": str, "description": str,
//     "scenes": [ { "name": str, "synth_args": [str, ...] } ... ],
//     "defaults": { experiment fields },
//     "experiments": [ { "name": str, experiment fields } ... ] }
// Experiment fields (all optional except name): "description", "source"
// (oracle | depth | depth40 | encoder), "encoder_dir", "observation_model"
// (mono | multi | fused | hard_rule; encoder source; default the model's own:
// fused for multi-frame models), "uncertainty_weights"
// (bool: per-ray weights from the learned model's spread), "model_matching"
// (bool: match as flocd does, with the model manifest's calibrated cost, scale
// and ray spacing wherever this experiment does not set them), "headings" (int),
// "cell_size_m", "max_range_m", "mode" (general | f3loc), "cost" (l1 |
// truncated_l1 | asymmetric | beam_mixture), "scale", "truncation_m",
// "short_ray_factor", "range_scale_samples" (int), "range_scale_max"
// (LikelihoodOptions' range-scale search), "refine" (bool), "window_dropped_mass"
// (FilterWindowOptions::dropped_mass), "window_background_multiple"
// (FilterWindowOptions::background_multiple), "single_frame" (bool), "sequences"
// (bool), "single_frame_stride", "single_frame_max_frames",
// "segment_length", "segment_stride", "segments_per_scene",
// "oracle_noise_m", "ray_spacing_deg", "depth_quantile" (DepthToRaysOptions::
// range_quantile, and the scan's quantile), "scan_band_m" ([low, high] metres
// relative to the camera, for depth-scan), "scenes" ([suite scene names];
// default all). Sources: oracle | depth | depth-scan | depth40 | encoder.
// Unknown keys are rejected, so a typo cannot silently change a benchmark.
// Units: metres, degrees only where the key says _deg.
// Thread-safety: pure functions and plain value types.
#ifndef FLOC_EVAL_CONFIG_H_
#define FLOC_EVAL_CONFIG_H_

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/likelihood.h"
#include "eval/runner.h"

namespace floc::eval {

const char* RobustCostName(core::RobustCost cost);
absl::StatusOr<core::RobustCost> ParseRobustCost(const std::string& name);
const char* MatchModeName(core::MatchMode mode);
absl::StatusOr<core::MatchMode> ParseMatchMode(const std::string& name);

struct SuiteScene {
  std::string name;
  std::vector<std::string> synth_args;
};

struct SuiteExperiment {
  ExperimentConfig config;
  std::vector<std::string> scenes;  // empty = all scenes of the suite
};

struct Suite {
  std::string name;
  std::string description;
  std::vector<SuiteScene> scenes;
  std::vector<SuiteExperiment> experiments;
};

// Parses suite JSON text; InvalidArgument naming the offending key.
absl::StatusOr<Suite> ParseSuite(const std::string& json_text);
absl::StatusOr<Suite> LoadSuite(const std::string& path);

// Applies one experiment's JSON fields (an object as text) onto 'config';
// used for the defaults and per-experiment overrides and by the CLI.
absl::Status ApplyExperimentJson(const std::string& json_object_text, ExperimentConfig* config);

}  // namespace floc::eval

#endif  // FLOC_EVAL_CONFIG_H_
