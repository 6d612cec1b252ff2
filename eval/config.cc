#include "eval/config.h"

#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"

namespace floc::eval {
namespace {

using nlohmann::json;

absl::StatusOr<core::ObservationModel> ParseObservationModel(const std::string& name) {
  for (core::ObservationModel m :
       {core::ObservationModel::kMono, core::ObservationModel::kMultiView,
        core::ObservationModel::kFused, core::ObservationModel::kHardRule}) {
    if (name == core::ObservationModelName(m)) return m;
  }
  return absl::InvalidArgumentError(
      absl::StrCat("unknown observation_model '", name, "' (mono | multi | fused | hard_rule)"));
}

// Applies 'j' (an object) onto 'c'. nlohmann throws on type mismatches; the
// caller converts those into InvalidArgument.
absl::Status ApplyExperiment(const json& j, ExperimentConfig* c, std::vector<std::string>* scenes) {
  if (!j.is_object()) return absl::InvalidArgumentError("experiment must be a JSON object");
  static const std::set<std::string> kKeys = {"name",
                                              "description",
                                              "source",
                                              "encoder_dir",
                                              "observation_model",
                                              "uncertainty_weights",
                                              "model_matching",
                                              "headings",
                                              "cell_size_m",
                                              "max_range_m",
                                              "mode",
                                              "cost",
                                              "scale",
                                              "truncation_m",
                                              "wall_crossing_probability",
                                              "short_ray_factor",
                                              "range_scale_samples",
                                              "range_scale_max",
                                              "refine",
                                              "window_dropped_mass",
                                              "window_background_multiple",
                                              "single_frame",
                                              "sequences",
                                              "single_frame_stride",
                                              "single_frame_max_frames",
                                              "segment_length",
                                              "segment_stride",
                                              "segments_per_scene",
                                              "oracle_noise_m",
                                              "ray_spacing_deg",
                                              "scenes",
                                              "depth_quantile",
                                              "scan_band_m"};
  for (auto it = j.begin(); it != j.end(); ++it) {
    if (!kKeys.contains(it.key())) {
      return absl::InvalidArgumentError(absl::StrCat("unknown experiment key '", it.key(), "'"));
    }
  }
  if (j.contains("name")) c->name = j["name"].get<std::string>();
  if (j.contains("description")) c->description = j["description"].get<std::string>();
  if (j.contains("source")) {
    absl::StatusOr<SourceKind> k = ParseSourceKind(j["source"].get<std::string>());
    if (!k.ok()) return k.status();
    c->source = *k;
  }
  if (j.contains("encoder_dir")) c->encoder_dir = j["encoder_dir"].get<std::string>();
  if (j.contains("observation_model")) {
    absl::StatusOr<core::ObservationModel> m =
        ParseObservationModel(j["observation_model"].get<std::string>());
    if (!m.ok()) return m.status();
    c->observation_model = *m;
  }
  if (j.contains("uncertainty_weights")) {
    c->encoder_uncertainty_weights = j["uncertainty_weights"].get<bool>();
  }
  if (j.contains("model_matching")) c->model_matching = j["model_matching"].get<bool>();
  if (j.contains("cost")) c->explicit_cost = true;
  if (j.contains("scale")) c->explicit_scale = true;
  if (j.contains("ray_spacing_deg")) c->explicit_ray_spacing = true;
  if (j.contains("headings")) c->table.num_headings = j["headings"].get<int>();
  if (j.contains("cell_size_m")) c->table.cell_size_m = j["cell_size_m"].get<double>();
  if (j.contains("max_range_m")) {
    c->table.max_range_m = j["max_range_m"].get<double>();
    c->oracle.max_range_m = c->table.max_range_m;
  }
  core::LikelihoodOptions& l = c->localizer.likelihood;
  if (j.contains("mode")) {
    absl::StatusOr<core::MatchMode> m = ParseMatchMode(j["mode"].get<std::string>());
    if (!m.ok()) return m.status();
    l.mode = *m;
  }
  if (j.contains("cost")) {
    absl::StatusOr<core::RobustCost> r = ParseRobustCost(j["cost"].get<std::string>());
    if (!r.ok()) return r.status();
    l.cost = *r;
  }
  if (j.contains("scale")) l.scale = j["scale"].get<double>();
  if (j.contains("truncation_m")) l.truncation_m = j["truncation_m"].get<double>();
  if (j.contains("wall_crossing_probability")) {
    c->localizer.filter.wall_crossing.crossing_probability =
        j["wall_crossing_probability"].get<double>();
  }
  if (j.contains("short_ray_factor")) l.short_ray_factor = j["short_ray_factor"].get<double>();
  if (j.contains("range_scale_samples")) {
    l.range_scale_samples = j["range_scale_samples"].get<int>();
    c->explicit_range_scales = true;
  }
  if (j.contains("range_scale_max")) {
    l.range_scale_max = j["range_scale_max"].get<double>();
    c->explicit_range_scales = true;
  }
  if (j.contains("refine")) c->localizer.refine_with_observation = j["refine"].get<bool>();
  if (j.contains("window_dropped_mass")) {
    c->localizer.filter.window.dropped_mass = j["window_dropped_mass"].get<double>();
  }
  if (j.contains("window_background_multiple")) {
    c->localizer.filter.window.background_multiple = j["window_background_multiple"].get<double>();
  }
  if (j.contains("single_frame")) c->run_single_frame = j["single_frame"].get<bool>();
  if (j.contains("sequences")) c->run_sequences = j["sequences"].get<bool>();
  if (j.contains("single_frame_stride")) c->single.stride = j["single_frame_stride"].get<int>();
  if (j.contains("single_frame_max_frames")) {
    c->single.max_frames = j["single_frame_max_frames"].get<int>();
  }
  if (j.contains("segment_length")) c->sequence.segment_length = j["segment_length"].get<int>();
  if (j.contains("segment_stride")) c->sequence.segment_stride = j["segment_stride"].get<int>();
  if (j.contains("segments_per_scene")) {
    c->sequence.max_segments_per_scene = j["segments_per_scene"].get<int>();
  }
  if (j.contains("oracle_noise_m")) c->oracle.range_noise_m = j["oracle_noise_m"].get<double>();
  if (j.contains("ray_spacing_deg")) {
    const double spacing = j["ray_spacing_deg"].get<double>() * kDeg;
    c->oracle.bearings.spacing_rad = spacing;
    c->depth.bearings.spacing_rad = spacing;
    c->depth_scan.bearings.spacing_rad = spacing;
    c->column_bearings.spacing_rad = spacing;
  }
  if (j.contains("depth_quantile")) {
    c->depth.depth.range_quantile = j["depth_quantile"].get<double>();
    c->depth_scan.range_quantile = c->depth.depth.range_quantile;
  }
  if (j.contains("scan_band_m")) {
    const std::vector<double> band = j["scan_band_m"].get<std::vector<double>>();
    if (band.size() != 2) return absl::InvalidArgumentError("scan_band_m needs [low, high]");
    c->depth_scan.band_low_m = band[0];
    c->depth_scan.band_high_m = band[1];
  }
  if (j.contains("scenes")) {
    if (scenes == nullptr) return absl::InvalidArgumentError("'scenes' is not allowed here");
    *scenes = j["scenes"].get<std::vector<std::string>>();
  }
  return absl::OkStatus();
}

}  // namespace

const char* RobustCostName(core::RobustCost cost) {
  switch (cost) {
    case core::RobustCost::kL1:
      return "l1";
    case core::RobustCost::kTruncatedL1:
      return "truncated_l1";
    case core::RobustCost::kAsymmetric:
      return "asymmetric";
    case core::RobustCost::kBeamMixture:
      return "beam_mixture";
  }
  return "unknown";
}

absl::StatusOr<core::RobustCost> ParseRobustCost(const std::string& name) {
  if (name == "l1") return core::RobustCost::kL1;
  if (name == "truncated_l1") return core::RobustCost::kTruncatedL1;
  if (name == "asymmetric") return core::RobustCost::kAsymmetric;
  if (name == "beam_mixture") return core::RobustCost::kBeamMixture;
  return absl::InvalidArgumentError(
      absl::StrCat("unknown cost '", name, "' (l1 | truncated_l1 | asymmetric | beam_mixture)"));
}

const char* MatchModeName(core::MatchMode mode) {
  return mode == core::MatchMode::kF3Loc ? "f3loc" : "general";
}

absl::StatusOr<core::MatchMode> ParseMatchMode(const std::string& name) {
  if (name == "f3loc") return core::MatchMode::kF3Loc;
  if (name == "general") return core::MatchMode::kGeneral;
  return absl::InvalidArgumentError(absl::StrCat("unknown mode '", name, "' (general | f3loc)"));
}

absl::Status ApplyExperimentJson(const std::string& json_object_text, ExperimentConfig* config) {
  try {
    return ApplyExperiment(json::parse(json_object_text), config, nullptr);
  } catch (const json::exception& e) {
    return absl::InvalidArgumentError(absl::StrCat("experiment JSON: ", e.what()));
  }
}

absl::StatusOr<Suite> ParseSuite(const std::string& json_text) {
  try {
    const json j = json::parse(json_text);
    if (!j.is_object()) return absl::InvalidArgumentError("suite must be a JSON object");
    static const std::set<std::string> kKeys = {"name",   "description", "seed_policy",
                                                "scenes", "defaults",    "experiments"};
    for (auto it = j.begin(); it != j.end(); ++it) {
      if (!kKeys.contains(it.key())) {
        return absl::InvalidArgumentError(absl::StrCat("unknown suite key '", it.key(), "'"));
      }
    }
    Suite suite;
    suite.name = j.value("name", "");
    suite.description = j.value("description", "");
    if (suite.name.empty()) return absl::InvalidArgumentError("suite.name is empty");
    std::set<std::string> scene_names;
    for (const json& s : j.at("scenes")) {
      SuiteScene scene;
      scene.name = s.at("name").get<std::string>();
      if (s.contains("synth_args"))
        scene.synth_args = s["synth_args"].get<std::vector<std::string>>();
      if (!scene_names.insert(scene.name).second) {
        return absl::InvalidArgumentError(absl::StrCat("duplicate scene '", scene.name, "'"));
      }
      suite.scenes.push_back(std::move(scene));
    }
    ExperimentConfig defaults;
    if (j.contains("defaults")) {
      if (absl::Status st = ApplyExperiment(j["defaults"], &defaults, nullptr); !st.ok()) {
        return absl::InvalidArgumentError(absl::StrCat("suite.defaults: ", st.message()));
      }
    }
    std::set<std::string> names;
    for (const json& e : j.at("experiments")) {
      SuiteExperiment exp;
      exp.config = defaults;
      if (absl::Status st = ApplyExperiment(e, &exp.config, &exp.scenes); !st.ok()) {
        return absl::InvalidArgumentError(
            absl::StrCat("experiment '", e.value("name", "?"), "': ", st.message()));
      }
      for (const std::string& s : exp.scenes) {
        if (!scene_names.contains(s)) {
          return absl::InvalidArgumentError(
              absl::StrCat("experiment '", exp.config.name, "' names unknown scene '", s, "'"));
        }
      }
      if (!names.insert(exp.config.name).second) {
        return absl::InvalidArgumentError(
            absl::StrCat("duplicate experiment '", exp.config.name, "'"));
      }
      suite.experiments.push_back(std::move(exp));
    }
    return suite;
  } catch (const json::exception& e) {
    return absl::InvalidArgumentError(absl::StrCat("suite JSON: ", e.what()));
  }
}

absl::StatusOr<Suite> LoadSuite(const std::string& path) {
  std::ifstream in(path);
  if (!in) return absl::NotFoundError(absl::StrCat("cannot open suite file ", path));
  std::stringstream ss;
  ss << in.rdbuf();
  absl::StatusOr<Suite> suite = ParseSuite(ss.str());
  if (!suite.ok())
    return absl::Status(suite.status().code(), absl::StrCat(path, ": ", suite.status().message()));
  return suite;
}

}  // namespace floc::eval
