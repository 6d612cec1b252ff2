// Turning experiment results into the figures the papers report: a Markdown
// table, a JSON file with every figure, and PNG plots (recall curves, success
// versus frames used, trajectories over the floorplan, posterior heatmaps).
// Percentages in tables are recall / success fractions x 100; distances in
// metres, latencies in milliseconds.
// Thread-safety: pure functions (file writers touch only their outputs).
#ifndef FLOC_EVAL_REPORT_H_
#define FLOC_EVAL_REPORT_H_

#include <opencv2/core/mat.hpp>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "eval/metrics.h"
#include "eval/plots.h"
#include "eval/runner.h"

namespace floc::eval {

// Frame counts at which "success versus frames used" is evaluated.
std::vector<int> DefaultFramesUsed(int segment_length);
// Thresholds of the recall curves (metres).
std::vector<double> DefaultCurveThresholds();

struct ExperimentSummary {
  std::string name, description, source, backend, mode, cost;
  int num_headings = 0;
  double cell_size_m = 0;
  bool has_single = false, has_sequences = false;
  // Single frame: F3Loc's argmax and floc's refined estimate.
  SingleFrameRecall argmax, refined;
  // The refined recall per scene group (a scene "group/name" belongs to
  // "group"; a name without '/' is its own group), in name order: suites
  // mix scene groups, and a goal per group must not hide in the pooled figure.
  std::vector<std::pair<std::string, SingleFrameRecall>> refined_by_group;
  RecallCurve argmax_curve, refined_curve, refined_curve_30deg;
  LatencySummary likelihood_ms, argmax_ms, refine_ms;
  int64_t single_skipped = 0;
  // Sequences (Gibson(t) style), on the filter's refined estimate and on its
  // raw argmax.
  SequenceMetrics sequence, sequence_argmax;
  SuccessVsFrames success_vs_frames;
  ConvergenceSummary converge_1m, converge_0_5m, reported_tracking;
  // Engine time (sum of step round trips) until convergence to 1 m, over
  // converged segments.
  LatencySummary converge_1m_compute;
  double false_tracking_rate = 0;  // kTracking frames with error >= 1 m / kTracking frames
  int64_t tracking_frames = 0;
  LatencySummary stage_likelihood, stage_predict, stage_update, stage_estimate, round_trip;
  int64_t failed_observations = 0;
  double table_build_ms = 0, wall_s = 0;
  std::vector<std::string> notes;
};

ExperimentSummary Summarize(const ExperimentResult& result);

struct ReportOptions {
  std::string out_dir;  // created if missing
  std::string title = "floc evaluation";
  std::string command;  // the command line that produced the results
  std::string suite;    // suite name (may be empty)
  bool write_plots = true;
  std::vector<std::string> notes;  // run-level notes (e.g. skipped experiments)
};

// Markdown tables for 'summaries' (no file I/O).
std::string RenderMarkdown(const std::vector<ExperimentSummary>& summaries,
                           const ReportOptions& options);
// The JSON document (every figure, per-segment details) as text.
std::string RenderJson(const std::vector<ExperimentResult>& results,
                       const std::vector<ExperimentSummary>& summaries,
                       const ReportOptions& options);

// Writes results.md, results.json and (optionally) the PNG plots into
// options.out_dir. Returns the list of files written.
absl::StatusOr<std::vector<std::string>> WriteReport(const std::vector<ExperimentResult>& results,
                                                     const ReportOptions& options);

}  // namespace floc::eval

#endif  // FLOC_EVAL_REPORT_H_
