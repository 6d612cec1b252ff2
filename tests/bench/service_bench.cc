// Service benchmark: frames per second and per-frame latency (p50 / p99) for
// 1, 4 and 8 concurrent sessions on a synthetic building, through the real
// server (FlocServer on 127.0.0.1, gRPC over loopback TCP, PNG frames decoded
// on the server), next to the same frames run through core directly in one
// process (image already decoded: RaysFromDepthImage or the learned encoder,
// then Localizer::Step). The difference is the gRPC, decoding and session
// overhead. The lock-step service run also reports the frames sent after
// the session's last estimate said TRACKING on their own (p50 / p99): the
// steady state, when matching covers the tracking window instead of the map.
//
// --kind depth (default): depth PNG frames. --kind rgb: RGB PNG frames through
// the learned encoder (--model_dir, default the shipped mono model; a fused
// model runs its default, the fusion, with one window per session); the table
// then also gives the encoder's own time per frame inside flocd (the
// Estimate's rays_ms) at p50 / p99.
//
// --memory_sessions N: instead, the server's memory: resident set size before,
// with N sessions open (each has localized 3 frames) and after all of them
// closed (the process holds client and server; the client's share is small).
//
// --style (default office): the floc-synth style; terminal with --size 99 is
// the largest floor the F3Loc test layout holds (issue 14's large buildings:
// flocd then searches it on blocks until a session tracks).
//
//   floc_service_bench [--kind depth|rgb] [--sessions 1,4,8] [--frames 60] [--size 30]
//                      [--style office|apartment|hall|mall|terminal]
//                      [--width 320 --height 240] [--model_dir DIR] [--out results.md]
//                      [--memory_sessions 64]
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"
#include "core/file_util.h"
#include "core/gravity.h"
#include "core/localizer.h"
#include "core/ray_caster.h"
#include "core/ray_encoder.h"
#include "sdk/dataset_frames.h"
#include "sdk/floc_client.h"
#include "server/conversions.h"
#include "server/options.h"
#include "tests/integration/test_env.h"

namespace {

using Clock = std::chrono::steady_clock;
using namespace floc;

struct Result {
  double fps = 0, p50_ms = 0, p99_ms = 0;
  int frames = 0;
  double encoder_p50_ms = 0, encoder_p99_ms = 0;  // server-side rays_ms (lock-step service runs)
  // Service runs: the frames sent while the session already reported
  // TRACK_STATUS_TRACKING (the steady state: matching on the tracking window,
  // not the whole map), their count and latency.
  int tracking_frames = 0;
  double tracking_p50_ms = 0, tracking_p99_ms = 0;
  // Lock-step service runs: the server's StageTimings per stage (kStageNames),
  // p50 over all frames and over the frames while tracking, and p99 while
  // tracking (where a steady-state frame's tail comes from).
  std::vector<double> stage_p50_ms, stage_tracking_p50_ms, stage_tracking_p99_ms;
};

constexpr const char* kStageNames[] = {"decode", "rays",     "likelihood", "predict",
                                       "update", "estimate", "total"};
constexpr int kNumStages = 7;
constexpr int kRaysStage = 1;  // the encoder's time for RGB sessions

std::vector<double> StageValues(const v1::StageTimings& t) {
  return {t.decode_ms(), t.rays_ms(),     t.likelihood_ms(), t.predict_ms(),
          t.update_ms(), t.estimate_ms(), t.total_ms()};
}

// Every session's values in one vector.
std::vector<double> Pooled(const std::vector<std::vector<double>>& per_session) {
  std::vector<double> all;
  for (const auto& v : per_session) all.insert(all.end(), v.begin(), v.end());
  return all;
}

double Percentile(std::vector<double> v, int pct) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, v.size() * pct / 100)];
}

Result Summarise(std::vector<double> latencies_ms, double wall_s) {
  Result r;
  r.frames = static_cast<int>(latencies_ms.size());
  if (latencies_ms.empty()) return r;
  std::sort(latencies_ms.begin(), latencies_ms.end());
  r.fps = latencies_ms.size() / wall_s;
  r.p50_ms = latencies_ms[latencies_ms.size() / 2];
  r.p99_ms = latencies_ms[std::min(latencies_ms.size() - 1, latencies_ms.size() * 99 / 100)];
  return r;
}

struct CoreFrame {
  cv::Mat depth;
  cv::Mat rgb;  // RGB order (rgb mode)
  Eigen::Vector3d gravity;
  std::optional<core::Pose2> motion;
};

Result RunCore(const sim::F3LocScene& scene, std::shared_ptr<const core::Floorplan> fp,
               std::shared_ptr<const core::RayTable> table,
               std::shared_ptr<const core::RayCaster> caster, const std::vector<CoreFrame>& frames,
               int sessions, core::RayEncoderInterface* encoder) {
  // Match as flocd matches this kind of session: an encoder's rays with the
  // model's calibrated matching (cost, scale, spacing, range-scale search).
  core::LocalizerOptions options;
  std::vector<double> bearings = core::DefaultMatchingBearings(scene.intrinsics);
  if (encoder != nullptr) {
    double spacing = 0;  // stays 0 when the model has no spacing
    core::ApplyEncoderMatching(encoder->matching(), {}, &options.likelihood, &spacing);
    if (spacing > 0) bearings = core::DefaultMatchingBearings(scene.intrinsics, spacing);
  }
  std::vector<std::vector<double>> lat(sessions);
  const auto t0 = Clock::now();
  std::vector<std::thread> threads;
  for (int s = 0; s < sessions; ++s) {
    threads.emplace_back([&, s] {
      auto loc = core::Localizer::Create(fp, table, options, nullptr, caster);
      if (!loc.ok()) return;
      // One encoder session per localization session (multi-frame models
      // keep their window there), running the model's default, as flocd does.
      std::unique_ptr<core::EncoderSession> es =
          encoder != nullptr ? encoder->NewSession() : nullptr;
      for (const CoreFrame& f : frames) {
        const auto a = Clock::now();
        absl::StatusOr<core::Rays> rays;
        if (encoder != nullptr) {
          core::EncoderFrame ef;
          ef.rgb = f.rgb;
          ef.intrinsics = scene.intrinsics;
          ef.gravity = f.gravity;
          ef.bearings = bearings;
          if (f.motion.has_value()) ef.relative_motion = *f.motion;
          absl::StatusOr<core::EncodedFrame> enc =
              encoder->Encode(ef, encoder->default_model(), es.get());
          rays = enc.ok() ? absl::StatusOr<core::Rays>(std::move(enc->rays))
                          : absl::StatusOr<core::Rays>(enc.status());
        } else {
          rays = core::RaysFromDepthImage(f.depth, scene.intrinsics, f.gravity, bearings);
        }
        if (!rays.ok()) continue;
        auto r = (*loc)->Step(f.motion, *rays);
        (void)r;
        lat[s].push_back(std::chrono::duration<double, std::milli>(Clock::now() - a).count());
      }
    });
  }
  for (auto& t : threads) t.join();
  const double wall = std::chrono::duration<double>(Clock::now() - t0).count();
  return Summarise(Pooled(lat), wall);
}

// 'window' frames in flight per stream: 1 = lock-step (latency as a phone
// waiting for each estimate sees it), 2 = the next frame is sent before the
// previous estimate arrives (the server's read-ahead keeps its worker busy).
Result RunService(sdk::FlocClient& client, const sim::F3LocScene& scene,
                  const std::vector<v1::Frame>& frames, int sessions, int window,
                  v1::ObservationKind kind) {
  std::vector<std::string> ids;
  for (int s = 0; s < sessions; ++s) {
    auto info = client.CreateSession(testing::SessionRequest("bench", scene.intrinsics, kind));
    if (!info.ok()) {
      std::fprintf(stderr, "CreateSession: %s\n", info.status().ToString().c_str());
      return {};
    }
    ids.push_back(info->session_id());
  }
  std::vector<std::vector<double>> lat(sessions), tracked(sessions);
  // [stage][session] -> per-frame ms (all frames; frames while tracking).
  std::vector<std::vector<std::vector<double>>> stages(kNumStages,
                                                       std::vector<std::vector<double>>(sessions)),
      stages_tracked = stages;
  const auto t0 = Clock::now();
  std::vector<std::thread> threads;
  for (int s = 0; s < sessions; ++s) {
    threads.emplace_back([&, s] {
      auto stream = client.OpenLocalize(ids[s], std::chrono::minutes(10));
      if (!stream.ok()) return;
      std::vector<Clock::time_point> sent(frames.size());
      size_t next = 0;
      bool tracking = false;  // the last estimate received said TRACKING
      for (size_t i = 0; i < frames.size(); ++i) {
        while (next < frames.size() && next < i + window) {
          sent[next] = Clock::now();
          if (!(*stream)->Send(frames[next]).ok()) return;
          ++next;
        }
        auto e = (*stream)->Receive();
        if (!e.ok()) {
          std::fprintf(stderr, "Localize: %s\n", e.status().ToString().c_str());
          return;
        }
        const double ms = std::chrono::duration<double, std::milli>(Clock::now() - sent[i]).count();
        lat[s].push_back(ms);
        // Lock-step only: with 2 in flight, frame i left before estimate i-1 came back.
        if (window == 1) {
          const std::vector<double> st = StageValues(e->timings());
          for (int k = 0; k < kNumStages; ++k) {
            stages[k][s].push_back(st[k]);
            if (tracking) stages_tracked[k][s].push_back(st[k]);
          }
          if (tracking) tracked[s].push_back(ms);
        }
        tracking = e->status() == v1::TRACK_STATUS_TRACKING;
      }
      (void)(*stream)->Finish();
    });
  }
  for (auto& t : threads) t.join();
  const double wall = std::chrono::duration<double>(Clock::now() - t0).count();
  for (const auto& id : ids) (void)client.CloseSession(id);
  Result r = Summarise(Pooled(lat), wall);
  const std::vector<double> all_enc = Pooled(stages[kRaysStage]);
  r.encoder_p50_ms = Percentile(all_enc, 50);
  r.encoder_p99_ms = Percentile(all_enc, 99);
  const std::vector<double> all_tracked = Pooled(tracked);
  r.tracking_frames = static_cast<int>(all_tracked.size());
  r.tracking_p50_ms = Percentile(all_tracked, 50);
  r.tracking_p99_ms = Percentile(all_tracked, 99);
  for (int k = 0; k < kNumStages; ++k) {
    r.stage_p50_ms.push_back(Percentile(Pooled(stages[k]), 50));
    r.stage_tracking_p50_ms.push_back(Percentile(Pooled(stages_tracked[k]), 50));
    r.stage_tracking_p99_ms.push_back(Percentile(Pooled(stages_tracked[k]), 99));
  }
  return r;
}

// Resident set size of this process, MiB (/proc/self/status VmRSS).
double RssMiB() {
  std::ifstream status("/proc/self/status");  // procfs: no size to read by
  std::string line;
  while (std::getline(status, line)) {
    if (absl::StartsWith(line, "VmRSS:")) return std::atof(line.c_str() + 6) / 1024.0;  // "N kB"
  }
  return -1;
}

// Opens 'n' sessions, localizes 3 frames in each, closes them all; prints RSS
// at each stage. Returns false on an RPC failure.
bool RunMemory(sdk::FlocClient& client, const sim::F3LocScene& scene,
               const std::vector<v1::Frame>& frames, int n, v1::ObservationKind kind) {
  const double before = RssMiB();
  std::vector<std::string> ids;
  for (int s = 0; s < n; ++s) {
    auto info = client.CreateSession(testing::SessionRequest("bench", scene.intrinsics, kind));
    if (!info.ok()) {
      std::fprintf(stderr, "CreateSession %d: %s\n", s, info.status().ToString().c_str());
      return false;
    }
    ids.push_back(info->session_id());
    auto stream = client.OpenLocalize(ids.back(), std::chrono::minutes(2));
    if (!stream.ok()) return false;
    for (size_t i = 0; i < std::min<size_t>(3, frames.size()); ++i) {
      if (!(*stream)->Step(frames[i]).ok()) return false;
    }
    (void)(*stream)->Finish();
  }
  const double open = RssMiB();
  for (const auto& id : ids) (void)client.CloseSession(id);
  const double closed = RssMiB();
  std::printf(
      "memory: RSS %.1f MiB before, %.1f MiB with %d sessions open (%.2f MiB per session), "
      "%.1f MiB after closing them (%.1f MiB above before)\n",
      before, open, n, (open - before) / n, closed, closed - before);
  return true;
}

// A markdown table's title and header: one row per session count, one column per stage.
std::string StageTableHeader(absl::string_view title) {
  std::string md = absl::StrCat("\n", title, ":\n\n| sessions |");
  for (const char* n : kStageNames) absl::StrAppend(&md, " ", n, " |");
  md += "\n|---|";
  for (int k = 0; k < kNumStages; ++k) md += "---|";
  return md + "\n";
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"floc service benchmark: gRPC server vs in-process core"};
  std::string sessions_arg = "1,4,8", out, kind_arg = "depth", model_dir = testing::TestModelDir();
  std::string style = "office";
  int frames = 60, workers = 8, width = 160, height = 120, memory_sessions = 0;
  double size = 30;
  app.add_option("--kind", kind_arg, "depth | rgb (rgb: the learned encoder)");
  app.add_option("--model_dir", model_dir, "model for --kind rgb");
  app.add_option("--width", width, "image width, pixels")->check(CLI::Range(32, 1920));
  app.add_option("--height", height, "image height, pixels")->check(CLI::Range(32, 1920));
  app.add_option("--sessions", sessions_arg, "comma list of concurrent session counts");
  app.add_option("--frames", frames, "frames per session");
  app.add_option("--size", size, "building size, metres")->check(CLI::Range(6.0, 99.0));
  app.add_option("--style", style, "floc-synth building style")
      ->check(CLI::IsMember({"apartment", "office", "hall", "mall", "terminal"}));
  app.add_option("--workers", workers, "server request workers");
  app.add_option("--out", out, "also write a Markdown table here");
  app.add_option("--memory_sessions", memory_sessions,
                 "measure RSS with this many sessions open and after closing them, then exit")
      ->check(CLI::Range(1, 100000));
  CLI11_PARSE(app, argc, argv);
  spdlog::set_level(spdlog::level::warn);
  if (kind_arg != "depth" && kind_arg != "rgb") {
    std::fprintf(stderr, "--kind must be depth or rgb\n");
    return 2;
  }
  const bool rgb = kind_arg == "rgb";
  const v1::ObservationKind kind = rgb ? v1::OBSERVATION_KIND_RGB : v1::OBSERVATION_KIND_DEPTH;
  std::unique_ptr<core::RayEncoderInterface> encoder;
  if (rgb) {
    auto enc = core::LoadRayEncoder(model_dir);
    if (!enc.ok()) {
      std::fprintf(stderr, "model: %s\n", enc.status().ToString().c_str());
      return 1;
    }
    encoder = std::move(*enc);
  }

  testing::DatasetSpec spec;
  spec.frames = frames;
  spec.min_size_m = spec.max_size_m = size;
  spec.style = style;
  spec.seed = 3;
  spec.width = width;
  spec.height = height;
  const std::string root = testing::TestDataset(spec);
  auto scene = testing::LoadFirstScene(root);
  if (root.empty() || !scene.ok()) {
    std::fprintf(stderr, "dataset generation failed\n");
    return 1;
  }
  // Core baseline inputs: the same ROS map the server gets, depth decoded.
  auto fp = core::LoadRosMap(scene->path + "/map_ros.yaml");
  if (!fp.ok()) return 1;
  auto floorplan = std::make_shared<const core::Floorplan>(std::move(*fp));
  auto table = core::RayTable::Build(*floorplan, core::RayTableOptions{});
  auto caster = core::RayCaster::Create(*floorplan);
  if (!table.ok() || !caster.ok()) return 1;
  auto shared_table = std::make_shared<const core::RayTable>(std::move(*table));
  auto shared_caster = std::make_shared<const core::RayCaster>(std::move(*caster));
  std::vector<CoreFrame> core_frames;
  std::vector<v1::Frame> wire_frames;
  Eigen::Vector3d prev_g(0, 1, 0);
  for (size_t i = 0; i < scene->frames.size(); ++i) {
    sdk::FrameBuildOptions build;
    build.kind = kind;
    auto wf = sdk::BuildFrame(*scene, i, build);
    if (!wf.ok()) return 1;
    CoreFrame cf;
    if (rgb) {
      cv::cvtColor(cv::imread(scene->frames[i].rgb_path, cv::IMREAD_COLOR), cf.rgb,
                   cv::COLOR_BGR2RGB);
    } else {
      cf.depth = cv::imread(scene->frames[i].depth_path, cv::IMREAD_ANYDEPTH);
    }
    cf.gravity = Eigen::Vector3d(wf->gravity().x(), wf->gravity().y(), wf->gravity().z());
    if (i > 0 && wf->has_relative_pose()) {
      auto t = server::Pose3FromProto(wf->relative_pose());
      if (t.ok()) cf.motion = core::ProjectMotionToFloor(*t, prev_g, cf.gravity);
    }
    prev_g = cf.gravity;
    core_frames.push_back(std::move(cf));
    wire_frames.push_back(std::move(*wf));
  }

  testing::TempDir dir;
  v1::ServerOptions options = testing::TestServerOptions(dir.path());
  options.mutable_workers()->set_num_workers(workers);
  if (memory_sessions > options.sessions().max_sessions())
    options.mutable_sessions()->set_max_sessions(memory_sessions);
  if (rgb) options.set_model_dir(model_dir);
  auto server = testing::StartServer(options);
  if (server == nullptr) return 1;
  sdk::FlocClient client(server->address(), std::chrono::seconds(60));
  auto up = testing::UploadScene(client, *scene, "bench");
  if (!up.ok()) {
    std::fprintf(stderr, "upload: %s\n", up.status().ToString().c_str());
    return 1;
  }

  if (memory_sessions > 0) {
    const bool ok = RunMemory(client, *scene, wire_frames, memory_sessions, kind);
    server->Shutdown(absl::ZeroDuration());
    return ok ? 0 : 1;
  }
  std::string table_md = absl::StrCat(
      "Building (", style, ") ", up->floorplan().width_m(), " x ", up->floorplan().height_m(),
      " m, ", up->floorplan().precompute().free_cells(), " free cells x ",
      up->floorplan().precompute().ray_table().num_headings(), " headings; ", frames, " ", kind_arg,
      " frames ", scene->intrinsics.width, "x", scene->intrinsics.height, " per session",
      rgb ? absl::StrCat(" (model ", encoder->version(), ")") : "", "; ",
      std::thread::hardware_concurrency(), " hardware threads; server workers ", workers,
      ".\n\n| sessions | core fps | core p50 ms | core p99 ms | service fps (lock-step) | service "
      "p50 ms | "
      "service p99 ms | service fps (2 in flight) | fps overhead (2 in flight) | frames while "
      "tracking | service p50 ms while tracking | service p99 ms while tracking |",
      rgb ? " encoder in flocd p50 ms | encoder p99 ms |" : "",
      "\n|---|---|---|---|---|---|---|---|---|---|---|---|", rgb ? "---|---|" : "", "\n");
  std::printf("%s", table_md.c_str());
  // The server's own stage timings (lock-step), p50 per stage: where a frame's time goes.
  std::string stages_md = StageTableHeader(
      "Server stage timings (lock-step run, p50 ms; all frames / frames while tracking)");
  std::string tail_md =
      StageTableHeader("Server stage timings while tracking (lock-step run, p50 / p99 ms)");
  for (absl::string_view s : absl::StrSplit(sessions_arg, ',')) {
    int n = 0;
    if (!absl::SimpleAtoi(s, &n) || n < 1) continue;
    // Warm-up pass (page cache, allocator) not counted.
    (void)RunCore(*scene, floorplan, shared_table, shared_caster, core_frames, 1, encoder.get());
    const Result c =
        RunCore(*scene, floorplan, shared_table, shared_caster, core_frames, n, encoder.get());
    const Result v = RunService(client, *scene, wire_frames, n, /*window=*/1, kind);
    const Result p = RunService(client, *scene, wire_frames, n, /*window=*/2, kind);
    const double overhead = c.fps > 0 ? 100.0 * (1.0 - p.fps / c.fps) : 0;
    std::string row =
        absl::StrFormat("| %d | %.1f | %.1f | %.1f | %.1f | %.1f | %.1f | %.1f | %.1f%% |", n,
                        c.fps, c.p50_ms, c.p99_ms, v.fps, v.p50_ms, v.p99_ms, p.fps, overhead);
    absl::StrAppend(&row, absl::StrFormat(" %d | %.1f | %.1f |", v.tracking_frames,
                                          v.tracking_p50_ms, v.tracking_p99_ms));
    if (rgb)
      absl::StrAppend(&row, absl::StrFormat(" %.1f | %.1f |", v.encoder_p50_ms, v.encoder_p99_ms));
    row += "\n";
    std::printf("%s", row.c_str());
    std::fflush(stdout);
    table_md += row;
    absl::StrAppend(&stages_md, "| ", n, " |");
    for (int k = 0; k < kNumStages; ++k) {
      absl::StrAppend(&stages_md, absl::StrFormat(" %.1f / %.1f |", v.stage_p50_ms[k],
                                                  v.stage_tracking_p50_ms[k]));
    }
    stages_md += "\n";
    absl::StrAppend(&tail_md, "| ", n, " |");
    for (int k = 0; k < kNumStages; ++k) {
      absl::StrAppend(&tail_md, absl::StrFormat(" %.1f / %.1f |", v.stage_tracking_p50_ms[k],
                                                v.stage_tracking_p99_ms[k]));
    }
    tail_md += "\n";
  }
  std::printf("%s%s", stages_md.c_str(), tail_md.c_str());
  table_md += stages_md + tail_md;
  if (!out.empty()) (void)core::WriteFileAtomic(out, table_md);
  server->Shutdown(absl::Seconds(2));
  return 0;
}
