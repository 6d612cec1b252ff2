// floc localize: streams a dataset scene through a session, prints each
// estimate against the scene's truth and a summary (see commands.h).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <thread>
#include <vector>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "client/commands.h"
#include "client/trajectory_png.h"
#include "core/file_util.h"
#include "sdk/dataset_frames.h"
#include "sdk/resuming_stream.h"

namespace floc::client {
namespace {

const char* StatusName(v1::TrackStatus s) {
  switch (s) {
    case v1::TRACK_STATUS_CONVERGING:
      return "converging";
    case v1::TRACK_STATUS_AMBIGUOUS:
      return "ambiguous";
    case v1::TRACK_STATUS_TRACKING:
      return "tracking";
    case v1::TRACK_STATUS_LOST:
      return "lost";
    default:
      return "unknown";
  }
}

// What streaming the scene gave, for the summary.
struct Walk {
  size_t frames = 0;
  TrajectoryPlot plot;         // processed frames only
  std::vector<double> errors;  // metres, frames since convergence
  int converged_at = -1;       // frame index, -1 = not tracking at the end
  size_t dropped = 0;          // frames the server answered DROPPED_BUSY
  int resumes = 0;             // broken streams resumed
};

// Scores one processed estimate of frame 'i' into 'walk' and prints it.
void Score(const v1::Estimate& est, const core::Pose2& truth, size_t i, bool quiet, Walk* walk) {
  const core::Pose2 p{est.pose().x_m(), est.pose().y_m(), est.pose().yaw_rad()};
  const double err = std::hypot(p.x - truth.x, p.y - truth.y);
  const double yaw_err = std::abs(core::WrapAngle(p.yaw - truth.yaw)) * 180.0 / core::kPi;
  const bool tracking = est.status() == v1::TRACK_STATUS_TRACKING;
  // Converged at the first tracking frame; losing the track resets it.
  if (tracking && walk->converged_at < 0) walk->converged_at = static_cast<int>(i);
  if (!tracking && est.status() == v1::TRACK_STATUS_LOST) walk->converged_at = -1;
  if (walk->converged_at >= 0) walk->errors.push_back(err);
  walk->plot.truth.push_back(truth);
  walk->plot.estimates.push_back(p);
  walk->plot.tracking.push_back(tracking);
  if (quiet) return;
  std::printf(
      "seq %4llu  pose (%7.2f, %7.2f, %6.1f deg)  r68 %5.2f m  %-10s  err %5.2f m %5.1f deg  "
      "server %5.1f ms\n",
      static_cast<unsigned long long>(est.sequence()), p.x, p.y, p.yaw * 180.0 / core::kPi,
      est.horizontal_radius_68_m(), StatusName(est.status()), err, yaw_err,
      est.timings().total_ms());
}

// Streams the scene's frames; when the stream breaks it reattaches or
// resumes the session (up to a.max_resumes times, sdk/resuming_stream.h).
absl::Status StreamScene(sdk::FlocClient& client, std::string* session,
                         const v1::CreateSessionRequest& request, const sim::F3LocScene& scene,
                         const LocalizeArgs& a, double timeout_s, Walk* walk) {
  sdk::FrameBuildOptions build;
  build.kind = ParseObservationKind(a.session_flags.kind);
  build.use_odometry = !a.no_odometry;
  const size_t n = walk->frames;
  sdk::ResumingStreamOptions options;
  options.max_resumes = a.max_resumes;
  options.stream_timeout =
      std::min(std::chrono::milliseconds(static_cast<int64_t>(
                   (timeout_s + (a.rate_hz > 0 ? n / a.rate_hz : 0) + n * timeout_s) * 1000)),
               std::chrono::milliseconds(24LL * 3600 * 1000));
  const auto period = a.rate_hz > 0 ? std::chrono::duration<double>(1.0 / a.rate_hz)
                                    : std::chrono::duration<double>(0);
  auto next = std::chrono::steady_clock::now();
  sdk::ResumingStreamCallbacks callbacks;
  callbacks.frame = [&](size_t i) { return sdk::BuildFrame(scene, i, build); };
  callbacks.estimate = [&](size_t i, const v1::Estimate& est) {
    if (est.disposition() == v1::FRAME_DISPOSITION_PROCESSED) {
      Score(est, scene.frames[i].pose, i, a.quiet, walk);
    } else {
      // The server skipped the frame under overload (its motion is carried
      // into the next one): nothing to score, keep streaming.
      ++walk->dropped;
      if (!a.quiet) {
        std::printf("seq %4llu  %s\n", static_cast<unsigned long long>(est.sequence()),
                    est.disposition_detail().c_str());
      }
    }
    if (a.rate_hz > 0) {
      next += std::chrono::duration_cast<std::chrono::steady_clock::duration>(period);
      std::this_thread::sleep_until(next);
    }
  };
  callbacks.resumed = [&](const sdk::ResumeEvent& e) {
    ++walk->resumes;
    next = std::chrono::steady_clock::now();
    std::printf("stream broke (%s); %s session %s from frame %zu (resume %d of at most %d)\n",
                std::string(absl::StatusCodeToString(e.broke.code())).c_str(),
                e.resumed ? "resumed" : "reattached to", e.session.c_str(), e.next_frame + 1,
                e.resume, a.max_resumes);
  };
  return sdk::StreamWithResume(client, session, request, n, callbacks, options);
}

absl::Status PrintScaleCalibration(sdk::FlocClient& client, const std::string& session) {
  absl::StatusOr<v1::SessionInfo> info = client.GetSession(session);
  if (!info.ok()) return info.status();
  const v1::ScaleCalibrationStatus& c = info->scale_calibration();
  std::printf(
      "scale: %.4f (68 %%: %.3f-%.3f, %s) after %.1f m over %u frames; re-upload with "
      "resolution %.5f m/px\n",
      c.scale(), c.interval_low(), c.interval_high(),
      c.resolved() ? "resolved" : "NOT resolved: walk further", c.travelled_m(), c.frames(),
      c.suggested_resolution_m());
  return absl::OkStatus();
}

void PrintSummary(const Walk& walk) {
  std::vector<double> sorted = walk.errors;
  std::sort(sorted.begin(), sorted.end());
  const TrajectoryPlot& plot = walk.plot;
  const double final_err = plot.estimates.empty()
                               ? NAN
                               : std::hypot(plot.estimates.back().x - plot.truth.back().x,
                                            plot.estimates.back().y - plot.truth.back().y);
  if (walk.converged_at >= 0 && !sorted.empty()) {
    double mean = 0;
    for (double e : sorted) mean += e;
    mean /= sorted.size();
    std::printf(
        "converged at frame %d of %zu: after convergence mean error %.2f m, median %.2f m, "
        "max %.2f m; final error %.2f m\n",
        walk.converged_at + 1, walk.frames, mean, sorted[sorted.size() / 2], sorted.back(),
        final_err);
  } else {
    std::printf("did not converge in %zu frames; final error %.2f m\n", walk.frames, final_err);
  }
  if (walk.dropped > 0) {
    std::printf("%zu of %zu frames dropped by a busy server (not scored)\n", walk.dropped,
                walk.frames);
  }
  if (walk.resumes > 0) std::printf("the stream broke and was resumed %d time(s)\n", walk.resumes);
}

}  // namespace

void AddLocalizeOptions(CLI::App* lz, LocalizeArgs* a) {
  lz->add_option("--floorplan", a->session_flags.floorplan,
                 "floorplan id (a new session is created)");
  lz->add_option("--session", a->session, "use this existing session instead");
  lz->add_option("--dataset", a->dataset, "F3Loc-format dataset root (floc-synth output)")
      ->required();
  lz->add_option("--scene", a->scene, "scene name (default: the first test scene)");
  lz->add_option("--kind", a->session_flags.kind,
                 "depth | rays | rgb (rgb: the images go through the server's learned encoder)");
  a->session_flags.AddTo(lz);
  lz->add_option("--rate", a->rate_hz, "frames per second (0 = as fast as possible)");
  lz->add_option("--max-frames", a->max_frames, "stop after this many frames (0 = all)");
  lz->add_option("--png", a->png, "write the floorplan with true and estimated trajectories here");
  lz->add_option("--posterior", a->posterior, "write the final belief heatmap PNG here");
  lz->add_flag("--no-odometry", a->no_odometry, "send no relative poses");
  lz->add_flag("--quiet", a->quiet, "print only the summary");
  lz->add_flag("--keep-session", a->keep_session, "do not close the session at the end");
  lz->add_option("--max-resumes", a->max_resumes,
                 "when the stream breaks (server draining or gone), reattach and resume the "
                 "session up to this many times (0 = fail at once)")
      ->check(CLI::Range(0, 1000));
  lz->add_flag("--calibrate-scale", a->calibrate_scale,
               "calibrate the floorplan's scale on this walk (needs odometry); prints the "
               "estimate and the resolution to re-upload with");
}

int RunLocalize(sdk::FlocClient& client, LocalizeArgs a, double timeout_s) {
  if (a.session_flags.floorplan.empty() == a.session.empty()) {
    std::fprintf(stderr, "floc localize: give exactly one of --floorplan or --session\n");
    return 2;
  }
  if (ParseObservationKind(a.session_flags.kind) == v1::OBSERVATION_KIND_UNSPECIFIED) {
    std::fprintf(stderr, "floc localize: --kind must be depth, rays or rgb\n");
    return 2;
  }
  absl::StatusOr<sim::F3LocScene> scene = LoadScene(a.dataset, &a.scene);
  if (!scene.ok()) return Fail(scene.status());
  std::string session = a.session;
  std::string model;  // the encoder's weights, for RGB sessions ("" otherwise or when resuming)
  bool plan_tolerant = false;  // the server applied the preset (an approximate floorplan)
  // Also what a resumed session is created with (Reattach).
  absl::StatusOr<v1::CreateSessionRequest> req =
      MakeSessionRequest(a.session_flags, scene->intrinsics);
  if (!req.ok()) return Fail(req.status());
  if (session.empty()) {
    if (a.calibrate_scale) req->mutable_scale_calibration()->set_enabled(true);
    absl::StatusOr<v1::SessionInfo> info = client.CreateSession(*req);
    if (!info.ok()) return Fail(info.status());
    session = info->session_id();
    model = info->model_version();
    plan_tolerant = info->plan_tolerant();
  }
  Walk walk;
  walk.frames = a.max_frames > 0 ? std::min<size_t>(a.max_frames, scene->frames.size())
                                 : scene->frames.size();
  std::printf("session %s: scene %s, %zu frames, %s observations%s%s%s\n", session.c_str(),
              a.scene.c_str(), walk.frames, a.session_flags.kind.c_str(),
              model.empty() ? "" : ", model ", model.c_str(),
              plan_tolerant ? ", plan-tolerant matching (approximate floorplan)" : "");
  if (absl::Status s = StreamScene(client, &session, *req, *scene, a, timeout_s, &walk); !s.ok())
    return Fail(s);
  if (!a.posterior.empty()) {
    absl::StatusOr<v1::GetPosteriorResponse> r = client.GetPosterior(session);
    if (!r.ok()) return Fail(r.status());
    if (absl::Status s = core::WriteFileAtomic(a.posterior, r->png()); !s.ok()) return Fail(s);
    std::printf("posterior: %s\n", a.posterior.c_str());
  }
  if (a.calibrate_scale) {
    if (absl::Status s = PrintScaleCalibration(client, session); !s.ok()) return Fail(s);
  }
  if (a.session.empty() && !a.keep_session) (void)client.CloseSession(session);
  if (!a.png.empty()) {
    if (absl::Status s = WriteTrajectoryPng(*scene->map, walk.plot, a.png); !s.ok()) return Fail(s);
  }
  PrintSummary(walk);
  if (!a.png.empty()) std::printf("trajectory PNG: %s\n", a.png.c_str());
  return walk.converged_at >= 0 ? 0 : 3;
}

}  // namespace floc::client
