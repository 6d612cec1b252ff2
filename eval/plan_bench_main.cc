// floc-plan-bench: plan versus reality. Renders floc-synth buildings in
// process (benchmark seeds, >= 9,000,001), gives the localizer a plan that
// differs from the building (walls removed, added or shifted, doors drawn
// closed, a raw drawing imported back), and measures single-frame and
// 100-frame tracking metrics and the false-tracking rate; and calibrates the
// scale of plans stated 20 % off (core::ScaleCalibrator) over the first
// 50 m of each tour. Rays are the oracle's, cast in the REAL building, so
// what is measured is the plan's mismatch alone (no network error, no
// furniture); --depth adds rendered depth images (furniture included).
//
//   build/eval/floc-plan-bench --buildings 2 --out out/plan-bench
//
// Prints a markdown table; --out writes plan-bench.json and plan-bench.md.
// Frames and units: metres, radians; world frame of each building.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "core/file_util.h"
#include "core/parallel.h"
#include "core/raymap.h"
#include "core/scale_calibration.h"
#include "eval/config.h"
#include "eval/metrics.h"
#include "eval/report.h"
#include "eval/runner.h"
#include "eval/synth_scene.h"

namespace {

using namespace floc;  // NOLINT: a short main

struct Variant {
  std::string name, description;
  sim::PlanPerturbation plan;
  bool drawing = false;
};

std::vector<Variant> Variants() {
  return {
      {"exact", "the plan is the building", {}, false},
      {"walls-removed-10",
       "10 % of interior walls missing from the plan",
       {.remove_wall_fraction = 0.1},
       false},
      {"walls-20",
       "20 % of interior walls perturbed: 10 % missing, 10 % extra",
       {.remove_wall_fraction = 0.1, .add_wall_fraction = 0.1},
       false},
      {"walls-shifted", "interior walls shifted by up to 0.3 m", {.shift_m = 0.3}, false},
      {"doors-closed-30", "30 % of doors drawn as wall", {.close_door_fraction = 0.3}, false},
      {"mixed",
       "10 % missing, 5 % extra, shifted <= 0.2 m, 20 % of doors closed",
       {.remove_wall_fraction = 0.1,
        .add_wall_fraction = 0.05,
        .shift_m = 0.2,
        .close_door_fraction = 0.2},
       false},
      {"raw-drawing",
       "the exact plan as a raw drawing (text, grid, dimensions) imported",
       {},
       true},
  };
}

struct Row {
  std::string variant, cost, source;
  double single_sr1 = 0, track_sr1 = 0, rmse_all = 0, false_tracking_of_tracking = 0,
         false_tracking_of_all = 0;
  // Frames reported kTracking within 1 m, of all frames: what the honesty
  // costs (a filter that never says tracking is never wrong).
  double right_tracking_of_all = 0;
  int64_t segments = 0, frames = 0;
};

// One JSON line per tracking segment of 'result': per frame the truth (world
// frame), the estimate's position error, the status, and the plan's occupancy
// at the truth and on the straight step from the previous truth ('crossed':
// the step passes a cell the plan does not have free).
void AppendSegmentLines(const std::string& variant, const eval::ExperimentResult& result,
                        std::string* out) {
  for (const eval::SegmentRecord& seg : result.sequence.segments) {
    auto it = result.floorplans.find(seg.scene);
    if (it == result.floorplans.end() || it->second == nullptr) continue;
    const core::Floorplan& plan = *it->second;
    auto cell_free = [&](double wx, double wy) {
      const core::Pose2 m = plan.WorldToMap(core::Pose2{wx, wy, 0});
      return plan.IsFree(static_cast<int>(std::floor(m.x / plan.resolution())),
                         static_cast<int>(std::floor(m.y / plan.resolution())));
    };
    // A per-frame number, null where absent or not finite.
    auto number = [](const std::vector<double>& v, size_t k) {
      return k < v.size() && std::isfinite(v[k]) ? nlohmann::json(v[k]) : nlohmann::json();
    };
    nlohmann::json frames = nlohmann::json::array();
    for (size_t i = 0; i < seg.truth.size(); ++i) {
      const core::Pose2& t = seg.truth[i];
      bool crossed = false;
      if (i > 0) {
        const core::Pose2& p = seg.truth[i - 1];
        const double len = std::hypot(t.x - p.x, t.y - p.y);
        const int steps =
            std::max(1, static_cast<int>(std::ceil(len / (0.25 * plan.resolution()))));
        for (int k = 1; k < steps && !crossed; ++k) {
          const double a = double(k) / steps;
          crossed = !cell_free(p.x + a * (t.x - p.x), p.y + a * (t.y - p.y));
        }
      }
      frames.push_back({t.x, t.y, t.yaw, number(seg.errors, i),
                        i < seg.statuses.size() ? core::TrackStatusName(seg.statuses[i]) : "",
                        cell_free(t.x, t.y), crossed, number(seg.fit_residuals, i),
                        number(seg.top_mode_masses, i), number(seg.second_mode_masses, i)});
    }
    nlohmann::json line = {
        {"variant", variant},
        {"experiment", result.config.name},
        {"cost", eval::RobustCostName(result.config.localizer.likelihood.cost)},
        {"scene", seg.scene},
        {"start_frame", seg.start_frame},
        {"frame_fields",
         {"x", "y", "yaw", "error_m", "status", "plan_free", "crossed_plan_obstacle",
          "fit_residual_m", "top_mode_mass", "second_mode_mass"}},
        {"frames", frames}};
    absl::StrAppend(out, line.dump(), "\n");
  }
}

// Prints 'floc-plan-bench: [context: ]message' and returns 'code' (main's exit code).
int Report(const absl::Status& status, const std::string& context, int code) {
  std::fprintf(stderr, "floc-plan-bench: %s%s%s\n", context.c_str(), context.empty() ? "" : ": ",
               std::string(status.message()).c_str());
  return code;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"floc-plan-bench: localization when the plan differs from the building"};
  int buildings = 2, frames = 300, first_building = 0;
  std::string out, styles_arg = "apartment,office,hall,mall";
  bool depth = false, no_scale = false;
  std::string variants_arg, costs_arg = "l1,truncated_l1,asymmetric";
  double likelihood_scale = 0, truncation_m = 0, wall_crossing = 0, ray_spacing_deg = 10;
  double pass_through_m = 0;
  double sensor_range_m = 10, vio_noise = 0;
  std::string encoder_dir, segments_out, encoder_cost_arg;
  app.add_option("--buildings", buildings, "buildings per style")->check(CLI::Range(1, 20));
  app.add_option("--first-building", first_building,
                 "index of each style's first building (a held-out set: e.g. 2 after choosing "
                 "settings on --buildings 2)")
      ->check(CLI::Range(0, 900));  // seeds stay within the style's block of 1000
  app.add_option("--frames", frames, "tour frames per building (multiple of 100)")
      ->check(CLI::Range(100, 3000));
  app.add_option("--styles", styles_arg, "comma list of apartment, office, hall, mall");
  app.add_option("--out", out, "write plan-bench.json and plan-bench.md here");
  app.add_flag("--depth", depth, "also run rendered depth images (slow: renders every frame)");
  app.add_flag("--no-scale", no_scale, "skip the scale calibration");
  app.add_option("--variants", variants_arg, "comma list of plan variants (default: all)");
  app.add_option("--costs", costs_arg,
                 "comma list of robust costs for the oracle rays ('none': no oracle rows)");
  app.add_option("--encoder", encoder_dir,
                 "also run this learned model on the RGB frames, matched as flocd matches it (its "
                 "manifest's calibrated cost and scale)");
  app.add_option("--encoder-cost", encoder_cost_arg,
                 "--encoder's robust cost instead of its manifest's (e.g. truncated_l1, capped "
                 "at --truncation)");
  app.add_option("--likelihood-scale", likelihood_scale,
                 "likelihood sharpness, log-likelihood per metre (0 = the engine's default; "
                 "for --encoder, its manifest's)");
  app.add_option("--truncation", truncation_m,
                 "robust costs' truncation, metres (0 = the engine's default)")
      ->check(CLI::Range(0.0, 10.0));
  app.add_option("--ray-spacing-deg", ray_spacing_deg,
                 "the oracle's fan: rays this many degrees apart across the field of view "
                 "(10: F3Loc's 11 rays)")
      ->check(CLI::Range(1.0, 30.0));
  app.add_option("--wall-crossing", wall_crossing,
                 "probability that the belief walks through a plan wall at most 0.3 m thick "
                 "(FilterOptions.wall_crossing; 0 = walls impassable)")
      ->check(CLI::Range(0.0, 1.0));
  app.add_option("--pass-through", pass_through_m,
                 "penalty, metres, for a ray that passed the first plan wall (at most 0.3 m "
                 "thick) and hit the one behind it (LikelihoodOptions::pass_through_penalty_m; "
                 "0 = rays stop at the first plan wall)")
      ->check(CLI::Range(0.0, 10.0));
  app.add_option("--sensor-range", sensor_range_m,
                 "scale calibration: the depth sensor's range, metres (rays with nothing "
                 "closer are no-return rays, core::Rays::no_return)")
      ->check(CLI::Range(1.0, 40.0));
  app.add_option("--vio-noise", vio_noise,
                 "scale calibration: odometry noise as a phone's VIO has it, per step: translation "
                 "x (1 + N(0, this)), yaw + N(0, this / 10) rad (0 = the true motion; 0.02: "
                 "floc-synth's VIO drift)")
      ->check(CLI::Range(0.0, 0.2));
  app.add_option("--segments-out", segments_out,
                 "write every tracking segment, frame by frame, as JSON lines here (for failure "
                 "analysis: truth, error, status, and whether the plan has the truth's cell free)");
  CLI11_PARSE(app, argc, argv);
  if (!segments_out.empty()) {
    // WriteFileAtomic needs the directory; --out's is created only at the end.
    std::error_code ec;
    const std::filesystem::path parent = std::filesystem::path(segments_out).parent_path();
    if (!parent.empty()) std::filesystem::create_directories(parent, ec);
  }

  std::vector<sim::BuildingStyle> styles;
  for (const std::string& s : std::vector<std::string>(absl::StrSplit(styles_arg, ','))) {
    absl::StatusOr<sim::BuildingStyle> st = sim::ParseBuildingStyle(s);
    if (!st.ok()) {
      return Report(st.status(), "", 2);
    }
    styles.push_back(*st);
  }
  core::ThreadPool pool(2);
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<Row> rows;
  std::string segment_lines;
  nlohmann::json scale_runs = nlohmann::json::array();

  auto scene_options = [&](sim::BuildingStyle style, int b) {
    eval::SynthSceneOptions so;
    so.seed = 9'100'001 + 1000 * static_cast<uint64_t>(style) + first_building + b;
    so.style = style;
    so.building.min_size_m = 12;
    so.building.max_size_m = 30;
    so.trajectory.frames = frames / 100 * 100;
    so.intrinsics = core::PinholeIntrinsics::FromHorizontalFov(320, 240, 2 * std::atan(4.0 / 3.0));
    return so;
  };

  const std::vector<std::string> wanted =
      variants_arg.empty() ? std::vector<std::string>{}
                           : std::vector<std::string>(absl::StrSplit(variants_arg, ','));
  std::vector<core::RobustCost> costs;
  for (const std::string& c : std::vector<std::string>(absl::StrSplit(costs_arg, ','))) {
    if (c == "none") continue;  // no oracle rows (e.g. --encoder only)
    absl::StatusOr<core::RobustCost> cost = eval::ParseRobustCost(c);
    if (!cost.ok()) {
      return Report(cost.status(), "", 2);
    }
    costs.push_back(*cost);
  }
  core::RobustCost encoder_cost = core::RobustCost::kL1;  // the manifest's unless --encoder-cost
  if (!encoder_cost_arg.empty()) {
    absl::StatusOr<core::RobustCost> parsed = eval::ParseRobustCost(encoder_cost_arg);
    if (!parsed.ok()) {
      return Report(parsed.status(), "--encoder-cost", 2);
    }
    encoder_cost = *parsed;
  }
  for (const Variant& v : Variants()) {
    if (!wanted.empty() && std::find(wanted.begin(), wanted.end(), v.name) == wanted.end())
      continue;
    std::vector<std::unique_ptr<eval::SceneInterface>> owned;
    std::vector<const eval::SceneInterface*> scenes;
    for (sim::BuildingStyle style : styles) {
      for (int b = 0; b < buildings; ++b) {
        eval::SynthSceneOptions so = scene_options(style, b);
        so.plan = v.plan;
        so.plan.seed = so.seed;
        so.plan_from_drawing = v.drawing;
        absl::StatusOr<std::unique_ptr<eval::SceneInterface>> sc = eval::GenerateSynthScene(
            absl::StrCat(sim::BuildingStyleName(style), "-", first_building + b), so);
        if (!sc.ok()) {
          return Report(sc.status(), v.name, 1);
        }
        scenes.push_back(sc->get());
        owned.push_back(std::move(*sc));
      }
    }
    struct Setup {
      eval::SourceKind source;
      core::RobustCost cost;
    };
    std::vector<Setup> setups;
    for (core::RobustCost cost : costs) setups.push_back({eval::SourceKind::kOracle, cost});
    if (depth) setups.push_back({eval::SourceKind::kDepthImage, core::RobustCost::kAsymmetric});
    if (!encoder_dir.empty()) setups.push_back({eval::SourceKind::kEncoder, encoder_cost});
    for (const Setup& s : setups) {
      eval::ExperimentConfig c;
      c.name = absl::StrCat(v.name, "-", eval::SourceKindName(s.source));
      c.source = s.source;
      c.localizer.likelihood.cost = s.cost;
      if (likelihood_scale > 0) c.localizer.likelihood.scale = likelihood_scale;
      if (truncation_m > 0) c.localizer.likelihood.truncation_m = truncation_m;
      c.localizer.filter.wall_crossing.crossing_probability = wall_crossing;
      c.localizer.likelihood.pass_through_penalty_m = pass_through_m;
      c.oracle.bearings.spacing_rad = ray_spacing_deg * eval::kDeg;
      if (s.source == eval::SourceKind::kEncoder) {
        c.encoder_dir = encoder_dir;
        c.model_matching = true;
        c.explicit_cost = !encoder_cost_arg.empty();
        c.explicit_scale = likelihood_scale > 0;
        absl::StatusOr<eval::ExperimentConfig> matched = eval::WithModelMatching(c);
        if (!matched.ok()) {
          return Report(matched.status(), "", 1);
        }
        c = *matched;
      }
      c.single.stride = 4;
      absl::StatusOr<eval::ExperimentResult> r =
          eval::RunExperiment(c, scenes, nullptr, &pool, false);
      if (!r.ok()) {
        return Report(r.status(), c.name, 1);
      }
      if (!segments_out.empty()) {
        // Rewritten after every experiment, so a long run's analysis can start early.
        AppendSegmentLines(v.name, *r, &segment_lines);
        if (absl::Status w = core::WriteFileAtomic(segments_out, segment_lines); !w.ok()) {
          return Report(w, "", 1);
        }
      }
      const eval::ExperimentSummary sum = eval::Summarize(*r);
      Row row;
      row.variant = v.name;
      row.source = eval::SourceKindName(s.source);
      row.cost = sum.cost;
      row.single_sr1 = sum.refined.sr_1m;
      row.track_sr1 = sum.sequence.success_rate.empty() ? 0 : sum.sequence.success_rate[0];
      row.rmse_all = sum.sequence.rmse_all_m;
      row.segments = sum.sequence.num_segments;
      row.frames = row.segments * eval::kSegmentLength;
      row.false_tracking_of_tracking = sum.false_tracking_rate;
      row.false_tracking_of_all =
          row.frames > 0 ? sum.false_tracking_rate * sum.tracking_frames / row.frames : 0;
      row.right_tracking_of_all =
          row.frames > 0 ? (1 - sum.false_tracking_rate) * sum.tracking_frames / row.frames : 0;
      rows.push_back(row);
      std::fprintf(stderr,
                   "%-18s %-7s %-13s single SR@1m %5.1f %%  tracking SR@1m %5.1f %%  "
                   "RMSE %.2f m  false tracking %.2f %% of frames  right tracking %.1f %%\n",
                   v.name.c_str(), row.source.c_str(), row.cost.c_str(), 100 * row.single_sr1,
                   100 * row.track_sr1, row.rmse_all, 100 * row.false_tracking_of_all,
                   100 * row.right_tracking_of_all);
    }
  }

  // Scale calibration: the exact plan stated 20 % small or large.
  if (!no_scale) {
    for (sim::BuildingStyle style : styles) {
      for (int b = 0; b < buildings; ++b) {
        const eval::SynthSceneOptions so = scene_options(style, b);
        absl::StatusOr<std::unique_ptr<eval::SceneInterface>> sc =
            eval::GenerateSynthScene("scale", so);
        if (!sc.ok()) return 1;
        const core::Floorplan& truth = *(*sc)->building_floorplan();
        for (double stated : {0.8, 1.25}) {
          // The plan's pixels at a stated resolution 'stated' x the truth:
          // the true scale is 1 / stated.
          absl::StatusOr<core::Floorplan> plan =
              core::Floorplan::FromImage(truth.ToImage(), truth.resolution() * stated, {}, true);
          if (!plan.ok()) return 1;
          // The session's table; the calibrator builds its own longer one
          // from the plan, as flocd's calibration sessions do.
          absl::StatusOr<core::RayTable> table = core::RayTable::Build(*plan, {}, &pool);
          if (!table.ok()) return 1;
          absl::StatusOr<std::unique_ptr<core::ScaleCalibrator>> cal =
              core::ScaleCalibrator::Create(*plan, *table, {}, &pool);
          if (!cal.ok()) return 1;
          core::Pose2 prev = (*sc)->Pose(0);
          double travelled = 0;
          int used = 0;
          // Fixed seed per walk: the same noise for every run of the bench.
          std::mt19937 rng(static_cast<uint32_t>(so.seed * 2 + (stated > 1 ? 1 : 0)));
          std::normal_distribution<double> unit(0.0, 1.0);
          for (int i = 0; i < (*sc)->num_frames() && travelled < 50.0; ++i) {
            const core::Pose2 pose = (*sc)->Pose(i);
            core::Pose2 motion = core::RelativePose(prev, pose);
            travelled += i > 0 ? std::hypot(motion.x, motion.y) : 0.0;  // the true path
            if (vio_noise > 0) {
              const double f = 1.0 + vio_noise * unit(rng);
              motion = {motion.x * f, motion.y * f, motion.yaw + 0.1 * vio_noise * unit(rng)};
            }
            prev = pose;
            core::Rays rays;
            const core::Pose2 m = truth.WorldToMap(pose);
            for (int k = 0; k < 40; ++k) {
              const double bearing = (k - 19.5) / 39.0 * (std::atan(4.0 / 3.0) * 2);
              rays.bearings.push_back(bearing);
              const double r =
                  core::CastRay(truth, m.translation(), m.yaw + bearing, sensor_range_m);
              rays.ranges.push_back(r);
              // Nothing within the sensor's range: a no-return ray (a bound).
              rays.no_return.push_back(r < sensor_range_m - 1e-6 ? 0 : 1);
            }
            if (!(*cal)->Step(rays, motion).ok()) return 1;
            ++used;
          }
          const core::ScaleEstimate e = (*cal)->Estimate();
          const double true_scale = 1.0 / stated;
          const double err = e.scale / true_scale - 1.0;
          std::fprintf(stderr,
                       "scale %s-%d stated x%.2f: true %.3f, estimate %.3f (%+.1f %%) "
                       "[%.3f, %.3f] %s after %.0f m, %d frames\n",
                       sim::BuildingStyleName(style), first_building + b, stated, true_scale,
                       e.scale, 100 * err, e.interval_low, e.interval_high,
                       e.resolved ? "resolved" : "unresolved", e.travelled_m, used);
          scale_runs.push_back(
              {{"building", absl::StrCat(sim::BuildingStyleName(style), "-", first_building + b)},
               {"stated_factor", stated},
               {"true_scale", true_scale},
               {"estimate", e.scale},
               {"relative_error", err},
               {"interval", {e.interval_low, e.interval_high}},
               {"resolved", e.resolved},
               {"travelled_m", e.travelled_m},
               {"frames", used},
               {"sensor_range_m", sensor_range_m},
               {"vio_noise", vio_noise}});
        }
      }
    }
  }

  std::string md = absl::StrFormat(
      "| plan | source | cost | single-frame SR@1m | tracking SR@1m | RMSE(All) | false tracking "
      "(of all frames) | false tracking (of tracking frames) | tracking within 1 m (of all frames) "
      "| segments |\n|---|---|---|---|---|---|"
      "---|---|---|---|\n");
  for (const Row& r : rows) {
    md += absl::StrFormat(
        "| %s | %s | %s | %.1f %% | %.1f %% | %.2f m | %.2f %% | %.2f %% | %.1f %% | %d |\n",
        r.variant, r.source, r.cost, 100 * r.single_sr1, 100 * r.track_sr1, r.rmse_all,
        100 * r.false_tracking_of_all, 100 * r.false_tracking_of_tracking,
        100 * r.right_tracking_of_all, r.segments);
  }
  if (!scale_runs.empty()) {
    md +=
        "\n| building | plan stated | true scale | estimate | error | 68 % interval | resolved |\n"
        "|---|---|---|---|---|---|---|\n";
    for (const auto& s : scale_runs) {
      md +=
          absl::StrFormat("| %s | x%.2f | %.3f | %.3f | %+.1f %% | %.3f-%.3f | %s |\n",
                          s["building"].get<std::string>(), s["stated_factor"].get<double>(),
                          s["true_scale"].get<double>(), s["estimate"].get<double>(),
                          100 * s["relative_error"].get<double>(), s["interval"][0].get<double>(),
                          s["interval"][1].get<double>(), s["resolved"].get<bool>() ? "yes" : "no");
    }
  }
  const double wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("%s\n(%d buildings per style, %d-frame tours, %.0f s)\n", md.c_str(), buildings,
              frames, wall_s);
  if (!out.empty()) {
    nlohmann::json j;
    j["command"] = absl::StrJoin(std::vector<std::string>(argv, argv + argc), " ");
    j["buildings_per_style"] = buildings;
    j["first_building"] = first_building;
    j["frames"] = frames;
    j["wall_s"] = wall_s;
    for (const Variant& v : Variants()) j["variants"][v.name] = v.description;
    for (const Row& r : rows) {
      j["rows"].push_back({{"plan", r.variant},
                           {"source", r.source},
                           {"cost", r.cost},
                           {"single_sr_1m", r.single_sr1},
                           {"tracking_sr_1m", r.track_sr1},
                           {"rmse_all_m", r.rmse_all},
                           {"false_tracking_of_all", r.false_tracking_of_all},
                           {"false_tracking_of_tracking", r.false_tracking_of_tracking},
                           {"right_tracking_of_all", r.right_tracking_of_all},
                           {"segments", r.segments}});
    }
    j["scale"] = scale_runs;
    std::error_code ec;
    std::filesystem::create_directories(out, ec);
    if (!core::WriteFileAtomic(out + "/plan-bench.json", j.dump(2)).ok() ||
        !core::WriteFileAtomic(out + "/plan-bench.md", md).ok()) {
      std::fprintf(stderr, "floc-plan-bench: cannot write to %s\n", out.c_str());
      return 1;
    }
  }
  return 0;
}
