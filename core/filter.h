// Histogram filter over (cell, heading) of a RayTable grid, as in F3Loc and
// the FLoc paper, with a correct motion model and rich estimates.
//
// State: a probability for each (heading bin o, cell), heading-major like the
// table, over free cells only; it always sums to 1 (renormalised every step,
// accumulated in double), and a small uniform floor keeps every free pose
// reachable so that global relocalization needs no special case.
// Predict: the SE(2) relative motion (dx, dy in the body frame, dyaw) is
// applied per heading bin as a sub-cell shift R(theta_o) (dx, dy) blurred by a
// Gaussian whose sigma grows with the motion (sigma = sigma0 + alpha * |d|),
// and a circular Gaussian shift of the heading bins; kernels are integrated
// over cells so they stay normalised for any motion size or sigma.
// Frames: map frame of the table (metres, radians CCW from +x).
// Thread-safety: not thread-safe; one owner (a session) at a time.
#ifndef FLOC_CORE_FILTER_H_
#define FLOC_CORE_FILTER_H_

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"
#include "core/likelihood.h"
#include "core/raymap.h"

namespace floc::core {

struct MotionNoise {
  double sigma_xy_m = 0.05;        // per step, plus...
  double sigma_xy_per_m = 0.1;     // ... this much per metre travelled
  double sigma_yaw_rad = 0.05;     // per step, plus...
  double sigma_yaw_per_rad = 0.1;  // ... this much per radian turned
  double sigma_yaw_per_m = 0.02;   // ... and this much per metre travelled
  absl::Status Validate() const;
};

enum class TrackStatus { kConverging, kAmbiguous, kTracking, kLost };
const char* TrackStatusName(TrackStatus status);

struct FilterOptions {
  MotionNoise motion;
  double uniform_floor = 1e-6;  // mass spread uniformly after every update
  // Status rules (see EstimatePose):
  double tracking_radius_m = 0.5;    // r68 below this ...
  double tracking_mode_mass = 0.8;   // ... and the top mode holding this much -> tracking
  double ambiguous_mode_mass = 0.1;  // a second mode with this much -> ambiguous
  double mode_separation_m = 1.0;    // modes closer than this merge
  int max_modes = 5;
  // Lost: while tracking, an update is "bad" when the observation's evidence
  // under the predicted belief, log sum_x bel(x) L(x) / max_x L(x), is below
  // lost_log_evidence. The track is declared lost (a) after lost_frames
  // consecutive bad updates, when the filter resets to uniform (global
  // relocalization), or (b) at once when an update that is bad, or follows
  // bad ones, moved the MAP more than mode_separation_m: the uniform floor let the belief jump to
  // where the camera really is (a kidnapped or badly drifted camera), which the client must hear
  // about because the pose jumped.
  double lost_log_evidence = -6.0;
  int lost_frames = 5;
  bool relocalize_when_lost = true;
  absl::Status Validate() const;
};

struct PoseMode {
  Pose2 pose;       // map frame, refined
  double mass = 0;  // posterior mass within mode_separation_m / 2
};

struct PoseEstimate {
  Pose2 pose;         // map frame; MAP refined below the cell and bin size
  Pose2 argmax_pose;  // raw MAP cell centre and bin heading (F3Loc's output)
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();  // (x, y, yaw) over the whole posterior
  double horizontal_radius_68_m = 0;   // 68% of the mass lies within this radius of 'pose'
  double heading_accuracy_68_rad = 0;  // 68% of the heading mass within +- this of pose.yaw
  double entropy_nats = 0;
  std::vector<PoseMode> modes;  // up to max_modes, separated, by decreasing mass
  TrackStatus status = TrackStatus::kConverging;
  double log_evidence = 0;  // of the last update (see FilterOptions)
  // Localizer only: mean of min(|observed - predicted|, 1.5 m) over this
  // frame's valid rays at 'pose' with exact ray casts, metres; how well the
  // reported pose explains what the camera sees. 0 when not computed.
  double fit_residual_m = 0;
  bool relocalized = false;  // the filter reset itself during the last update
  int64_t steps = 0;         // updates since the last reset
};

class HistogramFilter {
 public:
  // 'table' must outlive the filter.
  static absl::StatusOr<std::unique_ptr<HistogramFilter>> Create(const RayTable& table,
                                                                 const FilterOptions& options,
                                                                 ThreadPool* pool = nullptr);
  HistogramFilter(const HistogramFilter&) = delete;
  HistogramFilter& operator=(const HistogramFilter&) = delete;

  // Uniform over free cells and all headings.
  void ResetUniform();
  // Gaussian around a map-frame pose (sigma in metres and radians); falls back
  // to uniform if no free cell lies within 3 sigma.
  void ResetToPose(const Pose2& map_pose, double sigma_m, double sigma_rad);

  // Motion update with a body-frame relative motion. InvalidArgument (and no
  // change of state) when ValidateMotion rejects it.
  absl::Status Predict(const Pose2& relative_motion);
  // The motions Predict accepts: finite, at most kMaxStepM of translation.
  // Callers that keep state of their own (Localizer's window) check first.
  static constexpr double kMaxStepM = 100.0;
  static absl::Status ValidateMotion(const Pose2& relative_motion);
  // Measurement update: belief *= L, renormalise, uniform floor, lost-track
  // rule (which may reset the belief and re-apply 'likelihood').
  // InvalidArgument if the volume does not match the grid.
  absl::Status Update(const LikelihoodVolume& likelihood);
  // The same update computed tile by tile from the rays, without a volume
  // (saves the volume's memory, as large as the belief, and one pass). Exact
  // when the cost is bounded (see CostIsBounded); otherwise cells far below
  // the bound may underflow to the floor.
  absl::Status UpdateWithRays(const Rays& rays, const LikelihoodOptions& options);
  // Estimate from the current belief. Its status follows these rules, first
  // match wins: kLost on the update that declared the track lost (see
  // FilterOptions; 'relocalized' is then set); kTracking when r68 <= tracking_radius_m and the top
  // mode holds
  // >= tracking_mode_mass; kAmbiguous when two or more modes hold >=
  // ambiguous_mode_mass each; kConverging otherwise. The status is remembered
  // for the lost-track rule, which only runs while tracking.
  PoseEstimate Estimate() const;

  const std::vector<float>& belief() const { return belief_; }
  int width() const { return width_; }
  int height() const { return height_; }
  int num_headings() const { return num_headings_; }
  const RayTable& table() const { return table_; }
  size_t memory_bytes() const;
  TrackStatus status() const { return status_; }
  // log sum_x bel(x) L(x) of the last update, with the predicted belief
  // normalised: the log marginal likelihood of that observation given all
  // earlier ones (summed over a sequence it compares models, e.g. plan
  // scales; see scale_calibration.h). 0 before the first update.
  double last_log_marginal() const { return last_log_marginal_; }

 private:
  HistogramFilter(const RayTable& table, const FilterOptions& options, ThreadPool* pool);
  // Scales the belief to sum 1; returns the sum before scaling.
  double Normalize();
  // belief *= exp(log L - max log L); returns the sums before and after.
  std::pair<double, double> ApplyLikelihood(const LikelihoodVolume& likelihood);
  // Evidence, lost-track rule, renormalisation and floor after the belief was
  // multiplied by L / exp(log_scale) * max L; 'reapply' multiplies a fresh
  // uniform belief by L again (for relocalization).
  void FinishUpdate(double mass_before, double mass_after, double log_scale,
                    const std::function<void()>& reapply);
  void ApplyFloor();
  // belief = belief * scale * (1 - floor) + floor / N over free cells.
  void ScaleAndFloor(double scale);
  void ShiftHeadings(double shift_bins, double sigma_bins);
  // Returns the mass left in free space.
  double TranslateSlices(const Pose2& motion, double sigma_m);

  const RayTable& table_;
  const FilterOptions options_;
  ThreadPool* const pool_;
  const int width_, height_, num_headings_;
  std::vector<float> belief_;
  std::vector<uint32_t> free_cells_;  // flat indices of free cells
  double last_log_evidence_ = 0;
  double last_log_marginal_ = 0;
  int bad_evidence_frames_ = 0;
  bool last_update_bad_ = false;
  mutable bool has_last_pose_ = false;
  mutable Pose2 last_pose_;
  bool relocalized_ = false;
  int64_t steps_ = 0;
  mutable TrackStatus status_ = TrackStatus::kConverging;
  mutable std::vector<float> marginal_;  // scratch for Estimate()
};

}  // namespace floc::core

#endif  // FLOC_CORE_FILTER_H_
