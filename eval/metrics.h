// The papers' evaluation metrics, as pure functions over pose errors.
//
// Definitions follow F3Loc's public evaluation (docs: shared/reference/
// f3loc-notes.md, "Metrics") and the FLoc paper:
//  * single frame: recall = fraction of frames whose position error is
//    strictly below a threshold (SR@0.1 m, SR@0.5 m, SR@1 m), and SR@1 m 30 deg
//    = position error < 1 m AND heading error < 30 deg. An error exactly equal
//    to a threshold is a failure ("< X", as the papers write it).
//  * sequences (Gibson(t) style): every segment runs from a uniform prior; it
//    succeeds at X when ALL of its last 10 position errors are < X. RMSE is
//    computed over those last 10 frames per segment and averaged over the
//    segments that succeed at 1 m ("RMSE(Succ)") and over all ("RMSE(All)").
//
// Units: metres and radians. Heading errors are the absolute wrapped
// difference, in [0, pi], so 359 deg vs 1 deg is a 2 deg error.
// Thread-safety: pure functions and plain value types.
#ifndef FLOC_EVAL_METRICS_H_
#define FLOC_EVAL_METRICS_H_

#include <cstdint>
#include <optional>
#include <vector>

#include "core/filter.h"
#include "core/geometry.h"
#include "core/likelihood.h"

namespace floc::eval {

inline constexpr double kDeg = 0.017453292519943295;  // radians per degree

// Position and heading error of one estimate against ground truth.
struct PoseError {
  double position_m = 0;
  double heading_rad = 0;  // in [0, pi]
};

// Absolute heading difference wrapped to [0, pi].
double HeadingError(double yaw_a, double yaw_b);
PoseError ComputePoseError(const core::Pose2& estimate, const core::Pose2& truth);

// ---- Single frame --------------------------------------------------------

struct SingleFrameRecall {
  int64_t num_frames = 0;
  double sr_0_1m = 0;  // fraction in [0, 1]
  double sr_0_5m = 0;
  double sr_1m = 0;
  double sr_1m_30deg = 0;
  double median_position_m = 0;  // 0 when empty
  double median_heading_rad = 0;
};

// Fraction of 'errors' with position < 'max_position_m' and (when given)
// heading < 'max_heading_rad'. Empty input -> 0.
double Recall(const std::vector<PoseError>& errors, double max_position_m,
              std::optional<double> max_heading_rad = std::nullopt);

SingleFrameRecall ComputeSingleFrameRecall(const std::vector<PoseError>& errors);

// A recall-versus-threshold curve: recall[i] = Recall(errors, thresholds[i]).
struct RecallCurve {
  std::vector<double> thresholds;
  std::vector<double> recall;
};
// Position recall at 'thresholds' (metres), each with the optional heading
// limit applied as well.
RecallCurve ComputeRecallCurve(const std::vector<PoseError>& errors,
                               const std::vector<double>& thresholds,
                               std::optional<double> max_heading_rad = std::nullopt);
// Evenly spaced thresholds in (0, max]: max/n, 2 max/n, ..., max.
std::vector<double> LinearThresholds(double max, int n);

// ---- Sequences -----------------------------------------------------------

inline constexpr int kSegmentLength = 100;  // frames per Gibson(t) segment
inline constexpr int kTailFrames = 10;      // success / RMSE look at the last 10

// Thresholds of the sequence table, metres.
inline const std::vector<double>& SequenceThresholds() {
  static const std::vector<double> kThresholds = {1.0, 0.5, 0.3, 0.2};
  return kThresholds;
}

// Whether the segment whose per-frame position errors are 'errors' succeeds
// at 'threshold_m' using its first 'frames_used' frames (default: all): every
// one of the last min(kTailFrames, frames_used) of those frames is < threshold.
// Empty segments (or frames_used <= 0) never succeed.
bool SegmentSucceeds(const std::vector<double>& errors, double threshold_m, int frames_used = -1);

// RMSE of the last min(kTailFrames, n) position errors. 0 for an empty segment.
double SegmentTailRmse(const std::vector<double>& errors);

struct SequenceMetrics {
  int64_t num_segments = 0;
  std::vector<double> thresholds;    // SequenceThresholds()
  std::vector<double> success_rate;  // per threshold, fraction in [0, 1]
  double rmse_succ_m = 0;            // over segments that succeed at 1 m; 0 if none
  double rmse_all_m = 0;             // over all segments
  int64_t num_succ_1m = 0;
};
// 'segments' holds one vector of per-frame position errors per segment.
SequenceMetrics ComputeSequenceMetrics(const std::vector<std::vector<double>>& segments);

// Success rate versus number of frames used (the FLoc paper's Fig. 3):
// rate[i][j] = fraction of segments that succeed at thresholds[j] using their
// first frames_used[i] frames. Segments shorter than frames_used[i] use all
// their frames.
struct SuccessVsFrames {
  std::vector<int> frames_used;
  std::vector<double> thresholds;
  std::vector<std::vector<double>> rate;
};
SuccessVsFrames ComputeSuccessVsFrames(const std::vector<std::vector<double>>& segments,
                                       const std::vector<int>& frames_used,
                                       const std::vector<double>& thresholds);

// ---- Convergence ---------------------------------------------------------

// 1-based number of frames until the estimate converged for good: the
// smallest k such that errors[k-1 .. end] are all < 'threshold_m'. nullopt if
// the last error is not below the threshold (never converged).
std::optional<int> FramesToConvergence(const std::vector<double>& errors, double threshold_m);

// 1-based number of frames until the filter first reported kTracking, or nullopt.
std::optional<int> FramesToReportedTracking(const std::vector<core::TrackStatus>& statuses);

// Summary over segments of an optional per-segment count.
struct ConvergenceSummary {
  int64_t num_segments = 0;
  int64_t num_converged = 0;
  double mean_frames = 0;  // over converged segments; 0 if none
  double median_frames = 0;
};
ConvergenceSummary SummarizeConvergence(const std::vector<std::optional<int>>& frames);

// ---- Latency -------------------------------------------------------------

struct LatencySummary {
  int64_t count = 0;
  double mean_ms = 0, median_ms = 0, p90_ms = 0, max_ms = 0;
};
// Order statistics use the nearest-rank definition (p90 = value at rank
// ceil(0.9 n)). Empty -> all zero.
LatencySummary SummarizeLatency(std::vector<double> samples_ms);

// ---- Argmax as F3Loc reports it -----------------------------------------

struct VolumeArgmax {
  int cx = -1, cy = -1, heading = -1;
  float log_likelihood = 0;
};
// The maximum of 'volume' with F3Loc's filter-eval tie rule: max-pool over
// heading, take the first maximal cell in row-major order (rows of increasing
// y, then increasing x), then the first maximal heading bin at that cell.
// cx = -1 when the volume has no finite value.
VolumeArgmax F3LocArgmax(const core::LikelihoodVolume& volume);

}  // namespace floc::eval

#endif  // FLOC_EVAL_METRICS_H_
