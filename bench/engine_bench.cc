// Engine benchmarks. Run: ./build/bench/floc_engine_bench
// (add --benchmark_repetitions=5 --benchmark_report_aggregates_only=true for
// medians). Every kernel runs on a pool of 1 worker + the calling thread, i.e.
// both cores of the reference machine.
#include <benchmark/benchmark.h>

#include <cmath>
#include <map>
#include <memory>

#include "bench/bench_maps.h"
#include "core/filter.h"
#include "core/likelihood.h"
#include "core/localizer.h"
#include "core/parallel.h"
#include "core/raymap.h"

namespace floc::bench {
namespace {

using core::Pose2;

core::ThreadPool& Pool() {
  static core::ThreadPool pool(1);
  return pool;
}

struct World {
  std::unique_ptr<core::Floorplan> map;
  std::unique_ptr<core::RayTable> table;
  Pose2 start;  // where the camera stands (map = world frame), >= 1.2 m from walls
};

// The first pose on a spiral out of 'centre' that is free with 1.2 m of
// clearance all round (room for the benchmarks' 0.8 m walk).
Pose2 ClearPose(const core::Floorplan& map, Eigen::Vector2d centre, double yaw) {
  for (double r = 0; r < 50; r += 0.1) {
    for (double a = 0; a < 2 * core::kPi; a += 0.05) {
      const Eigen::Vector2d p = centre + r * Eigen::Vector2d(std::cos(a), std::sin(a));
      bool clear = true;
      for (int k = 0; k < 16 && clear; ++k) {
        clear = core::CastRay(map, p, k * core::kPi / 8, 2.0) > 1.2;
      }
      if (clear) return {p.x(), p.y(), yaw};
    }
  }
  return {centre.x(), centre.y(), yaw};
}

// Arg 20, 50, 200: office grids of that size (200 m is issue 14's large
// floor: 2000 x 2000 cells at 0.1 m, 36 headings); arg 0: the procedural
// terminal floor (180 m x 151 m: 1800 x 1510 cells). Built once each.
const World& GetWorld(int size_m) {
  static std::map<int, World> worlds;
  World& w = worlds[size_m];
  if (w.map == nullptr) {
    w.map = std::make_unique<core::Floorplan>(size_m == 0 ? MakeTerminalFloor()
                                                          : MakeOfficeGrid(size_m));
    w.table = std::make_unique<core::RayTable>(*core::RayTable::Build(*w.map, {}, &Pool()));
    w.start = size_m == 0
                  ? ClearPose(*w.map, {0.5 * w.map->width_m(), 0.5 * w.map->height_m()}, 0.4)
                  : Pose2{7.3, 6.1, 0.4};
  }
  return w;
}

core::Rays MakeRays(const World& w, int n, double spacing) {
  core::Rays r;
  r.bearings = core::EquiangularBearings(n, spacing);
  const Pose2& p = w.start;
  for (double b : r.bearings)
    r.ranges.push_back(core::CastRay(*w.map, p.translation(), p.yaw + b, 10));
  return r;
}

void BM_RayTableBuild(benchmark::State& state) {
  const core::Floorplan map =
      state.range(0) == 0 ? MakeTerminalFloor() : MakeOfficeGrid(state.range(0));
  int64_t free_cells = 0;
  double bytes = 0;
  for (auto _ : state) {
    auto table = core::RayTable::Build(map, {}, &Pool());
    free_cells = table->num_free_cells();
    bytes = static_cast<double>(table->memory_bytes());
    benchmark::DoNotOptimize(table);
  }
  const double cells = std::ceil(map.width_m() / 0.1) * std::ceil(map.height_m() / 0.1);
  // Table bytes (tiles, their index, the free mask) per free (cell, heading).
  state.counters["B_per_free_pose"] = bytes / (double(free_cells) * 36);
  state.counters["table_MB"] = bytes / 1e6;
  // Grid cell-headings per second (tiles away from free space are skipped).
  state.counters["rays/s"] =
      benchmark::Counter(cells * 36, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["map_px"] = map.width() * double(map.height());
  state.counters["map_w_m"] = map.width_m();
  state.counters["map_h_m"] = map.height_m();
  state.counters["free_frac"] = double(free_cells) / cells;
}
BENCHMARK(BM_RayTableBuild)
    ->Arg(20)
    ->Arg(50)
    ->Arg(200)
    ->Arg(0)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// Decoding the table into the matcher's float rows (RayTable::ReadRun), all
// headings of one 2048-cell span of the 50 m floor per iteration, at the
// start of a row (whole tiles) and at an odd offset (partial ones).
void BM_TableRead(benchmark::State& state) {
  const World& w = GetWorld(50);
  const int len = 2048;
  const int64_t c0 = int64_t{w.table->width()} * 100 + state.range(0);
  std::vector<float> rows(static_cast<size_t>(w.table->num_headings()) * len);
  for (auto _ : state) {
    for (int o = 0; o < w.table->num_headings(); ++o) {
      w.table->ReadRun(o, c0, len, rows.data() + static_cast<size_t>(o) * len);
    }
    benchmark::DoNotOptimize(rows.data());
  }
  state.counters["values/s"] = benchmark::Counter(double(len) * w.table->num_headings(),
                                                  benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_TableRead)->Arg(0)->Arg(3);

void BM_Match(benchmark::State& state, core::MatchMode mode, int rays, int samples) {
  const World& w = GetWorld(state.range(0));
  const core::Rays r = MakeRays(
      w, rays, mode == core::MatchMode::kF3Loc ? w.table->heading_step() : 1.7 / (rays - 1));
  core::LikelihoodOptions opt;
  opt.mode = mode;
  opt.heading_samples = samples;
  core::LikelihoodVolume vol;
  for (auto _ : state) {
    auto s = core::ComputeLikelihood(*w.table, r, opt, &vol, &Pool());
    benchmark::DoNotOptimize(s);
  }
  state.counters["poses/s"] = benchmark::Counter(double(w.table->num_cells()) * 36,
                                                 benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK_CAPTURE(BM_Match, f3loc_11rays, core::MatchMode::kF3Loc, 11, 1)
    ->Arg(20)
    ->Arg(50)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_Match, general_11rays_1sample, core::MatchMode::kGeneral, 11, 1)
    ->Arg(20)
    ->Arg(50)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_Match, general_11rays_3samples, core::MatchMode::kGeneral, 11, 3)
    ->Arg(20)
    ->Arg(50)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_Match, general_40rays_1sample, core::MatchMode::kGeneral, 40, 1)
    ->Arg(20)
    ->Arg(50)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// The whole-map measurement update of a fused pass: arg 1 = 1, the table's
// cells (MultiplyByLikelihood); f > 1, blocks of f x f cells scored by their
// best cell (MultiplyByPooledLikelihood), what a large map's global search runs.
void BM_WholeMapUpdate(benchmark::State& state) {
  const World& w = GetWorld(state.range(0));
  const int f = static_cast<int>(state.range(1));
  const core::Rays r = MakeRays(w, 11, 0.17);
  const int64_t blocks =
      int64_t{(w.table->width() + f - 1) / f} * ((w.table->height() + f - 1) / f);
  std::vector<float> belief(static_cast<size_t>(blocks) * w.table->num_headings(), 1.0f);
  for (auto _ : state) {
    auto s = f == 1 ? core::MultiplyByLikelihood(*w.table, r, {}, &belief, &Pool())
                    : core::MultiplyByPooledLikelihood(*w.table, f, r, {}, belief.data(), &Pool());
    benchmark::DoNotOptimize(s);
  }
  state.counters["belief_MB"] = belief.size() * sizeof(float) / 1e6;
}
BENCHMARK(BM_WholeMapUpdate)
    ->Args({50, 1})
    ->Args({200, 1})
    ->Args({200, 4})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// One filter step: motion update (predict) + measurement update.
void BM_FilterStep(benchmark::State& state) {
  const World& w = GetWorld(state.range(0));
  auto filter = *core::HistogramFilter::Create(*w.table, {}, &Pool());
  core::LikelihoodVolume vol;
  (void)core::ComputeLikelihood(*w.table, MakeRays(w, 11, 0.17), {}, &vol, &Pool());
  for (auto _ : state) {
    (void)filter->Predict({0.3, 0.05, 0.1});
    (void)filter->Update(vol);
  }
  state.counters["state_MB"] = filter->memory_bytes() / 1e6;
}
BENCHMARK(BM_FilterStep)->Arg(20)->Arg(50)->Unit(benchmark::kMillisecond)->UseRealTime();

// The same step with plan walls crossable (FilterOptions.wall_crossing): the
// worst case, a dense belief with mass against every wall.
void BM_FilterStepWallCrossing(benchmark::State& state) {
  const World& w = GetWorld(state.range(0));
  core::FilterOptions options;
  options.wall_crossing.crossing_probability = 0.3;
  auto filter = *core::HistogramFilter::Create(*w.table, options, &Pool());
  core::LikelihoodVolume vol;
  (void)core::ComputeLikelihood(*w.table, MakeRays(w, 11, 0.17), {}, &vol, &Pool());
  for (auto _ : state) {
    (void)filter->Predict({0.3, 0.05, 0.1});
    (void)filter->Update(vol);
  }
}
BENCHMARK(BM_FilterStepWallCrossing)
    ->Arg(20)
    ->Arg(50)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

void BM_FilterEstimate(benchmark::State& state) {
  const World& w = GetWorld(state.range(0));
  auto filter = *core::HistogramFilter::Create(*w.table, {}, &Pool());
  core::LikelihoodVolume vol;
  (void)core::ComputeLikelihood(*w.table, MakeRays(w, 11, 0.17), {}, &vol, &Pool());
  (void)filter->Update(vol);
  for (auto _ : state) benchmark::DoNotOptimize(filter->Estimate());
}
BENCHMARK(BM_FilterEstimate)->Arg(20)->Arg(50)->Unit(benchmark::kMillisecond)->UseRealTime();

// A whole Localizer frame as a session runs it: predict, fused match + update
// (default options: general mode, asymmetric cost, 3 heading samples),
// estimate and multi-frame refinement, while tracking. Args: map size (m),
// window (1: the default windowed filter, 0: dense). Windowed frames include
// the periodic full-map re-examinations (1 in reexamine_every).
void BM_LocalizerFrame(benchmark::State& state) {
  const World& w = GetWorld(state.range(0));
  auto map = std::make_shared<const core::Floorplan>(*w.map);
  auto table = std::make_shared<const core::RayTable>(*w.table);
  core::LocalizerOptions options;
  // range(1): 0 dense, 1 windowed (defaults), 2 windowed with the
  // re-examination uncapped (every reexamine_every-th row of any map).
  options.filter.window.enabled = state.range(1) != 0;
  if (state.range(1) == 2) options.filter.window.reexamine_max_cells = 0;
  auto loc = *core::Localizer::Create(map, table, options, &Pool());
  Pose2 truth = w.start;
  const auto bearings = core::EquiangularBearings(11, 0.17);
  auto rays_at = [&](const Pose2& p) {
    core::Rays r;
    r.bearings = bearings;
    for (double b : bearings)
      r.ranges.push_back(core::CastRay(*w.map, p.translation(), p.yaw + b, 10));
    return r;
  };
  // Start from a 1 m pose hint (a session's prior) and settle.
  loc->ResetToPose(truth, 1.0, 0.3);
  for (int i = 0; i < 10; ++i)
    (void)loc->Step(i ? std::optional<Pose2>(Pose2{}) : std::nullopt, rays_at(truth));
  // 2 cm a frame, 0.8 m forth and back: the walk stays in the room (a
  // camera walked through a wall sees nothing the map explains).
  int tracking = 0, frames = 0, windowed = 0;
  double window_cells = 0, stage_ms[3] = {0, 0, 0};
  for (auto _ : state) {
    state.PauseTiming();
    const Pose2 step{(frames / 40) % 2 == 0 ? 0.02 : -0.02, 0.0, 0.0};
    truth = truth * step;
    const core::Rays r = rays_at(truth);
    state.ResumeTiming();
    auto result = loc->Step(step, r);
    tracking += result.ok() && result->estimate.status == core::TrackStatus::kTracking;
    windowed += loc->filter().windowed();
    if (result.ok()) {
      stage_ms[0] += result->timings.predict_ms;
      stage_ms[1] += result->timings.likelihood_ms + result->timings.update_ms;
      stage_ms[2] += result->timings.estimate_ms;
    }
    window_cells += loc->filter().window().cells();
    ++frames;
    benchmark::DoNotOptimize(result);
  }
  state.counters["tracking_frac"] = frames ? double(tracking) / frames : 0;
  state.counters["filter_MB"] = loc->filter().memory_bytes() / 1e6;
  state.counters["table_MB"] = w.table->memory_bytes() / 1e6;
  state.counters["windowed_frac"] = frames ? double(windowed) / frames : 0;
  state.counters["window_cells"] = frames ? window_cells / frames : 0;
  state.counters["predict_ms"] = frames ? stage_ms[0] / frames : 0;
  state.counters["update_ms"] = frames ? stage_ms[1] / frames : 0;
  state.counters["estimate_ms"] = frames ? stage_ms[2] / frames : 0;
}
// Windowed runs walk a fixed 120 frames (2.4 m), so every variant and
// repetition sees the same walk; the dense reference runs as long as the
// library decides (it costs up to 0.6 s a frame).
BENCHMARK(BM_LocalizerFrame)
    ->Args({20, 1})
    ->Args({50, 1})
    ->Args({200, 1})
    ->Args({200, 2})
    ->Args({0, 1})
    ->Iterations(120)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_LocalizerFrame)
    ->Args({50, 0})
    ->Args({200, 0})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// Global localization: one frame from a uniform prior (the first frame of a
// session without a hint), predict excluded.
void BM_UniformPriorFrame(benchmark::State& state) {
  const World& w = GetWorld(state.range(0));
  auto map = std::make_shared<const core::Floorplan>(*w.map);
  auto table = std::make_shared<const core::RayTable>(*w.table);
  // range(1): 1 the default belief budget (a 200 m floor is searched on
  // 0.4 m blocks), 0 no budget (the dense belief, 576 MB at 200 m).
  core::LocalizerOptions options;
  if (state.range(1) == 0) options.filter.window.max_belief_bytes = 0;
  auto loc = *core::Localizer::Create(map, table, options, &Pool());
  const core::Rays r = MakeRays(w, 11, 0.17);
  for (auto _ : state) {
    state.PauseTiming();
    loc->Reset();
    state.ResumeTiming();
    auto result = loc->Step(std::nullopt, r);
    benchmark::DoNotOptimize(result);
  }
  state.counters["filter_MB"] = loc->filter().memory_bytes() / 1e6;
  state.counters["block_cells"] = loc->filter().block_factor();
}
BENCHMARK(BM_UniformPriorFrame)
    ->Args({50, 1})
    ->Args({200, 1})
    ->Args({200, 0})
    ->Args({0, 1})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace
}  // namespace floc::bench

BENCHMARK_MAIN();
