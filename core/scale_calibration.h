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
// halls. A frame with no other ray only moves the filters.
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
  absl::Status Validate() const;
};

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
  // 'table' must outlive the calibrator.
  static absl::StatusOr<std::unique_ptr<ScaleCalibrator>> Create(
      const RayTable& table, const ScaleCalibrationOptions& options, ThreadPool* pool = nullptr);

  // One frame: metric rays, and the metric motion since the previous frame
  // (ignored on the first frame). InvalidArgument (state unchanged) for bad
  // rays or motion.
  absl::Status Step(const Rays& rays, const Pose2& relative_motion);
  ScaleEstimate Estimate() const;

 private:
  ScaleCalibrator(const ScaleCalibrationOptions& options, std::vector<double> scales,
                  std::vector<std::unique_ptr<HistogramFilter>> filters, double clip_m);

  const ScaleCalibrationOptions options_;
  // Metric rays at or beyond this are ignored (see Step).
  const double clip_m_;
  const std::vector<double> scales_;
  std::vector<std::unique_ptr<HistogramFilter>> filters_;
  std::vector<double> log_evidence_;
  int frames_ = 0;
  double travelled_m_ = 0;
};

}  // namespace floc::core

#endif  // FLOC_CORE_SCALE_CALIBRATION_H_
