// Plan scale calibration: estimates how far a floorplan's stated resolution
// is off from a walk with metric observations (rays from a depth camera or
// the learned model) and metric relative motion (a phone's VIO).
//
// Model. A plan whose stated resolution is off by a factor s (true metres =
// s x plan metres) is a scaled copy of the building, so a metric ray of
// range d and a metric step t are d / s and t / s in the plan. Each scale
// hypothesis s_k runs its own histogram filter over the same ray table with
// rays and motion divided by s_k; the sum over the walk of each filter's log
// marginal likelihood (HistogramFilter::last_log_marginal) is the evidence
// for s_k (a profile likelihood over scale, the pose marginalised by the
// filter). The estimate is the best hypothesis refined by a parabola
// through its neighbours in log s.
//
// Confidence. Consecutive frames see nearly the same walls, so the evidence
// overcounts: the reported interval treats every 10 frames as one
// independent observation (posterior ~ exp(evidence / T), T = frames / 10),
// a deliberately conservative heuristic. 'resolved' says that the best
// scale lies inside the grid and beats every hypothesis more than one grid
// step away by at least 'min_margin_nats' of (untempered) evidence.
//
// Rays near the clip are ignored: a range clipped at the table's max range
// says only "at least this far", and at another scale the table clips its
// predictions elsewhere, which would bias the estimate towards 1 in open
// halls. A frame with no other ray only moves the filters. So that open
// halls keep their rays, a calibration matches against its own table, which
// reaches max_ray_range_m at the smallest scale (CalibrationTableOptions):
// a session's 10 m table would drop every ray beyond 7.1 m. No-return rays
// (Rays::no_return: a short-range sensor saw nothing within its range) are
// kept like returns below the clip: a hypothesis that predicts a wall closer
// than the bound pays for it. Dropped, they would favour the smaller scales,
// whose plans put more walls within the sensor's range.
//
// Units. Each hypothesis charges its residuals per METRIC metre (the
// likelihood's sharpness x s, its caps / s), so every hypothesis scores the
// same metric rays by the same density; charged per plan metre, the larger
// scales would see every residual shrunk and win on noise alone.
//
// Cost: hypotheses x one filter (memory and time); a calibration is a
// one-off walk, not a session's steady state.
//
// Frames and units: metres, radians; relative motion in the camera body
// frame as HistogramFilter::Predict takes it.
// Thread-safety: not thread-safe; one walk per calibrator.
#ifndef FLOC_CORE_SCALE_CALIBRATION_H_
#define FLOC_CORE_SCALE_CALIBRATION_H_

#include <memory>
#include <vector>

#include "absl/status/statusor.h"
#include "core/filter.h"
#include "core/floorplan.h"
#include "core/likelihood.h"
#include "core/observation.h"
#include "core/raymap.h"

namespace floc::core {

struct ScaleCalibrationOptions {
  double min_scale = 0.75;  // true metres per plan metre
  double max_scale = 1.33;
  int hypotheses = 15;  // log-spaced over [min_scale, max_scale]
  FilterOptions filter;
  // Truncated L1 by default: a wrong scale must lose by many rays a little,
  // not by a few rays that hit furniture.
  LikelihoodOptions likelihood{.cost = RobustCost::kTruncatedL1};
  double min_margin_nats = 10.0;
  // Metric rays at or beyond this are ignored (15 m: the learned model's
  // deepest depth hypothesis).
  double max_ray_range_m = 15.0;
  absl::Status Validate() const;
};

// 'base' with max_range_m raised (at most to 65 m) so that a metric ray of
// options.max_ray_range_m is unclipped at options.min_scale.
RayTableOptions CalibrationTableOptions(const RayTableOptions& base,
                                        const ScaleCalibrationOptions& options);

struct ScaleEstimate {
  double scale = 1.0;  // true metres per plan metre: multiply the resolution by it
  double interval_low = 0, interval_high = 0;  // 68 % (see the header)
  bool resolved = false;
  int frames = 0;
  double travelled_m = 0;            // metric path length so far
  std::vector<double> scales;        // the hypotheses
  std::vector<double> log_evidence;  // per hypothesis, summed over the walk
};

class ScaleCalibrator {
 public:
  // Matches against 'table' as it is ('table' must outlive the
  // calibrator): rays beyond its reach at min_scale are ignored.
  static absl::StatusOr<std::unique_ptr<ScaleCalibrator>> Create(
      const RayTable& table, const ScaleCalibrationOptions& options, ThreadPool* pool = nullptr);
  // Matches against 'table' ('plan''s; must outlive the calibrator) when it
  // reaches as far as CalibrationTableOptions asks, else against its own
  // table built from 'plan' (on 'pool'; ~the session table's build time and
  // memory, see TableBytesFor).
  static absl::StatusOr<std::unique_ptr<ScaleCalibrator>> Create(
      const Floorplan& plan, const RayTable& table, const ScaleCalibrationOptions& options,
      ThreadPool* pool = nullptr);
  // The bytes of the table the second Create would build (0: it uses 'table').
  static int64_t TableBytesFor(const Floorplan& plan, const RayTable& table,
                               const ScaleCalibrationOptions& options);

  // One frame: metric rays, and the metric motion since the previous frame
  // (ignored on the first frame). InvalidArgument (state unchanged) for bad
  // rays or motion.
  absl::Status Step(const Rays& rays, const Pose2& relative_motion);
  ScaleEstimate Estimate() const;

 private:
  // 'table' is 'owned_table' when that is set. 'options' are valid.
  static absl::StatusOr<std::unique_ptr<ScaleCalibrator>> Make(
      const RayTable& table, const ScaleCalibrationOptions& options, ThreadPool* pool,
      std::unique_ptr<const RayTable> owned_table);
  ScaleCalibrator(const ScaleCalibrationOptions& options, std::vector<double> scales,
                  std::vector<std::unique_ptr<HistogramFilter>> filters, double clip_m,
                  std::unique_ptr<const RayTable> owned_table);

  const ScaleCalibrationOptions options_;
  // The table the filters match against when the calibrator built it
  // (declared before them: destroyed after them).
  const std::unique_ptr<const RayTable> owned_table_;
  // Metric rays at or beyond this are ignored (see Step).
  const double clip_m_;
  const std::vector<double> scales_;
  std::vector<std::unique_ptr<HistogramFilter>> filters_;
  std::vector<LikelihoodOptions> likelihoods_;  // per hypothesis, in metric units
  std::vector<double> log_evidence_;
  int frames_ = 0;
  double travelled_m_ = 0;
};

}  // namespace floc::core

#endif  // FLOC_CORE_SCALE_CALIBRATION_H_
