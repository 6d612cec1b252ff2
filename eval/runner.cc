#include "eval/runner.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <utility>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "core/mono_encoder.h"
#include "core/ray_encoder.h"

namespace floc::eval {
namespace {

double NowSeconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

double MsSince(double start_s) { return (NowSeconds() - start_s) * 1e3; }

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

}  // namespace

// ---- Progress ------------------------------------------------------------

Progress::Progress(std::string label, int64_t total, bool enabled, double min_interval_s)
    : label_(std::move(label)),
      total_(total),
      enabled_(enabled),
      tty_(isatty(STDERR_FILENO) != 0),
      min_interval_s_(min_interval_s),
      start_s_(NowSeconds()) {}

Progress::~Progress() {
  if (enabled_) Draw(true);
}

void Progress::Tick(int64_t n) {
  done_ += n;
  if (!enabled_) return;
  if (!tty_) {
    // Logs get a line per 10 %, not a carriage-return animation.
    const int64_t decile = total_ > 0 ? 10 * done_ / total_ : 10;
    if (decile != last_decile_ && done_ < total_) {
      last_decile_ = decile;
      Draw(false);
    }
    return;
  }
  const double now = NowSeconds();
  if (now - last_draw_s_ >= min_interval_s_) {
    last_draw_s_ = now;
    Draw(false);
  }
}

void Progress::Draw(bool final_line) {
  const double elapsed = NowSeconds() - start_s_;
  const double pct = total_ > 0 ? 100.0 * done_ / total_ : 100.0;
  const double eta = done_ > 0 && total_ > done_ ? elapsed * (total_ - done_) / done_ : 0.0;
  std::fprintf(stderr, "%s[%s] %lld/%lld (%.0f%%) %.1f s elapsed, ETA %.0f s   %s",
               tty_ ? "\r" : "", label_.c_str(), static_cast<long long>(done_),
               static_cast<long long>(total_), pct, elapsed, eta, final_line || !tty_ ? "\n" : "");
  std::fflush(stderr);
}

// ---- Single frame --------------------------------------------------------

absl::Status SingleFrameOptions::Validate() const {
  if (stride < 1) return absl::InvalidArgumentError("SingleFrameOptions.stride must be >= 1");
  if (max_frames < 0)
    return absl::InvalidArgumentError("SingleFrameOptions.max_frames must be >= 0");
  return likelihood.Validate();
}

absl::Status RunSingleFrame(const core::RayTable& table, const core::RayCaster& caster,
                            const SceneInterface& scene, RaySourceInterface& source,
                            const SingleFrameOptions& options, core::ThreadPool* pool,
                            Progress* progress, SingleFrameResult* out) {
  if (absl::Status s = options.Validate(); !s.ok()) return s;
  const std::shared_ptr<const core::Floorplan> floorplan = scene.floorplan();
  if (floorplan == nullptr) return absl::FailedPreconditionError("scene has no floorplan");
  core::LikelihoodVolume volume;
  int used = 0;
  int eligible = 0;
  for (int i = 0; i < scene.num_frames(); ++i) {
    if (!scene.IsEvalFrame(i)) continue;
    if (eligible++ % options.stride != 0) continue;
    if (options.max_frames > 0 && used >= options.max_frames) break;
    ++used;
    if (progress != nullptr) progress->Tick();
    // Multi-frame sources see the frames before this one first, as a
    // session would have (none before the scene's first frames).
    source.BeginSequence();
    for (int c = std::max(0, i - source.context_frames()); c < i; ++c) {
      absl::StatusOr<EvalFrame> before = scene.Frame(c, source.needs());
      if (!before.ok()) return before.status();
      (void)source.RaysFor(scene, *before);
    }
    absl::StatusOr<EvalFrame> frame = scene.Frame(i, source.needs());
    if (!frame.ok()) return frame.status();
    SingleFrameRecord rec;
    rec.scene = scene.name();
    rec.frame = i;
    rec.truth = frame->world_pose;
    absl::StatusOr<core::Rays> rays = source.RaysFor(scene, *frame);
    double t0 = NowSeconds();
    absl::Status s = rays.ok()
                         ? core::ComputeLikelihood(table, *rays, options.likelihood, &volume, pool)
                         : rays.status();
    rec.likelihood_ms = MsSince(t0);
    if (!s.ok()) {
      // InvalidArgument = an unusable observation (no valid ray): a failed
      // localization. Anything else (FailedPrecondition: the frame lacks what
      // the source needs, e.g. a dataset without depth images) is a setup error.
      if (s.code() != absl::StatusCode::kInvalidArgument) {
        return absl::Status(s.code(), absl::StrCat("frame ", i, ": ", s.message()));
      }
      ++out->skipped;
      rec.argmax = rec.refined = {kNaN, kNaN, kNaN};
      rec.argmax_error = rec.refined_error = {kNaN, kNaN};
      out->frames.push_back(rec);
      continue;
    }
    t0 = NowSeconds();
    const VolumeArgmax a = F3LocArgmax(volume);
    rec.argmax_ms = MsSince(t0);
    if (a.cx < 0) {
      ++out->skipped;
      rec.argmax = rec.refined = {kNaN, kNaN, kNaN};
      rec.argmax_error = rec.refined_error = {kNaN, kNaN};
      out->frames.push_back(rec);
      continue;
    }
    const Eigen::Vector2d centre = table.CellCentre(a.cx, a.cy);
    const core::Pose2 argmax_map{centre.x(), centre.y(), a.heading * table.heading_step()};
    t0 = NowSeconds();
    const core::Pose2 refined_map = core::RefinePose(
        caster, table.options().max_range_m, *rays, options.likelihood, argmax_map, options.refine);
    rec.refine_ms = MsSince(t0);
    rec.argmax = floorplan->MapToWorld(argmax_map);
    rec.refined = floorplan->MapToWorld(refined_map);
    rec.argmax_error = ComputePoseError(rec.argmax, rec.truth);
    rec.refined_error = ComputePoseError(rec.refined, rec.truth);
    out->frames.push_back(rec);
  }
  return absl::OkStatus();
}

// ---- Sequences -----------------------------------------------------------

absl::Status SequenceOptions::Validate() const {
  if (segment_length < 1)
    return absl::InvalidArgumentError("SequenceOptions.segment_length must be >= 1");
  if (segment_stride < 0)
    return absl::InvalidArgumentError("SequenceOptions.segment_stride must be >= 0");
  if (max_segments_per_scene < 0) {
    return absl::InvalidArgumentError("SequenceOptions.max_segments_per_scene must be >= 0");
  }
  return absl::OkStatus();
}

int CountSegments(const SceneInterface& scene, const SequenceOptions& options) {
  if (!scene.is_sequence()) return 0;
  const int stride = options.segment_stride > 0 ? options.segment_stride : options.segment_length;
  int n = 0;
  for (int start = 0; start + options.segment_length <= scene.num_frames(); start += stride) {
    if (options.max_segments_per_scene > 0 && n >= options.max_segments_per_scene) break;
    ++n;
  }
  return n;
}

absl::Status RunSequences(LocalizationBackendInterface& backend, const SceneInterface& scene,
                          RaySourceInterface& source, const SequenceOptions& options,
                          Progress* progress, SequenceResult* out) {
  if (absl::Status s = options.Validate(); !s.ok()) return s;
  const std::shared_ptr<const core::Floorplan> floorplan = scene.floorplan();
  if (floorplan == nullptr) return absl::FailedPreconditionError("scene has no floorplan");
  if (CountSegments(scene, options) == 0) return absl::OkStatus();
  absl::StatusOr<std::unique_ptr<BackendSessionInterface>> session =
      backend.CreateSession(floorplan);
  if (!session.ok()) return session.status();
  const int stride = options.segment_stride > 0 ? options.segment_stride : options.segment_length;
  const int num_segments = CountSegments(scene, options);
  const bool want_heatmaps = out->heatmaps.empty() && !options.heatmap_steps.empty();
  for (int seg = 0; seg < num_segments; ++seg) {
    const int start = seg * stride;
    if (absl::Status s = (*session)->Reset(); !s.ok()) return s;
    source.BeginSequence();
    SegmentRecord rec;
    rec.scene = scene.name();
    rec.start_frame = start;
    // Motion accumulated since the last successful update (several frames when
    // an observation could not be used).
    std::optional<core::Pose2> pending_motion;
    core::Pose2 last_estimate{kNaN, kNaN, kNaN};
    bool have_estimate = false;
    for (int k = 0; k < options.segment_length; ++k) {
      const int i = start + k;
      if (progress != nullptr) progress->Tick();
      absl::StatusOr<EvalFrame> frame = scene.Frame(i, source.needs());
      if (!frame.ok()) return frame.status();
      if (k > 0) {
        const core::Pose2 step = core::RelativePose(scene.Pose(i - 1), frame->world_pose);
        pending_motion = pending_motion.has_value() ? (*pending_motion) * step : step;
      }
      rec.truth.push_back(frame->world_pose);
      absl::StatusOr<core::Rays> rays = source.RaysFor(scene, *frame);
      const double t0 = NowSeconds();
      absl::StatusOr<StepOutput> step =
          rays.ok() ? (*session)->Step(have_estimate ? pending_motion : std::nullopt, *rays)
                    : absl::StatusOr<StepOutput>(rays.status());
      const double round_trip = MsSince(t0);
      if (!step.ok()) {
        // As in RunSingleFrame: only unusable observations are tolerated.
        if (step.status().code() != absl::StatusCode::kInvalidArgument) {
          return absl::Status(step.status().code(),
                              absl::StrCat("frame ", i, ": ", step.status().message()));
        }
        ++out->failed_observations;
        const core::Pose2 guess = have_estimate && pending_motion.has_value()
                                      ? last_estimate * (*pending_motion)
                                      : core::Pose2{kNaN, kNaN, kNaN};
        rec.estimate.push_back(guess);
        rec.argmax.push_back(guess);
        rec.errors.push_back(have_estimate ? ComputePoseError(guess, frame->world_pose).position_m
                                           : kNaN);
        rec.heading_errors.push_back(
            have_estimate ? ComputePoseError(guess, frame->world_pose).heading_rad : kNaN);
        rec.argmax_errors.push_back(rec.errors.back());
        rec.statuses.push_back(core::TrackStatus::kConverging);
        rec.fit_residuals.push_back(kNaN);
        rec.top_mode_masses.push_back(kNaN);
        rec.second_mode_masses.push_back(kNaN);
        rec.timings.push_back({});
        rec.round_trip_ms.push_back(round_trip);
        continue;
      }
      have_estimate = true;
      pending_motion.reset();
      last_estimate = step->estimate.pose;
      const PoseError e = ComputePoseError(step->estimate.pose, frame->world_pose);
      rec.estimate.push_back(step->estimate.pose);
      rec.argmax.push_back(step->estimate.argmax_pose);
      rec.errors.push_back(e.position_m);
      rec.heading_errors.push_back(e.heading_rad);
      rec.argmax_errors.push_back(
          ComputePoseError(step->estimate.argmax_pose, frame->world_pose).position_m);
      rec.statuses.push_back(step->estimate.status);
      const std::vector<core::PoseMode>& modes = step->estimate.modes;
      rec.fit_residuals.push_back(step->estimate.fit_residual_m);
      rec.top_mode_masses.push_back(modes.empty() ? 0.0 : modes[0].mass);
      rec.second_mode_masses.push_back(modes.size() < 2 ? 0.0 : modes[1].mass);
      rec.timings.push_back(step->timings);
      rec.round_trip_ms.push_back(round_trip);
      if (want_heatmaps && seg == 0 &&
          std::find(options.heatmap_steps.begin(), options.heatmap_steps.end(), k + 1) !=
              options.heatmap_steps.end()) {
        HeatmapSnapshot snap;
        snap.step = k + 1;
        snap.posterior = (*session)->PosteriorImage();
        snap.cell_size_m = (*session)->posterior_cell_size();
        snap.truth_map = floorplan->WorldToMap(frame->world_pose);
        snap.estimate_map = floorplan->WorldToMap(step->estimate.pose);
        if (!snap.posterior.empty()) {
          out->heatmaps.push_back(std::move(snap));
          out->heatmap_scene = scene.name();
        }
      }
    }
    out->segments.push_back(std::move(rec));
  }
  return absl::OkStatus();
}

// ---- Experiments ---------------------------------------------------------

absl::Status ExperimentConfig::Validate() const {
  if (name.empty()) return absl::InvalidArgumentError("ExperimentConfig.name is empty");
  for (char c : name) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                    c == '_' || c == '-' || c == '.';
    if (!ok) {
      return absl::InvalidArgumentError(
          absl::StrCat("ExperimentConfig.name '", name, "' must match [A-Za-z0-9_.-]+"));
    }
  }
  if (absl::Status s = table.Validate(); !s.ok()) return s;
  if (absl::Status s = localizer.Validate(); !s.ok()) return s;
  if (absl::Status s = sequence.Validate(); !s.ok()) return s;
  SingleFrameOptions single_copy = single;
  single_copy.likelihood = localizer.likelihood;
  return single_copy.Validate();
}

absl::StatusOr<std::unique_ptr<RaySourceInterface>> MakeSource(const ExperimentConfig& config) {
  switch (config.source) {
    case SourceKind::kOracle: {
      OracleOptions o = config.oracle;
      o.max_range_m = std::min(o.max_range_m, config.table.max_range_m);
      absl::StatusOr<std::unique_ptr<OracleRaySource>> s = OracleRaySource::Create(o);
      if (!s.ok()) return s.status();
      return std::unique_ptr<RaySourceInterface>(std::move(*s));
    }
    case SourceKind::kDepthImage: {
      absl::StatusOr<std::unique_ptr<DepthImageRaySource>> s =
          DepthImageRaySource::Create(config.depth);
      if (!s.ok()) return s.status();
      return std::unique_ptr<RaySourceInterface>(std::move(*s));
    }
    case SourceKind::kDepthScan: {
      absl::StatusOr<std::unique_ptr<DepthScanRaySource>> s =
          DepthScanRaySource::Create(config.depth_scan);
      if (!s.ok()) return s.status();
      return std::unique_ptr<RaySourceInterface>(std::move(*s));
    }
    case SourceKind::kColumnDepth: {
      absl::StatusOr<std::unique_ptr<ColumnDepthRaySource>> s =
          ColumnDepthRaySource::Create(config.column_bearings);
      if (!s.ok()) return s.status();
      return std::unique_ptr<RaySourceInterface>(std::move(*s));
    }
    case SourceKind::kEncoder: {
      absl::StatusOr<std::unique_ptr<core::RayEncoderInterface>> enc;
      if (config.encoder_uncertainty_weights) {
        core::MonoEncoderOptions mo;
        mo.weight_by_uncertainty = true;
        absl::StatusOr<std::unique_ptr<core::MonoRayEncoder>> mono =
            core::MonoRayEncoder::Load(config.encoder_dir, mo);
        if (mono.ok()) {
          enc = std::unique_ptr<core::RayEncoderInterface>(std::move(*mono));
        } else {
          enc = mono.status();
        }
      } else {
        enc = core::LoadRayEncoder(config.encoder_dir);
      }
      if (!enc.ok()) return enc.status();
      if (config.observation_model.has_value()) {
        const std::vector<core::ObservationModel> models = (*enc)->models();
        if (std::find(models.begin(), models.end(), *config.observation_model) == models.end()) {
          return absl::InvalidArgumentError(
              absl::StrCat("observation_model: the model in ", config.encoder_dir, " does not run ",
                           core::ObservationModelName(*config.observation_model)));
        }
      }
      return std::unique_ptr<RaySourceInterface>(new EncoderRaySource(
          "encoder", std::shared_ptr<core::RayEncoderInterface>(std::move(*enc)),
          config.column_bearings, config.observation_model));
    }
  }
  return absl::InvalidArgumentError("unknown source kind");
}

absl::StatusOr<ExperimentConfig> WithModelMatching(const ExperimentConfig& config) {
  if (!config.model_matching || config.source != SourceKind::kEncoder) return config;
  absl::StatusOr<core::ModelManifest> manifest = core::ReadModelManifest(config.encoder_dir);
  if (!manifest.ok()) return manifest.status();
  const core::EncoderMatching m = core::MatchingFromManifest(*manifest);
  ExperimentConfig out = config;
  core::ApplyEncoderMatching(m,
                             {config.explicit_cost, config.explicit_scale,
                              config.explicit_ray_spacing, config.explicit_range_scales},
                             &out.localizer.likelihood, &out.column_bearings.spacing_rad);
  return out;
}

absl::StatusOr<ExperimentResult> RunExperiment(const ExperimentConfig& requested,
                                               const std::vector<const SceneInterface*>& scenes,
                                               LocalizationBackendInterface* backend,
                                               core::ThreadPool* pool, bool show_progress) {
  if (absl::Status s = requested.Validate(); !s.ok()) return s;
  absl::StatusOr<ExperimentConfig> matched = WithModelMatching(requested);
  if (!matched.ok()) return matched.status();
  const ExperimentConfig& config = *matched;
  const double start = NowSeconds();
  ExperimentResult result;
  result.config = config;
  if (config.source == SourceKind::kEncoder) {
    absl::StatusOr<core::ModelManifest> manifest = core::ReadModelManifest(config.encoder_dir);
    if (!manifest.ok()) return manifest.status();
    result.model_version = manifest->version;
  }
  InProcessBackend local(config.localizer, config.table, pool);
  LocalizationBackendInterface& seq_backend = backend != nullptr ? *backend : local;
  result.backend = seq_backend.name();
  for (const SceneInterface* scene : scenes) {
    result.floorplans[scene->name()] = scene->floorplan();
  }

  if (config.run_single_frame) {
    SingleFrameOptions single = config.single;
    single.likelihood = config.localizer.likelihood;
    single.refine = config.localizer.refine;
    int64_t total = 0;
    for (const SceneInterface* scene : scenes) {
      int64_t eligible = 0;
      for (int i = 0; i < scene->num_frames(); ++i) eligible += scene->IsEvalFrame(i) ? 1 : 0;
      int64_t n = (eligible + single.stride - 1) / single.stride;
      if (single.max_frames > 0) n = std::min<int64_t>(n, single.max_frames);
      total += n;
    }
    absl::StatusOr<std::unique_ptr<RaySourceInterface>> source = MakeSource(config);
    if (!source.ok()) return source.status();
    Progress progress(config.name + " single-frame", total, show_progress);
    for (const SceneInterface* scene : scenes) {
      absl::StatusOr<FloorplanAssets> assets = local.Assets(*scene->floorplan());
      if (!assets.ok()) return assets.status();
      if (absl::Status s = RunSingleFrame(*assets->table, *assets->caster, *scene, **source, single,
                                          pool, &progress, &result.single);
          !s.ok()) {
        return absl::Status(s.code(),
                            absl::StrCat(config.name, " on ", scene->name(), ": ", s.message()));
      }
    }
  }

  if (config.run_sequences) {
    int64_t total = 0;
    for (const SceneInterface* scene : scenes) {
      total += static_cast<int64_t>(CountSegments(*scene, config.sequence)) *
               config.sequence.segment_length;
    }
    if (total == 0) {
      result.notes.push_back(absl::StrCat(
          "no sequence segments: no scene is a trajectory of at least ",
          config.sequence.segment_length, " frames (chunked gibson_f/g-style data has none)"));
    }
    // A fresh source per experiment keeps noise seeds and encoder history
    // independent of the single-frame pass.
    absl::StatusOr<std::unique_ptr<RaySourceInterface>> source = MakeSource(config);
    if (!source.ok()) return source.status();
    Progress progress(config.name + " sequences", total, show_progress);
    for (const SceneInterface* scene : scenes) {
      if (absl::Status s = RunSequences(seq_backend, *scene, **source, config.sequence, &progress,
                                        &result.sequence);
          !s.ok()) {
        return absl::Status(s.code(),
                            absl::StrCat(config.name, " on ", scene->name(), ": ", s.message()));
      }
    }
  }
  result.table_build_ms = local.table_build_ms();
  result.wall_s = NowSeconds() - start;
  return result;
}

}  // namespace floc::eval
