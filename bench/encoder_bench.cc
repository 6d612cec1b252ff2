// Observation-model benchmarks: the learned encoders on one 640x480 RGB frame,
// stage by stage, as flocd runs them (one caller; OpenCV's own thread pool as
// the process left it, both cores of the reference machine).
//
// Run: ./build/bench/floc_encoder_bench --benchmark_repetitions=5
//        --benchmark_report_aggregates_only=true   (medians)
// Models: FLOC_MODEL_DIR / FLOC_FUSED_MODEL_DIR, default the shipped mono and
// fused models (FLOC_DEFAULT_MODEL_DIR / FLOC_DEFAULT_FUSED_MODEL_DIR in the
// top-level CMakeLists.txt); a benchmark whose model is missing reports an
// error and the rest still run.
//
// Counters (ms per frame, averaged over the iterations of one repetition):
// prepare = gravity alignment, resize and input tensors; mono / frame / cost
// = the three ONNX graphs; sweep = the C++ plane sweep between them.
//
// Frames and units: milliseconds; the synthetic frame's camera is upright
// (gravity along +y of the image), 90 deg horizontal field of view, and each
// frame moves 0.3 m forward and turns 0.05 rad (metres, radians) from the last.
#include <benchmark/benchmark.h>

#include <memory>
#include <opencv2/imgproc.hpp>
#include <random>
#include <span>
#include <string>
#include <vector>

#include "core/geometry.h"
#include "core/mono_encoder.h"
#include "core/multiframe_encoder.h"
#include "core/plane_sweep.h"
#include "core/testing/model_dirs.h"

namespace floc::bench {
namespace {

using core::ObservationModel;

// A textured 640x480 frame (the graphs' cost does not depend on content, but
// the plane sweep's validity masks do a little, so the frame is not blank).
core::EncoderFrame TestFrame() {
  core::EncoderFrame f;
  f.rgb.create(480, 640, CV_8UC3);
  cv::RNG rng(7);
  rng.fill(f.rgb, cv::RNG::UNIFORM, 0, 256);
  cv::GaussianBlur(f.rgb, f.rgb, cv::Size(9, 9), 3.0);
  f.intrinsics = core::PinholeIntrinsics::FromHorizontalFov(640, 480, core::kPi / 2);
  f.relative_motion = core::Pose2{0.3, 0.0, 0.05};
  return f;
}

void BM_MonoEncodeFrame(benchmark::State& state) {
  static absl::StatusOr<std::unique_ptr<core::MonoRayEncoder>> enc = core::MonoRayEncoder::Load(
      core::testing::ModelDirFromEnv("FLOC_MODEL_DIR", FLOC_BENCH_MODEL_DIR));
  if (!enc.ok()) {
    state.SkipWithError(std::string(enc.status().message()).c_str());
    return;
  }
  const core::EncoderFrame frame = TestFrame();
  double prepare = 0, net = 0;
  for (auto _ : state) {
    absl::StatusOr<core::MonoPrediction> p = (*enc)->PredictColumns(frame);
    if (!p.ok()) {
      state.SkipWithError(std::string(p.status().message()).c_str());
      return;
    }
    prepare += p->preprocess_ms;
    net += p->inference_ms;
    benchmark::DoNotOptimize(p->column_depths.data());
  }
  state.counters["prepare_ms"] = benchmark::Counter(prepare, benchmark::Counter::kAvgIterations);
  state.counters["mono_ms"] = benchmark::Counter(net, benchmark::Counter::kAvgIterations);
}
BENCHMARK(BM_MonoEncodeFrame)->Unit(benchmark::kMillisecond);

// Arg: the observation model (ObservationModel's value): fused, multi-view or
// mono through the fused model, each with a full window.
void BM_MultiFramePredict(benchmark::State& state) {
  static absl::StatusOr<std::unique_ptr<core::MultiFrameRayEncoder>> enc =
      core::MultiFrameRayEncoder::Load(
          core::testing::ModelDirFromEnv("FLOC_FUSED_MODEL_DIR", FLOC_BENCH_FUSED_DIR));
  if (!enc.ok()) {
    state.SkipWithError(std::string(enc.status().message()).c_str());
    return;
  }
  const auto model = static_cast<ObservationModel>(state.range(0));
  state.SetLabel(core::ObservationModelName(model));
  const core::EncoderFrame frame = TestFrame();
  std::unique_ptr<core::EncoderSession> session = (*enc)->NewSession();
  for (int i = 0; i < 4; ++i) {  // fill the window (and warm the networks)
    if (!(*enc)->Predict(frame, ObservationModel::kMultiView, session.get()).ok()) {
      state.SkipWithError("warm-up frame failed");
      return;
    }
  }
  core::MultiFramePrediction::Timings sum;
  for (auto _ : state) {
    absl::StatusOr<core::MultiFramePrediction> p = (*enc)->Predict(frame, model, session.get());
    if (!p.ok() || !p->fallback_reason.empty()) {
      state.SkipWithError(p.ok() ? p->fallback_reason.c_str()
                                 : std::string(p.status().message()).c_str());
      return;
    }
    const auto& t = p->timings;
    sum.prepare_ms += t.prepare_ms, sum.mono_ms += t.mono_ms, sum.frame_ms += t.frame_ms;
    sum.sweep_ms += t.sweep_ms, sum.cost_ms += t.cost_ms;
    benchmark::DoNotOptimize(p->column_depths.data());
  }
  const auto avg = [](double v) {
    return benchmark::Counter(v, benchmark::Counter::kAvgIterations);
  };
  state.counters["prepare_ms"] = avg(sum.prepare_ms);
  state.counters["mono_ms"] = avg(sum.mono_ms);
  state.counters["frame_ms"] = avg(sum.frame_ms);
  state.counters["sweep_ms"] = avg(sum.sweep_ms);
  state.counters["cost_ms"] = avg(sum.cost_ms);
}
BENCHMARK(BM_MultiFramePredict)
    ->Arg(static_cast<int>(ObservationModel::kFused))
    ->Arg(static_cast<int>(ObservationModel::kMultiView))
    ->Arg(static_cast<int>(ObservationModel::kMono))
    ->Unit(benchmark::kMillisecond);

// The plane sweep alone at the shipped model's sizes: 32 channels, 160
// columns, 128 depths, 3 sources.
void BM_PlaneSweepCost(benchmark::State& state) {
  constexpr int kChannels = 32, kColumns = 160, kDepths = 128, kSources = 3;
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-1.f, 1.f);
  auto features = [&] {
    std::vector<float> f(kChannels * kColumns);
    for (float& v : f) v = u(rng);
    return f;
  };
  const std::vector<float> ref = features();
  std::vector<std::vector<float>> src;
  for (int i = 0; i < kSources; ++i) src.push_back(features());
  const std::vector<std::span<const float>> spans(src.begin(), src.end());
  const std::vector<core::Pose2> poses = {
      {-0.9, 0.05, -0.15}, {-0.6, 0.03, -0.1}, {-0.3, 0, -0.05}};
  std::vector<double> depths(kDepths);
  for (int i = 0; i < kDepths; ++i) depths[i] = 0.1 + 14.9 * i / (kDepths - 1);
  const std::vector<float> xn = core::ColumnXn(320, 320, 640, kColumns);
  std::vector<float> cost;
  for (auto _ : state) {
    if (!core::PlaneSweepCost(ref, spans, poses, kChannels, xn, depths, &cost).ok()) {
      state.SkipWithError("plane sweep failed");
      return;
    }
    benchmark::DoNotOptimize(cost.data());
  }
}
BENCHMARK(BM_PlaneSweepCost)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace floc::bench

BENCHMARK_MAIN();
