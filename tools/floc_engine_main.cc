// floc-engine: exercise the engine on one floorplan without the service.
//
//   floc-engine --map building.yaml            # ROS map_server YAML + image
//   floc-engine --map map.png --f3loc          # F3Loc map.png (0.01 m/px)
//   options: --cache DIR  --cell M  --headings N  --range M  --fov DEG
//            --poses N (single-frame trials)  --track N (frames of tracking)
//            --seed S  --dense (no tracking window)  --kidnap-at K
//            --globals N (global-localization trials)  --belief-mb MB
//
// It builds (or loads from --cache) the ray table, then (1) localizes N
// random free-space poses from exact rays of a camera with --fov, reporting
// the error of F3Loc's argmax and of floc's refined estimate, and (2) tracks a
// random walk of --track frames with noisy odometry, reporting the error after
// convergence, and (3) runs --globals trials of global localization (a
// fresh session without a hint walking up to --global-frames frames),
// reporting how many converge, how fast, how often a filter searching on
// blocks handed over to a window that missed the true pose, and any frame
// reported tracking more than 1 m off. Poses are in the floorplan's world frame: metres, radians, x
// right, y up, yaw CCW from +x.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "core/floorplan.h"
#include "core/localizer.h"
#include "core/parallel.h"
#include "core/ray_caster.h"
#include "core/raymap.h"

namespace {

using floc::core::Pose2;

struct Args {
  std::string map;
  bool f3loc = false;
  std::string cache;
  double cell = 0.1, range = 10.0, fov_deg = 90.0;
  int headings = 36, poses = 20, track = 200, kidnap_at = -1, globals = 0, global_frames = 60;
  double belief_mb = -1;  // < 0: the filter's default budget
  bool dense = false, verbose = false;
  unsigned seed = 1;
};

double Ms(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

int main(int argc, char** argv) {
  namespace core = floc::core;
  Args args;
  CLI::App app{"floc-engine: the engine on one floorplan, without the service"};
  app.add_option("--map", args.map, "ROS map_server YAML, or F3Loc map.png with --f3loc")
      ->required();
  app.add_flag("--f3loc", args.f3loc, "--map is an F3Loc map.png (0.01 m/px)");
  app.add_option("--cache", args.cache, "ray-table cache directory");
  app.add_option("--cell", args.cell, "cell size, metres")->check(CLI::Range(0.01, 2.0));
  app.add_option("--headings", args.headings, "heading bins")->check(CLI::Range(4, 720));
  app.add_option("--range", args.range, "ray-table range, metres")->check(CLI::Range(0.5, 65.0));
  app.add_option("--fov", args.fov_deg, "camera horizontal FoV, degrees")
      ->check(CLI::Range(50.0, 120.0));
  app.add_option("--poses", args.poses, "single-frame trials")->check(CLI::Range(0, 100000));
  app.add_option("--track", args.track, "frames of tracking")->check(CLI::Range(0, 1000000));
  app.add_option("--seed", args.seed, "random seed");
  app.add_flag("--dense", args.dense, "histogram filter without its tracking window");
  app.add_flag("--verbose", args.verbose, "tracking: print every frame, not every 25th");
  app.add_option("--kidnap-at", args.kidnap_at,
                 "tracking: teleport the camera to a random pose at this frame")
      ->check(CLI::Range(1, 1000000));
  app.add_option("--globals", args.globals, "global-localization trials")
      ->check(CLI::Range(0, 100000));
  app.add_option("--global-frames", args.global_frames, "frames per global-localization trial")
      ->check(CLI::Range(1, 100000));
  app.add_option("--belief-mb", args.belief_mb,
                 "filter belief budget in MB (0: none; larger maps search on blocks)")
      ->check(CLI::Range(0.0, 1e6));
  // CLI11 rejects '--headings 4.7' for an int option instead of truncating,
  // and --help prints the options and exits 0.
  CLI11_PARSE(app, argc, argv);
  auto loaded = args.f3loc ? core::LoadF3LocMap(args.map) : core::LoadRosMap(args.map);
  if (!loaded.ok()) {
    std::fprintf(stderr, "error: cannot load floorplan: %s\n", loaded.status().ToString().c_str());
    return 1;
  }
  auto floorplan = std::make_shared<const core::Floorplan>(std::move(*loaded));
  std::printf("floorplan %s: %d x %d px at %.3f m/px (%.1f x %.1f m), hash %.12s\n",
              args.map.c_str(), floorplan->width(), floorplan->height(), floorplan->resolution(),
              floorplan->width_m(), floorplan->height_m(), floorplan->content_hash().c_str());

  core::ThreadPool pool(1);  // plus the calling thread: both cores
  core::RayTableOptions topt;
  topt.cell_size_m = std::max(args.cell, floorplan->resolution());
  topt.num_headings = args.headings;
  topt.max_range_m = args.range;
  auto t0 = std::chrono::steady_clock::now();
  bool rebuilt = true;
  auto table = args.cache.empty()
                   ? core::RayTable::Build(*floorplan, topt, &pool)
                   : core::RayTable::LoadOrBuild(*floorplan, topt, args.cache, &pool, &rebuilt);
  if (!table.ok()) {
    std::fprintf(stderr, "error: ray table: %s\n", table.status().ToString().c_str());
    return 1;
  }
  auto shared_table = std::make_shared<const core::RayTable>(std::move(*table));
  std::printf("ray table %d x %d cells x %d headings, %lld free cells, %.1f MB, %s in %.0f ms\n",
              shared_table->width(), shared_table->height(), shared_table->num_headings(),
              static_cast<long long>(shared_table->num_free_cells()),
              shared_table->memory_bytes() / 1e6, rebuilt ? "built" : "loaded", Ms(t0));
  auto caster = std::make_shared<const core::RayCaster>(*core::RayCaster::Create(*floorplan));

  const auto camera =
      core::PinholeIntrinsics::FromHorizontalFov(640, 480, args.fov_deg * core::kPi / 180);
  const auto bearings = core::DefaultMatchingBearings(camera);
  std::mt19937 rng(args.seed);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  auto random_free_pose = [&]() {
    for (;;) {
      const int cx = static_cast<int>(u01(rng) * shared_table->width());
      const int cy = static_cast<int>(u01(rng) * shared_table->height());
      if (cx >= shared_table->width() || cy >= shared_table->height() ||
          !shared_table->IsFreeCell(cx, cy)) {
        continue;
      }
      const Eigen::Vector2d c = shared_table->CellCentre(cx, cy);
      const Pose2 map_pose{c.x() + (u01(rng) - 0.5) * topt.cell_size_m,
                           c.y() + (u01(rng) - 0.5) * topt.cell_size_m,
                           (u01(rng) * 2 - 1) * core::kPi};
      if (caster->Cast(map_pose.translation(), 0, 1) < 0.3) continue;  // not hugging a wall
      return map_pose;
    }
  };
  auto exact_rays = [&](const Pose2& map_pose) {
    core::Rays r;
    r.bearings = bearings;
    for (double b : bearings)
      r.ranges.push_back(caster->Cast(map_pose.translation(), map_pose.yaw + b, args.range));
    return r;
  };

  core::LocalizerOptions lopt;
  lopt.filter.window.enabled = !args.dense;
  if (args.belief_mb >= 0) {
    lopt.filter.window.max_belief_bytes =
        args.belief_mb == 0 ? 0
                            : std::max<int64_t>(65536, static_cast<int64_t>(args.belief_mb * 1e6));
  }
  std::normal_distribution<double> n01(0.0, 1.0);
  // One step of a walk: 0.2 m forward through free space, turning away from
  // walls; returns the noisy odometry a phone would report.
  auto walk = [&](Pose2* truth) {
    Pose2 step{0.2, 0.0, 0.1 * n01(rng)};
    const Pose2 next = *truth * step;
    const int cx = static_cast<int>(next.x / topt.cell_size_m);
    const int cy = static_cast<int>(next.y / topt.cell_size_m);
    const bool ok = cx >= 0 && cy >= 0 && cx < shared_table->width() &&
                    cy < shared_table->height() && shared_table->IsFreeCell(cx, cy) &&
                    caster->Cast(truth->translation(), truth->yaw, 1.0) >= 0.6;
    if (!ok) step = {0.0, 0.0, 0.6};
    *truth = *truth * step;
    return Pose2{step.x * (1 + 0.03 * n01(rng)), 0.01 * n01(rng), step.yaw + 0.01 * n01(rng)};
  };
  if (args.poses > 0) {
    int good_argmax = 0, good_refined = 0;
    double ms = 0;
    for (int i = 0; i < args.poses; ++i) {
      const Pose2 truth_map = random_free_pose();
      auto loc = core::Localizer::Create(floorplan, shared_table, lopt, &pool, caster);
      if (!loc.ok()) {
        std::fprintf(stderr, "error: %s\n", loc.status().ToString().c_str());
        return 1;
      }
      t0 = std::chrono::steady_clock::now();
      auto r = (*loc)->Step(std::nullopt, exact_rays(truth_map));
      ms += Ms(t0);
      if (!r.ok()) {
        std::fprintf(stderr, "error: %s\n", r.status().ToString().c_str());
        return 1;
      }
      const Pose2 truth = floorplan->MapToWorld(truth_map);
      auto err = [&](const Pose2& p) { return std::hypot(p.x - truth.x, p.y - truth.y); };
      good_argmax += err(r->estimate.argmax_pose) < 0.1;
      good_refined += err(r->estimate.pose) < 0.1;
    }
    std::printf(
        "single frame, %zu exact rays over %.0f deg, %d poses: within 0.1 m argmax %.0f%%, "
        "refined %.0f%%; %.1f ms per frame\n",
        bearings.size(), args.fov_deg, args.poses, 100.0 * good_argmax / args.poses,
        100.0 * good_refined / args.poses, ms / args.poses);
  }

  if (args.track > 0) {
    auto loc = core::Localizer::Create(floorplan, shared_table, lopt, &pool, caster);
    if (!loc.ok()) {
      std::fprintf(stderr, "error: %s\n", loc.status().ToString().c_str());
      return 1;
    }
    Pose2 truth = random_free_pose();
    int first_tracking = -1, kidnapped_at = -1, relocalized_at = -1, windowed = 0;
    double sum_err = 0, worst = 0, ms = 0, max_filter_mb = 0;
    int counted = 0;
    std::vector<double> tracking_ms;  // frames reported tracking, after convergence
    for (int i = 0; i < args.track; ++i) {
      if (i == args.kidnap_at) {
        truth = random_free_pose();
        kidnapped_at = i;
      }
      std::optional<Pose2> odom;
      if (i > 0) odom = walk(&truth);
      const core::Rays rays = exact_rays(truth);
      t0 = std::chrono::steady_clock::now();
      auto r = (*loc)->Step(odom, rays);
      const double frame_ms = Ms(t0);
      ms += frame_ms;
      if (!r.ok()) {
        std::fprintf(stderr, "error: %s\n", r.status().ToString().c_str());
        return 1;
      }
      const Pose2 t_world = floorplan->MapToWorld(truth);
      const double e = std::hypot(r->estimate.pose.x - t_world.x, r->estimate.pose.y - t_world.y);
      windowed += (*loc)->filter().windowed();
      max_filter_mb = std::max(max_filter_mb, (*loc)->filter().memory_bytes() / 1e6);
      if (first_tracking >= 0 && r->estimate.status == core::TrackStatus::kTracking) {
        tracking_ms.push_back(frame_ms);
      }
      if (kidnapped_at >= 0 && relocalized_at < 0 &&
          r->estimate.status == core::TrackStatus::kTracking && e < 0.5) {
        relocalized_at = i;
      }
      if (first_tracking < 0 && r->estimate.status == core::TrackStatus::kTracking)
        first_tracking = i;
      if (first_tracking >= 0) {
        sum_err += e;
        worst = std::max(worst, e);
        ++counted;
      }
      if (args.verbose || i % 25 == 0 || i + 1 == args.track) {
        std::printf(
            "frame %4d  true (%7.2f, %7.2f, %6.1f deg)  est (%7.2f, %7.2f, %6.1f deg)  "
            "err %.2f m  r68 %.2f m  %s\n",
            i, t_world.x, t_world.y, t_world.yaw * 180 / core::kPi, r->estimate.pose.x,
            r->estimate.pose.y, r->estimate.pose.yaw * 180 / core::kPi, e,
            r->estimate.horizontal_radius_68_m, core::TrackStatusName(r->estimate.status));
      }
    }
    if (first_tracking < 0) {
      std::printf("tracking: never converged in %d frames\n", args.track);
    } else {
      std::printf(
          "tracking: converged at frame %d; after that mean error %.3f m, worst %.3f m; "
          "%.1f ms per frame\n",
          first_tracking, sum_err / counted, worst, ms / args.track);
    }
    std::sort(tracking_ms.begin(), tracking_ms.end());
    auto pct = [&](double q) {
      return tracking_ms.empty() ? 0.0
                                 : tracking_ms[static_cast<size_t>(q * (tracking_ms.size() - 1))];
    };
    std::printf(
        "%s filter: tracking frames %zu, median %.1f ms, p90 %.1f ms, max %.1f ms; windowed %.0f%% "
        "of frames; filter state at most %.1f MB, now %.2f MB\n",
        args.dense ? "dense" : "windowed", tracking_ms.size(), pct(0.5), pct(0.9), pct(1.0),
        100.0 * windowed / args.track, max_filter_mb, (*loc)->filter().memory_bytes() / 1e6);
    if (kidnapped_at >= 0) {
      if (relocalized_at >= 0) {
        std::printf("kidnapped at frame %d: tracking within 0.5 m again after %d frames\n",
                    kidnapped_at, relocalized_at - kidnapped_at);
      } else {
        std::printf("kidnapped at frame %d: not relocalized by the last frame\n", kidnapped_at);
      }
    }
  }

  if (args.globals > 0) {
    int converged = 0, handovers = 0, missed = 0, wrong_tracking = 0, block_factor = 1;
    std::vector<int> frames_to_converge;
    std::vector<double> first_ms;
    double max_filter_mb = 0;
    for (int g = 0; g < args.globals; ++g) {
      auto loc = core::Localizer::Create(floorplan, shared_table, lopt, &pool, caster);
      if (!loc.ok()) {
        std::fprintf(stderr, "error: %s\n", loc.status().ToString().c_str());
        return 1;
      }
      const core::HistogramFilter& filter = (*loc)->filter();
      block_factor = filter.block_factor();
      Pose2 truth = random_free_pose();
      bool on_blocks = filter.blocks();
      for (int i = 0; i < args.global_frames; ++i) {
        std::optional<Pose2> odom;
        if (i > 0) odom = walk(&truth);
        t0 = std::chrono::steady_clock::now();
        auto r = (*loc)->Step(odom, exact_rays(truth));
        if (i == 0) first_ms.push_back(Ms(t0));
        if (!r.ok()) {
          std::fprintf(stderr, "error: %s\n", r.status().ToString().c_str());
          return 1;
        }
        max_filter_mb = std::max(max_filter_mb, filter.memory_bytes() / 1e6);
        if (on_blocks && !filter.blocks()) {
          // A hand-over: the window must hold the true pose's cell.
          ++handovers;
          const int cx = static_cast<int>(truth.x / topt.cell_size_m);
          const int cy = static_cast<int>(truth.y / topt.cell_size_m);
          missed += !filter.window().Contains(cx, cy);
        }
        on_blocks = filter.blocks();
        const Pose2 t_world = floorplan->MapToWorld(truth);
        const double e = std::hypot(r->estimate.pose.x - t_world.x, r->estimate.pose.y - t_world.y);
        if (r->estimate.status != core::TrackStatus::kTracking) continue;
        if (e > 1.0) ++wrong_tracking;
        if (e < 0.5) {
          ++converged;
          frames_to_converge.push_back(i + 1);
          break;
        }
      }
    }
    std::sort(frames_to_converge.begin(), frames_to_converge.end());
    std::sort(first_ms.begin(), first_ms.end());
    std::printf(
        "global localization, %d trials of up to %d frames (blocks of %d x %d cells): tracking "
        "within 0.5 m in %d (%.0f%%), median after %d frames; hand-overs from blocks %d, of "
        "which missed the true pose %d; frames tracking > 1 m off %d; first frame median "
        "%.0f ms; filter state at most %.1f MB\n",
        args.globals, args.global_frames, block_factor, block_factor, converged,
        100.0 * converged / args.globals,
        frames_to_converge.empty() ? -1 : frames_to_converge[frames_to_converge.size() / 2],
        handovers, missed, wrong_tracking, first_ms[first_ms.size() / 2], max_filter_mb);
  }
  return 0;
}
