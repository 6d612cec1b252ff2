#include "core/localizer.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "absl/status/status.h"
#include "core/stopwatch.h"

namespace floc::core {

void ApplyPlanTolerant(const ExplicitTolerance& keep, LocalizerOptions* options) {
  if (!keep.cost) options->likelihood.cost = PlanTolerantPreset::kCost;
  if (!keep.scale) options->likelihood.scale = PlanTolerantPreset::kLikelihoodScale;
  if (!keep.truncation) options->likelihood.truncation_m = PlanTolerantPreset::kTruncationM;
  if (!keep.wall_crossing) {
    options->filter.wall_crossing.crossing_probability =
        PlanTolerantPreset::kWallCrossingProbability;
  }
  options->likelihood.pass_through_penalty_m = PlanTolerantPreset::kPassThroughPenaltyM;
}

absl::Status LocalizerOptions::Validate() const {
  if (auto s = likelihood.Validate(); !s.ok()) return s;
  if (auto s = filter.Validate(); !s.ok()) return s;
  if (!(refine.radius_m >= 0) || !(refine.radius_rad >= 0) || refine.levels < 1 ||
      refine.levels > 10 || refine.steps < 1 || refine.steps > 5) {
    return absl::InvalidArgumentError(
        "LocalizerOptions.refine needs radius >= 0, levels in [1, 10], steps in [1, 5]");
  }
  if (!(max_tracking_residual_m >= 0)) {
    return absl::InvalidArgumentError("LocalizerOptions.max_tracking_residual_m must be >= 0");
  }
  if (refine_window < 1 || refine_window > 32) {
    return absl::InvalidArgumentError("LocalizerOptions.refine_window must be in [1, 32]");
  }
  return absl::OkStatus();
}

absl::StatusOr<std::unique_ptr<Localizer>> Localizer::Create(
    std::shared_ptr<const Floorplan> floorplan, std::shared_ptr<const RayTable> table,
    const LocalizerOptions& options, ThreadPool* pool, std::shared_ptr<const RayCaster> caster) {
  if (floorplan == nullptr || table == nullptr) {
    return absl::InvalidArgumentError("Localizer needs a floorplan and a ray table");
  }
  if (table->floorplan_hash() != floorplan->content_hash()) {
    return absl::InvalidArgumentError("ray table was built for another floorplan");
  }
  if (auto s = options.Validate(); !s.ok()) return s;
  if (options.likelihood.pass_through_penalty_m > 0 && table->pass_through() == nullptr) {
    return absl::InvalidArgumentError(
        "LocalizerOptions.likelihood.pass_through_penalty_m > 0 needs a ray table with a "
        "pass-through layer (RayTable::BuildPassThrough)");
  }
  if (caster == nullptr) {
    auto built = RayCaster::Create(*floorplan);
    if (!built.ok()) return built.status();
    caster = std::make_shared<const RayCaster>(std::move(*built));
  }
  auto loc = std::unique_ptr<Localizer>(
      new Localizer(std::move(floorplan), std::move(table), std::move(caster), options, pool));
  auto filter = HistogramFilter::Create(*loc->table_, options.filter, pool);
  if (!filter.ok()) return filter.status();
  loc->filter_ = std::move(*filter);
  return loc;
}

Localizer::Localizer(std::shared_ptr<const Floorplan> floorplan,
                     std::shared_ptr<const RayTable> table, std::shared_ptr<const RayCaster> caster,
                     const LocalizerOptions& options, ThreadPool* pool)
    : floorplan_(std::move(floorplan)),
      table_(std::move(table)),
      caster_(std::move(caster)),
      options_(options),
      pool_(pool) {}

void Localizer::Reset() {
  filter_->ResetUniform();
  first_frame_ = true;
  window_.clear();
}

void Localizer::ResetToPose(const Pose2& world_pose, double sigma_m, double sigma_rad) {
  filter_->ResetToPose(floorplan_->WorldToMap(world_pose), sigma_m, sigma_rad);
  first_frame_ = true;
  window_.clear();
}

absl::StatusOr<LocalizationResult> Localizer::Step(const std::optional<Pose2>& relative_motion,
                                                   const Rays& rays) {
  // Everything that can reject the frame is checked before any state changes
  // (the refinement window, the belief): a rejected frame leaves the
  // localizer exactly as it was.
  if (relative_motion.has_value()) {
    if (auto s = HistogramFilter::ValidateMotion(*relative_motion); !s.ok()) return s;
  }
  if (auto s = rays.Validate(); !s.ok()) return s;
  LocalizationResult result;
  // Earlier frames seen from the new body frame: new_from_old = motion^-1.
  const Pose2 new_from_prev = relative_motion.value_or(Pose2{}).Inverse();
  for (auto& entry : window_) entry.second = new_from_prev * entry.second;
  if (absl::Status s = PredictAndUpdate(relative_motion, rays, &result.timings); !s.ok()) return s;

  const auto t0 = StopwatchClock::now();
  PoseEstimate est = filter_->Estimate();
  if (options_.refine_with_observation) Refine(rays, &est);
  est.fit_residual_m = FitResidual(rays, est.pose);
  // The filter's status machine makes the call, so the status it remembers
  // is the one reported.
  est.status = filter_->ReportFit(est.fit_residual_m, options_.max_tracking_residual_m);
  // Keep this frame for the next ones' refinement: earlier frames' poses are
  // re-expressed in the next body frame when its motion arrives (Step start).
  if (options_.refine_window > 1) {
    window_.emplace_back(rays, Pose2{});
    while (static_cast<int>(window_.size()) > options_.refine_window - 1) window_.pop_front();
  }
  MapToWorld(&est);
  result.timings.estimate_ms = MsSince(t0);
  result.estimate = std::move(est);
  return result;
}

absl::Status Localizer::PredictAndUpdate(const std::optional<Pose2>& relative_motion,
                                         const Rays& rays, StageTimings* timings) {
  auto t0 = StopwatchClock::now();
  if (!first_frame_) {
    if (auto s = filter_->Predict(relative_motion.value_or(Pose2{})); !s.ok()) return s;
  }
  timings->predict_ms = MsSince(t0);
  // Bounded costs update the belief tile by tile (no volume in memory);
  // others need the volume's true maximum for a stable update. A windowed
  // filter matches its window from the rays whatever the cost, and so does
  // one searching a large map on blocks (a volume would be the map's size).
  t0 = StopwatchClock::now();
  if ((options_.likelihood.mode == MatchMode::kGeneral &&
       (CostIsBounded(options_.likelihood, table_->options().max_range_m) ||
        filter_->windowed())) ||
      filter_->block_factor() > 1) {
    if (auto s = filter_->UpdateWithRays(rays, options_.likelihood); !s.ok()) return s;
    timings->likelihood_ms = MsSince(t0);  // matching and update are one pass
  } else {
    if (auto s = ComputeLikelihood(*table_, rays, options_.likelihood, &likelihood_, pool_);
        !s.ok()) {
      return s;
    }
    timings->likelihood_ms = MsSince(t0);
    t0 = StopwatchClock::now();
    if (auto s = filter_->Update(likelihood_); !s.ok()) return s;
    timings->update_ms = MsSince(t0);
  }
  first_frame_ = false;
  return absl::OkStatus();
}

void Localizer::Refine(const Rays& rays, PoseEstimate* est) const {
  RefineOptions refine = options_.refine;
  // Search two cells and one and a half bins around the filter's estimate
  // (its sub-cell mean can sit more than a cell from the truth when the
  // posterior is elongated).
  refine.radius_m = std::max(refine.radius_m, 2.0 * table_->cell_size());
  refine.radius_rad = std::max(refine.radius_rad, 1.5 * table_->heading_step());
  // The posterior constrains the pose too: a weak prior (twice its spread;
  // the posterior already counts this frame once) keeps an aperture problem
  // (a corridor seen lengthwise) from dragging the estimate along it.
  if (refine.prior_sigma_m <= 0) {
    refine.prior_sigma_m =
        std::max(0.5 * table_->cell_size(),
                 2.0 * std::sqrt(0.5 * (est->covariance(0, 0) + est->covariance(1, 1))));
  }
  if (refine.prior_sigma_rad <= 0) {
    refine.prior_sigma_rad =
        std::max(0.5 * table_->heading_step(), 2.0 * std::sqrt(est->covariance(2, 2)));
  }
  // Earlier frames (placed by the reported motion) join only while tracking.
  std::vector<RefineFrame> frames;
  if (est->status == TrackStatus::kTracking) {
    for (const auto& [r, pose] : window_) frames.push_back({&r, pose});
  }
  frames.push_back({&rays, Pose2{}});
  est->pose = RefinePose(*caster_, table_->options().max_range_m, frames, options_.likelihood,
                         est->pose, refine, pool_);
  if (!est->modes.empty()) est->modes.front().pose = est->pose;
}

double Localizer::FitResidual(const Rays& rays, const Pose2& map_pose) const {
  double sum = 0, weight = 0;
  const double max_range = table_->options().max_range_m;
  for (size_t k = 0; k < rays.size(); ++k) {
    if (!rays.is_valid(k) || rays.weight(k) <= 0) continue;
    const double predicted =
        caster_->Cast(map_pose.translation(), map_pose.yaw + rays.bearings[k], max_range);
    // A no-return ray misfits only where the plan has a wall closer.
    const double e = std::min(rays.ranges[k], max_range) - predicted;
    sum += rays.weight(k) * std::min(rays.is_no_return(k) ? std::max(e, 0.0) : std::abs(e), 1.5);
    weight += rays.weight(k);
  }
  return weight > 0 ? sum / weight : 0.0;
}

void Localizer::MapToWorld(PoseEstimate* est) const {
  const Pose2& wm = floorplan_->world_from_map();
  est->pose = floorplan_->MapToWorld(est->pose);
  est->argmax_pose = floorplan_->MapToWorld(est->argmax_pose);
  for (PoseMode& m : est->modes) m.pose = floorplan_->MapToWorld(m.pose);
  if (wm.yaw != 0.0) {
    Eigen::Matrix3d rot = Eigen::Matrix3d::Identity();
    rot.topLeftCorner<2, 2>() << std::cos(wm.yaw), -std::sin(wm.yaw), std::sin(wm.yaw),
        std::cos(wm.yaw);
    est->covariance = rot * est->covariance * rot.transpose();
  }
}

}  // namespace floc::core
