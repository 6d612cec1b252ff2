#include "server/session.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <utility>

#include "absl/strings/str_cat.h"
#include "core/image_io.h"
#include "server/conversions.h"

namespace floc::server {
namespace {

using Clock = std::chrono::steady_clock;
double MsSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

std::string ModelVersionFor(ObservationKind kind, core::RayEncoderInterface* encoder) {
  switch (kind) {
    case ObservationKind::kDepth:
      return "depth-geometric-v1";
    case ObservationKind::kRays:
      return "rays-v1";
    case ObservationKind::kRgb:
      return encoder != nullptr ? encoder->version() : "none";
  }
  return "none";
}

}  // namespace

SessionSpec WithEncoderMatching(const SessionSpec& spec, const core::EncoderMatching& matching) {
  SessionSpec out = spec;
  double spacing = out.ray_spacing_rad.value_or(0.0);
  core::ApplyEncoderMatching(matching,
                             {.cost = spec.likelihood_cost_set, .scale = spec.likelihood_scale_set},
                             &out.localizer.likelihood, &spacing);
  if (matching.ray_spacing_rad.has_value()) out.ray_spacing_rad = spacing;
  return out;
}

SessionSpec WithPlanTolerance(const SessionSpec& spec) {
  SessionSpec out = spec;
  core::ApplyPlanTolerant({.cost = spec.likelihood_cost_set,
                           .scale = spec.likelihood_scale_set,
                           .truncation = spec.truncation_set,
                           .wall_crossing = spec.wall_crossing_set},
                          &out.localizer);
  out.plan_tolerant = true;
  return out;
}

absl::StatusOr<std::unique_ptr<Session>> Session::Create(
    std::string id, const SessionSpec& spec, std::shared_ptr<const FloorplanEntry> floorplan,
    core::RayEncoderInterface* encoder, core::ThreadPool* compute, FrameLimits limits) {
  if (spec.kind == ObservationKind::kRgb && encoder == nullptr) {
    return absl::FailedPreconditionError(
        "RGB observations need the learned ray encoder, and this server has no model configured "
        "(set model_dir); use OBSERVATION_KIND_DEPTH or OBSERVATION_KIND_RAYS");
  }
  const bool rgb = spec.kind == ObservationKind::kRgb;
  if (!rgb && spec.observation_model.has_value()) {
    return absl::InvalidArgumentError("observation_model applies to RGB sessions only");
  }
  core::ObservationModel model = core::ObservationModel::kMono;
  if (rgb) {
    model = spec.observation_model.value_or(encoder->default_model());
    const std::vector<core::ObservationModel> models = encoder->models();
    if (std::find(models.begin(), models.end(), model) == models.end()) {
      std::string names;
      for (core::ObservationModel m : models) {
        absl::StrAppend(&names, names.empty() ? "" : ", ", core::ObservationModelName(m));
      }
      return absl::InvalidArgumentError(absl::StrCat(
          "observation_model: the server's model ", encoder->version(), " does not run ",
          core::ObservationModelName(model), " (it runs: ", names, ")"));
    }
  }
  SessionSpec effective = rgb ? WithEncoderMatching(spec, encoder->matching()) : spec;
  if (floorplan->approximate) effective = WithPlanTolerance(effective);
  auto session = std::unique_ptr<Session>(
      new Session(std::move(id), effective, floorplan, encoder, limits, model));
  absl::StatusOr<std::unique_ptr<core::Localizer>> localizer = core::Localizer::Create(
      floorplan->floorplan, floorplan->table, effective.localizer, compute, floorplan->caster);
  if (!localizer.ok()) return localizer.status();
  if (effective.hint.has_value()) {
    (*localizer)
        ->ResetToPose(effective.hint->pose, effective.hint->sigma_m, effective.hint->sigma_rad);
  }
  std::unique_ptr<core::ScaleCalibrator> calibrator;
  if (effective.scale_calibration.has_value()) {
    core::ScaleCalibrationOptions co = *effective.scale_calibration;
    // The beliefs, plus the calibration's own longer-range table when the
    // floorplan's does not reach max_ray_range_m (core/scale_calibration.h).
    const double bytes = static_cast<double>(co.hypotheses) * floorplan->table->num_cells() *
                             floorplan->table->num_headings() * sizeof(float) +
                         static_cast<double>(core::ScaleCalibrator::TableBytesFor(
                             *floorplan->floorplan, *floorplan->table, co));
    if (bytes > static_cast<double>(int64_t{1} << 30)) {
      return absl::ResourceExhaustedError(
          absl::StrCat("scale_calibration: ", co.hypotheses, " hypotheses on this floorplan need ",
                       static_cast<int64_t>(bytes / (1 << 20)),
                       " MiB of beliefs and ray table (limit 1024 MiB); use fewer"));
    }
    co.filter = effective.localizer.filter;
    co.likelihood.scale = effective.localizer.likelihood.scale;
    absl::StatusOr<std::unique_ptr<core::ScaleCalibrator>> c =
        core::ScaleCalibrator::Create(*floorplan->floorplan, *floorplan->table, co, compute);
    if (!c.ok()) return c.status();
    calibrator = std::move(*c);
  }
  absl::MutexLock lock(&session->mu_);
  if (effective.resume.has_value()) {
    session->last_sequence_ = effective.resume->last_sequence;
    session->last_gravity_ = effective.resume->last_gravity;
    session->has_previous_ = true;
  }
  session->localizer_ = std::move(*localizer);
  session->calibrator_ = std::move(calibrator);
  if (rgb && model != core::ObservationModel::kMono)
    session->encoder_session_ = encoder->NewSession();
  return session;
}

Session::Session(std::string id, const SessionSpec& spec,
                 std::shared_ptr<const FloorplanEntry> floorplan,
                 core::RayEncoderInterface* encoder, FrameLimits limits,
                 core::ObservationModel model)
    : id_(std::move(id)),
      spec_(spec),
      floorplan_(std::move(floorplan)),
      encoder_(encoder),
      limits_(limits),
      bearings_(spec.ray_spacing_rad.has_value()
                    ? core::DefaultMatchingBearings(spec.intrinsics, *spec.ray_spacing_rad)
                    : core::DefaultMatchingBearings(spec.intrinsics)),
      model_version_(ModelVersionFor(spec.kind, encoder)),
      created_(absl::Now()),
      observation_model_(model),
      last_active_(created_) {}

void Session::MaybeResetWindow(const FrameInput& frame, bool after_rejection) {
  if (encoder_session_ == nullptr) return;
  const uint64_t step = frames_ > 0 ? frame.sequence - last_sequence_ : 0;
  const bool sequence_gap = first_step_ == 1 && step != 1;
  if (after_rejection || sequence_gap || !frame.relative_pose.has_value()) {
    encoder_session_->Reset();
  }
}

absl::StatusOr<core::Rays> Session::ObservationToRays(const FrameInput& frame,
                                                      const Eigen::Vector3d& g,
                                                      const std::optional<core::Pose2>& motion,
                                                      bool after_rejection, FrameResult* out) {
  const core::PinholeIntrinsics& k = spec_.intrinsics;
  if (const auto* rays = std::get_if<core::Rays>(&frame.observation)) {
    // Validated by the handler; the cap bounds the frame's matching cost.
    return core::SubsampleRays(*rays, static_cast<size_t>(limits_.max_matched_rays));
  }
  auto t0 = Clock::now();
  if (const auto* rgb = std::get_if<RgbImage>(&frame.observation)) {
    if (encoder_ == nullptr) {
      return absl::FailedPreconditionError(
          "RGB frames need the learned ray encoder; no model is configured (set model_dir)");
    }
    absl::StatusOr<cv::Mat> image = DecodeRgb(*rgb, k, limits_);
    if (!image.ok()) return image.status();
    core::EncoderFrame ef;
    ef.rgb = std::move(*image);
    ef.intrinsics = k;
    ef.gravity = g;
    ef.bearings = bearings_;  // the same fan as depth frames
    if (motion.has_value()) ef.relative_motion = *motion;
    out->decode_ms = MsSince(t0);
    t0 = Clock::now();
    MaybeResetWindow(frame, after_rejection);
    absl::StatusOr<core::EncodedFrame> enc =
        encoder_->Encode(ef, observation_model_, encoder_session_.get());
    out->rays_ms = MsSince(t0);
    if (!enc.ok()) return enc.status();
    out->observation_model = enc->model;
    out->observation_fallback = std::move(enc->fallback_reason);
    return std::move(enc->rays);
  }
  absl::StatusOr<cv::Mat> depth =
      std::holds_alternative<DepthPng16>(frame.observation)
          ? DecodeDepth(std::get<DepthPng16>(frame.observation), k, limits_)
          : DecodeDepth(std::get<DepthRawFloat32>(frame.observation), k, limits_);
  if (!depth.ok()) return depth.status();
  out->decode_ms = MsSince(t0);
  t0 = Clock::now();
  absl::StatusOr<core::Rays> rays = core::RaysFromDepthImage(*depth, k, g, bearings_);
  out->rays_ms = MsSince(t0);
  if (!rays.ok()) {
    return absl::InvalidArgumentError(absl::StrCat("depth: ", rays.status().message()));
  }
  return rays;
}

absl::StatusOr<FrameResult> Session::ProcessFrame(const FrameInput& frame) {
  const auto start = Clock::now();
  FrameResult out;
  out.queue_ms = absl::ToDoubleMilliseconds(absl::Now() - frame.received);
  absl::MutexLock lock(&mu_);
  last_active_ = absl::Now();
  // Until this frame is accepted it counts as rejected: its motion is lost
  // to the next frame, so a multi-frame window restarts then.
  const bool after_rejection = frame_rejected_;
  frame_rejected_ = true;
  if (frame.sequence <= last_sequence_) {
    return absl::InvalidArgumentError(absl::StrCat("sequence ", frame.sequence,
                                                   " must be greater than the session's last (",
                                                   last_sequence_, ")"));
  }
  // Bounds that keep one bad number from ending a session: near 2^64 every
  // later frame would be refused. Nanosecond timestamps fit both (2^48 ns is
  // 78 hours between frames).
  if (frame.sequence > kMaxSequence) {
    return absl::InvalidArgumentError(absl::StrCat(
        "sequence ", frame.sequence, " is above the maximum ", kMaxSequence, " (2^63 - 1)"));
  }
  if (last_sequence_ > 0 && frame.sequence - last_sequence_ > kMaxSequenceStep) {
    return absl::InvalidArgumentError(
        absl::StrCat("sequence ", frame.sequence, " jumps more than 2^48 past the session's last (",
                     last_sequence_, "); the session keeps its last"));
  }
  const ObservationKind kind = KindOf(frame.observation);
  if (kind != spec_.kind) {
    return absl::InvalidArgumentError(absl::StrCat("frame carries a ", ObservationKindName(kind),
                                                   " observation but the session expects ",
                                                   ObservationKindName(spec_.kind)));
  }
  if (!frame.gravity.has_value() &&
      (kind != ObservationKind::kRays || frame.relative_pose.has_value())) {
    return absl::InvalidArgumentError(
        "gravity is required for depth and RGB frames and whenever relative_pose is set");
  }
  const Eigen::Vector3d g = frame.gravity.value_or(Eigen::Vector3d(0, 1, 0));
  std::optional<core::Pose2> motion;
  if (frame.relative_pose.has_value() && has_previous_) {
    motion = core::ProjectMotionToFloor(*frame.relative_pose, last_gravity_, g);
  }
  if (calibrator_ != nullptr && frames_ > 0 && !motion.has_value()) {
    return absl::InvalidArgumentError(
        "scale calibration sessions need relative_pose on every frame after the first");
  }
  absl::StatusOr<core::Rays> rays = ObservationToRays(frame, g, motion, after_rejection, &out);
  if (!rays.ok()) return rays.status();
  absl::StatusOr<core::LocalizationResult> result = localizer_->Step(motion, *rays);
  if (!result.ok()) return result.status();
  if (calibrator_ != nullptr) {
    // The localizer accepted the same rays and motion, which the calibrator
    // validates alike: this step cannot fail on them.
    if (absl::Status s = calibrator_->Step(*rays, motion.value_or(core::Pose2{})); !s.ok())
      return absl::InternalError(absl::StrCat("scale calibration: ", s.message()));
  }
  frame_rejected_ = false;
  if (frames_ == 1) first_step_ = frame.sequence - last_sequence_;
  ++frames_;
  last_sequence_ = frame.sequence;
  last_gravity_ = g;
  has_previous_ = true;
  last_estimate_ = result->estimate;
  out.floorplan_id = spec_.floorplan_id;
  out.sequence = frame.sequence;
  out.gravity = g;
  out.timestamp_s = frame.timestamp_s;
  out.result = std::move(*result);
  out.floorplan_version = floorplan_->version;
  out.floorplan_frame = floorplan_->floorplan->world_frame();
  out.model_version = model_version_;
  out.total_ms = MsSince(start) + out.queue_ms;
  return out;
}

SessionSnapshot Session::Snapshot() const {
  SessionSnapshot s;
  s.session_id = id_;
  s.floorplan_id = floorplan_->id;
  s.floorplan_version = floorplan_->version;
  s.kind = spec_.kind;
  s.model_version = model_version_;
  s.created = created_;
  s.num_rays = spec_.kind == ObservationKind::kDepth ? static_cast<int>(bearings_.size()) : 0;
  if (spec_.kind == ObservationKind::kRgb) s.observation_model = observation_model_;
  absl::MutexLock lock(&mu_);
  if (encoder_session_ != nullptr) {
    s.window_frames = encoder_session_->window_frames();
    s.encoder_state_bytes = encoder_session_->MemoryBytes();
  }
  if (calibrator_ != nullptr) s.scale = calibrator_->Estimate();
  s.belief_bytes = localizer_->filter().memory_bytes();
  s.belief_windowed = localizer_->filter().windowed();
  s.plan_tolerant = spec_.plan_tolerant;
  s.plan_resolution_m = floorplan_->floorplan->resolution();
  s.frames = frames_;
  s.last_sequence = last_sequence_;
  s.last_active = last_active_;
  if (last_estimate_.has_value()) {
    s.status = last_estimate_->status;
    s.last_pose = last_estimate_->pose;
  }
  return s;
}

absl::Time Session::last_active() const {
  absl::MutexLock lock(&mu_);
  return last_active_;
}

absl::StatusOr<PosteriorImage> Session::RenderPosterior(int max_side_px) const {
  // Max over headings per cell, copied under the lock; drawing runs outside.
  std::vector<float> heat;
  {
    absl::MutexLock lock(&mu_);
    heat = localizer_->filter().CellMaxima();
  }
  return server::RenderPosterior(*floorplan_->floorplan, *floorplan_->table, heat, max_side_px);
}

}  // namespace floc::server
