// Localizer: one session's localization pipeline over a shared floorplan and
// ray table: rays -> full-map likelihood -> histogram filter -> estimate,
// with sub-cell refinement against the latest rays.
//
// Frames: inputs and outputs here are in the floorplan's WORLD frame (metres,
// x right, y up, yaw CCW from +x); relative motions are in the body frame of
// the previous pose (x forward, y left). Internally everything runs in the
// map frame (see floorplan.h).
// Thread-safety: not thread-safe; a session serialises its calls. The shared
// Floorplan and RayTable are immutable and may be shared across sessions.
#ifndef FLOC_CORE_LOCALIZER_H_
#define FLOC_CORE_LOCALIZER_H_

#include <deque>
#include <memory>
#include <optional>
#include <utility>

#include "absl/status/statusor.h"
#include "core/filter.h"
#include "core/floorplan.h"
#include "core/likelihood.h"
#include "core/ray_caster.h"
#include "core/raymap.h"

namespace floc::core {

struct LocalizerOptions {
  LikelihoodOptions likelihood;
  FilterOptions filter;
  bool refine_with_observation = true;
  RefineOptions refine;
  // Frames (this one included) whose rays the refinement uses while
  // tracking, chained by the reported odometry; 1 = this frame only.
  int refine_window = 4;
  // A filter that tracks a pose which does not explain the rays (a mean
  // residual above this, see PoseEstimate::fit_residual_m) reports
  // kConverging instead of kTracking: rays that are systematically wrong
  // (furniture everywhere, a bad model) must not look like a confident fix.
  // 0 disables the check.
  double max_tracking_residual_m = 0.3;
  absl::Status Validate() const;
};

// The plan-tolerant preset (docs/plans.md, "Plan versus reality"): matching
// for a floorplan the building may differ from (walls missing or added,
// doors closed). Each ray's cost is capped, the likelihood is soft, the
// belief may walk through thin plan walls and rays may see through one (at a
// penalty, from the table's pass-through layer), so rays that disagree with the
// plan do not pull the belief onto a wrong place that explains them, and the
// status stays honest; on a correct plan fewer frames say TRACKING.
struct PlanTolerantPreset {
  static constexpr RobustCost kCost = RobustCost::kTruncatedL1;
  static constexpr double kLikelihoodScale = 1.0;  // 1/m
  static constexpr double kTruncationM = 1.0;
  static constexpr double kWallCrossingProbability = 0.3;  // walls <= 0.3 m thick
  // Rays may pass one plan wall up to kPassWallM thick at kPassThroughPenaltyM
  // (LikelihoodOptions::pass_through_penalty_m; the table needs its
  // pass-through layer, RayTable::BuildPassThrough with kPassWallM).
  static constexpr double kPassThroughPenaltyM = 0.3;
  static constexpr double kPassWallM = 0.3;
};
// What a caller set explicitly: ApplyPlanTolerant keeps those.
struct ExplicitTolerance {
  bool cost = false, scale = false, truncation = false, wall_crossing = false;
};
void ApplyPlanTolerant(const ExplicitTolerance& keep, LocalizerOptions* options);

// Milliseconds per stage. With bounded costs matching and the measurement
// update run as one fused pass, reported as likelihood_ms (update_ms = 0).
struct StageTimings {
  double likelihood_ms = 0, predict_ms = 0, update_ms = 0, estimate_ms = 0;
};

struct LocalizationResult {
  PoseEstimate estimate;  // poses in the WORLD frame (modes too)
  StageTimings timings;
};

class Localizer {
 public:
  // 'caster' (shared across sessions of a floorplan) is built when null.
  static absl::StatusOr<std::unique_ptr<Localizer>> Create(
      std::shared_ptr<const Floorplan> floorplan, std::shared_ptr<const RayTable> table,
      const LocalizerOptions& options, ThreadPool* pool = nullptr,
      std::shared_ptr<const RayCaster> caster = nullptr);

  // Restarts from a uniform belief, or around a world-frame hint.
  void Reset();
  void ResetToPose(const Pose2& world_pose, double sigma_m, double sigma_rad);

  // One frame: 'relative_motion' since the previous frame (ignored for the
  // first frame after a reset; nullopt = no odometry, only the noise floor of
  // the motion model is applied) then the observation update.
  absl::StatusOr<LocalizationResult> Step(const std::optional<Pose2>& relative_motion,
                                          const Rays& rays);

  const HistogramFilter& filter() const { return *filter_; }
  const Floorplan& floorplan() const { return *floorplan_; }
  const RayTable& table() const { return *table_; }

 private:
  Localizer(std::shared_ptr<const Floorplan> floorplan, std::shared_ptr<const RayTable> table,
            std::shared_ptr<const RayCaster> caster, const LocalizerOptions& options,
            ThreadPool* pool);
  // Step's parts. PredictAndUpdate: the filter's motion and observation
  // steps, timed. Refine: the estimate's continuous refinement against this
  // frame (and the window's while tracking). FitResidual: the weighted mean
  // |range - cast| (capped at 1.5 m) at a map-frame pose. MapToWorld: the
  // estimate's poses and covariance from the map to the world frame.
  absl::Status PredictAndUpdate(const std::optional<Pose2>& relative_motion, const Rays& rays,
                                StageTimings* timings);
  void Refine(const Rays& rays, PoseEstimate* est) const;
  double FitResidual(const Rays& rays, const Pose2& map_pose) const;
  void MapToWorld(PoseEstimate* est) const;

  std::shared_ptr<const Floorplan> floorplan_;
  std::shared_ptr<const RayTable> table_;
  std::shared_ptr<const RayCaster> caster_;
  const LocalizerOptions options_;
  ThreadPool* const pool_;
  std::unique_ptr<HistogramFilter> filter_;
  LikelihoodVolume likelihood_;  // only for costs that need the volume
  // Recent frames for multi-frame refinement: rays and the pose of that
  // frame in the current body frame, newest last.
  std::deque<std::pair<Rays, Pose2>> window_;
  bool first_frame_ = true;
};

}  // namespace floc::core

#endif  // FLOC_CORE_LOCALIZER_H_
