#include "eval/report.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/file_util.h"
#include "core/image_io.h"
#include "eval/config.h"

namespace floc::eval {
namespace {

using nlohmann::json;

std::string Pct(double fraction) { return absl::StrFormat("%.1f", 100.0 * fraction); }
std::string Metres(double m) { return absl::StrFormat("%.3f", m); }
std::string Ms(double ms) {
  return ms < 10 ? absl::StrFormat("%.2f", ms) : absl::StrFormat("%.1f", ms);
}

// JSON numbers must be finite; NaN/inf become null.
json Num(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }
json NumArray(const std::vector<double>& v) {
  json a = json::array();
  for (double x : v) a.push_back(Num(x));
  return a;
}

json LatencyJson(const LatencySummary& s) {
  return {{"count", s.count},
          {"mean_ms", Num(s.mean_ms)},
          {"median_ms", Num(s.median_ms)},
          {"p90_ms", Num(s.p90_ms)},
          {"max_ms", Num(s.max_ms)}};
}

json RecallJson(const SingleFrameRecall& r) {
  return {{"frames", r.num_frames},
          {"sr_0_1m", r.sr_0_1m},
          {"sr_0_5m", r.sr_0_5m},
          {"sr_1m", r.sr_1m},
          {"sr_1m_30deg", r.sr_1m_30deg},
          {"median_position_m", Num(r.median_position_m)},
          {"median_heading_deg", Num(r.median_heading_rad / kDeg)}};
}

// {"group": recall, ...}.
json GroupRecallJson(const std::vector<std::pair<std::string, SingleFrameRecall>>& groups) {
  json j = json::object();
  for (const auto& [group, recall] : groups) j[group] = RecallJson(recall);
  return j;
}

json CurveJson(const RecallCurve& c) {
  return {{"thresholds_m", c.thresholds}, {"recall", c.recall}};
}

json SequenceJson(const SequenceMetrics& m) {
  json success = json::object();
  for (size_t i = 0; i < m.thresholds.size(); ++i) {
    success[absl::StrFormat("%.1fm", m.thresholds[i])] = m.success_rate[i];
  }
  return {{"segments", m.num_segments},
          {"success", success},
          {"rmse_succ_m", m.rmse_succ_m},
          {"rmse_all_m", Num(m.rmse_all_m)},
          {"segments_succ_1m", m.num_succ_1m}};
}

json ConvergenceJson(const ConvergenceSummary& c) {
  return {{"segments", c.num_segments},
          {"converged", c.num_converged},
          {"mean_frames", c.mean_frames},
          {"median_frames", c.median_frames}};
}

absl::Status WriteText(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) return absl::PermissionDeniedError(absl::StrCat("cannot write ", path));
  out << text;
  out.close();
  if (!out) return absl::DataLossError(absl::StrCat("failed writing ", path));
  return absl::OkStatus();
}

absl::Status WritePng(const std::string& path, const cv::Mat& img) {
  absl::StatusOr<std::string> png = core::EncodePng(img);
  if (!png.ok()) return png.status();
  return core::WriteFileAtomic(path, *png);
}

}  // namespace

std::vector<int> DefaultFramesUsed(int segment_length) {
  std::vector<int> f;
  for (int n = 10; n < segment_length; n += 10) f.push_back(n);
  f.push_back(segment_length);
  return f;
}

std::vector<double> DefaultCurveThresholds() {
  // 0.05 m steps to 2 m: fine enough to read SR@0.1 m and SR@0.5 m off the plot.
  return LinearThresholds(2.0, 40);
}

ExperimentSummary Summarize(const ExperimentResult& r) {
  ExperimentSummary s;
  const ExperimentConfig& c = r.config;
  s.name = c.name;
  s.description = c.description;
  s.source = SourceKindName(c.source);
  s.backend = r.backend;
  s.mode = MatchModeName(c.localizer.likelihood.mode);
  // kF3Loc mode always matches with plain L1 and a temperature.
  s.cost = c.localizer.likelihood.mode == core::MatchMode::kF3Loc
               ? absl::StrFormat("l1 T=%g", c.localizer.likelihood.f3loc_temperature)
               : RobustCostName(c.localizer.likelihood.cost);
  s.num_headings = c.table.num_headings;
  s.cell_size_m = c.table.cell_size_m;
  s.notes = r.notes;
  s.table_build_ms = r.table_build_ms;
  s.wall_s = r.wall_s;

  const std::vector<double> thresholds = DefaultCurveThresholds();
  s.has_single = c.run_single_frame && !r.single.frames.empty();
  if (s.has_single) {
    std::vector<PoseError> argmax, refined;
    std::vector<double> lik, am, ref;
    for (const SingleFrameRecord& f : r.single.frames) {
      argmax.push_back(f.argmax_error);
      refined.push_back(f.refined_error);
      lik.push_back(f.likelihood_ms);
      am.push_back(f.argmax_ms);
      ref.push_back(f.refine_ms);
    }
    s.argmax = ComputeSingleFrameRecall(argmax);
    s.refined = ComputeSingleFrameRecall(refined);
    std::map<std::string, std::vector<PoseError>> by_group;
    for (const SingleFrameRecord& f : r.single.frames) {
      by_group[f.scene.substr(0, f.scene.find('/'))].push_back(f.refined_error);
    }
    for (const auto& [group, errors] : by_group) {
      s.refined_by_group.emplace_back(group, ComputeSingleFrameRecall(errors));
    }
    s.argmax_curve = ComputeRecallCurve(argmax, thresholds);
    s.refined_curve = ComputeRecallCurve(refined, thresholds);
    s.refined_curve_30deg = ComputeRecallCurve(refined, thresholds, 30.0 * kDeg);
    s.likelihood_ms = SummarizeLatency(lik);
    s.argmax_ms = SummarizeLatency(am);
    s.refine_ms = SummarizeLatency(ref);
    s.single_skipped = r.single.skipped;
  }

  s.has_sequences = c.run_sequences && !r.sequence.segments.empty();
  if (s.has_sequences) {
    std::vector<std::vector<double>> errors, argmax_errors;
    std::vector<std::optional<int>> c1, c05, rep;
    std::vector<double> lik, pred, upd, est, rt, conv_ms;
    for (const SegmentRecord& seg : r.sequence.segments) {
      errors.push_back(seg.errors);
      argmax_errors.push_back(seg.argmax_errors);
      c1.push_back(FramesToConvergence(seg.errors, 1.0));
      if (c1.back().has_value()) {
        double ms = 0;
        for (int k = 0; k < *c1.back() && k < static_cast<int>(seg.round_trip_ms.size()); ++k) {
          ms += seg.round_trip_ms[k];
        }
        conv_ms.push_back(ms);
      }
      c05.push_back(FramesToConvergence(seg.errors, 0.5));
      rep.push_back(FramesToReportedTracking(seg.statuses));
      for (size_t k = 0; k < seg.errors.size(); ++k) {
        if (seg.statuses[k] == core::TrackStatus::kTracking) {
          ++s.tracking_frames;
          if (!(seg.errors[k] < 1.0)) s.false_tracking_rate += 1.0;
        }
      }
      for (size_t k = 0; k < seg.timings.size(); ++k) {
        const core::StageTimings& t = seg.timings[k];
        lik.push_back(t.likelihood_ms);
        pred.push_back(t.predict_ms);
        upd.push_back(t.update_ms);
        est.push_back(t.estimate_ms);
        rt.push_back(seg.round_trip_ms[k]);
      }
    }
    if (s.tracking_frames > 0) s.false_tracking_rate /= s.tracking_frames;
    s.sequence = ComputeSequenceMetrics(errors);
    s.sequence_argmax = ComputeSequenceMetrics(argmax_errors);
    s.success_vs_frames = ComputeSuccessVsFrames(
        errors, DefaultFramesUsed(c.sequence.segment_length), SequenceThresholds());
    s.converge_1m = SummarizeConvergence(c1);
    s.converge_1m_compute = SummarizeLatency(conv_ms);
    s.converge_0_5m = SummarizeConvergence(c05);
    s.reported_tracking = SummarizeConvergence(rep);
    s.stage_likelihood = SummarizeLatency(lik);
    s.stage_predict = SummarizeLatency(pred);
    s.stage_update = SummarizeLatency(upd);
    s.stage_estimate = SummarizeLatency(est);
    s.round_trip = SummarizeLatency(rt);
    s.failed_observations = r.sequence.failed_observations;
  }
  return s;
}

namespace {

// The experiments table: what ran and how long.
void AppendExperiments(const std::vector<ExperimentSummary>& summaries, std::string* out) {
  std::string& md = *out;
  absl::StrAppend(&md,
                  "## Experiments\n\n| experiment | source | headings | mode/cost | "
                  "run time (s) | description |\n|---|---|---|---|---|---|\n");
  for (const ExperimentSummary& s : summaries) {
    // A '|' in free text would end the table cell.
    std::string description = s.description;
    for (size_t pos = description.find('|'); pos != std::string::npos;
         pos = description.find('|', pos + 2)) {
      description.replace(pos, 1, "\\|");
    }
    absl::StrAppend(&md, "| ", s.name, " | ", s.source, " | ", s.num_headings, " | ", s.mode, "/",
                    s.cost, " | ", absl::StrFormat("%.0f", s.wall_s), " | ", description, " |\n");
  }
  absl::StrAppend(&md, "\n");
}

// Single-frame recall, refined and argmax.
void AppendSingleFrame(const std::vector<ExperimentSummary>& summaries, std::string* out) {
  std::string& md = *out;
  absl::StrAppend(&md,
                  "## Single-frame localization\n\n"
                  "argmax = the best (0.1 m cell, heading bin) as F3Loc reports it; refined = "
                  "floc's continuous refinement of it. SR in %.\n\n"
                  "| experiment | source | headings | mode/cost | frames | SR@0.1m argmax | "
                  "SR@0.1m refined | SR@0.5m | SR@1m | SR@1m30° | median err (m) | "
                  "likelihood ms (median) |\n"
                  "|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  for (const ExperimentSummary& s : summaries) {
    if (!s.has_single) continue;
    absl::StrAppend(&md, "| ", s.name, " | ", s.source, " | ", s.num_headings, " | ", s.mode, "/",
                    s.cost, " | ", s.refined.num_frames, " | ", Pct(s.argmax.sr_0_1m), " | ",
                    Pct(s.refined.sr_0_1m), " | ", Pct(s.refined.sr_0_5m), " | ",
                    Pct(s.refined.sr_1m), " | ", Pct(s.refined.sr_1m_30deg), " | ",
                    Metres(s.refined.median_position_m), " | ", Ms(s.likelihood_ms.median_ms),
                    " |\n");
  }
  absl::StrAppend(&md,
                  "\nThe same with the plain argmax for every threshold:\n\n"
                  "| experiment | SR@0.1m | SR@0.5m | SR@1m | SR@1m30° | median err (m) |\n"
                  "|---|---|---|---|---|---|\n");
  for (const ExperimentSummary& s : summaries) {
    if (!s.has_single) continue;
    absl::StrAppend(&md, "| ", s.name, " | ", Pct(s.argmax.sr_0_1m), " | ", Pct(s.argmax.sr_0_5m),
                    " | ", Pct(s.argmax.sr_1m), " | ", Pct(s.argmax.sr_1m_30deg), " | ",
                    Metres(s.argmax.median_position_m), " |\n");
  }
  absl::StrAppend(&md, "\n");
}

// Sequence tracking: success, RMSE, convergence, false tracking.
void AppendTracking(const std::vector<ExperimentSummary>& summaries, std::string* out) {
  std::string& md = *out;
  absl::StrAppend(&md,
                  "## Sequence tracking (Gibson(t) style)\n\n"
                  "Success in % of segments; RMSE in metres; frames to converge = first frame "
                  "after which every error stays < 1 m (median over converged segments); "
                  "(converged / all segments) and the engine time to get there; reported = first "
                  "frame the filter said `tracking`; false tracking = % of `tracking` frames with "
                  "error >= 1 m.\n\n"
                  "| experiment | segments | SR@1m | SR@0.5m | SR@0.3m | SR@0.2m | RMSE(Succ) | "
                  "RMSE(All) | SR@0.2m argmax | converge (frames) | reported | false "
                  "tracking |\n"
                  "|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  for (const ExperimentSummary& s : summaries) {
    if (!s.has_sequences) continue;
    const SequenceMetrics& m = s.sequence;
    absl::StrAppend(&md, "| ", s.name, " | ", m.num_segments, " | ", Pct(m.success_rate[0]), " | ",
                    Pct(m.success_rate[1]), " | ", Pct(m.success_rate[2]), " | ",
                    Pct(m.success_rate[3]), " | ", Metres(m.rmse_succ_m), " | ",
                    Metres(m.rmse_all_m), " | ", Pct(s.sequence_argmax.success_rate[3]), " | ",
                    absl::StrFormat("%.0f (%d/%d), %.0f ms", s.converge_1m.median_frames,
                                    s.converge_1m.num_converged, s.converge_1m.num_segments,
                                    s.converge_1m_compute.median_ms),
                    " | ", absl::StrFormat("%.0f", s.reported_tracking.median_frames), " | ",
                    Pct(s.false_tracking_rate), " |\n");
  }
}

// Success at 1 m against the number of frames used.
void AppendSuccessVsFrames(const std::vector<ExperimentSummary>& summaries, std::string* out) {
  std::string& md = *out;
  absl::StrAppend(&md, "\n### Success at 1 m versus frames used\n\n| experiment |");
  const ExperimentSummary* first = nullptr;
  for (const ExperimentSummary& s : summaries) {
    if (s.has_sequences) {
      first = &s;
      break;
    }
  }
  for (int n : first->success_vs_frames.frames_used) absl::StrAppend(&md, " ", n, " |");
  absl::StrAppend(&md, "\n|---|");
  for (size_t i = 0; i < first->success_vs_frames.frames_used.size(); ++i) {
    absl::StrAppend(&md, "---|");
  }
  absl::StrAppend(&md, "\n");
  for (const ExperimentSummary& s : summaries) {
    if (!s.has_sequences) continue;
    absl::StrAppend(&md, "| ", s.name, " |");
    for (const std::vector<double>& row : s.success_vs_frames.rate) {
      absl::StrAppend(&md, " ", Pct(row[0]), " |");
    }
    absl::StrAppend(&md, "\n");
  }
}

// Per-stage latency of the sequence runs.
void AppendLatency(const std::vector<ExperimentSummary>& summaries, std::string* out) {
  std::string& md = *out;
  absl::StrAppend(&md,
                  "\n### Per-stage latency (ms per frame, median / p90)\n\n"
                  "| experiment | backend | likelihood | predict | update | estimate | step round "
                  "trip |\n|---|---|---|---|---|---|---|\n");
  for (const ExperimentSummary& s : summaries) {
    if (!s.has_sequences) continue;
    auto cell = [](const LatencySummary& l) {
      return absl::StrCat(Ms(l.median_ms), " / ", Ms(l.p90_ms));
    };
    absl::StrAppend(&md, "| ", s.name, " | ", s.backend, " | ", cell(s.stage_likelihood), " | ",
                    cell(s.stage_predict), " | ", cell(s.stage_update), " | ",
                    cell(s.stage_estimate), " | ", cell(s.round_trip), " |\n");
  }
  absl::StrAppend(&md, "\n");
}

// Suite-wide notes, then each experiment's (skipped frames included).
void AppendNotes(const std::vector<ExperimentSummary>& summaries, const ReportOptions& options,
                 std::string* out) {
  std::string& md = *out;
  bool any_notes = !options.notes.empty();
  if (any_notes) absl::StrAppend(&md, "## Notes\n\n");
  for (const std::string& n : options.notes) absl::StrAppend(&md, "* ", n, "\n");
  for (const ExperimentSummary& s : summaries) {
    if (s.notes.empty() && s.single_skipped == 0 && s.failed_observations == 0) continue;
    if (!any_notes) absl::StrAppend(&md, "## Notes\n\n");
    any_notes = true;
    for (const std::string& n : s.notes) absl::StrAppend(&md, "* ", s.name, ": ", n, "\n");
    if (s.single_skipped > 0) {
      absl::StrAppend(&md, "* ", s.name, ": ", s.single_skipped,
                      " single frames had no usable rays (counted as failures)\n");
    }
    if (s.failed_observations > 0) {
      absl::StrAppend(&md, "* ", s.name, ": ", s.failed_observations,
                      " sequence frames had no usable rays (odometry only)\n");
    }
  }
}

}  // namespace

std::string RenderMarkdown(const std::vector<ExperimentSummary>& summaries,
                           const ReportOptions& options) {
  std::string md = absl::StrCat("# ", options.title, "\n\n");
  if (!options.suite.empty()) absl::StrAppend(&md, "Suite: `", options.suite, "`\n\n");
  if (!options.command.empty()) {
    absl::StrAppend(&md, "Produced by:\n\n```\n", options.command, "\n```\n\n");
  }
  absl::StrAppend(&md,
                  "Metrics follow F3Loc's evaluation: recall = % of frames with position error "
                  "< threshold (1 m 30° also needs heading error < 30°); a 100-frame segment "
                  "from a uniform prior succeeds at X when all of its last 10 errors are < X; "
                  "RMSE over those last 10 frames, averaged over the segments that succeed at "
                  "1 m (Succ) and over all segments (All).\n\n");
  bool any_single = false, any_seq = false;
  for (const ExperimentSummary& s : summaries) {
    any_single |= s.has_single;
    any_seq |= s.has_sequences;
  }
  if (!summaries.empty()) AppendExperiments(summaries, &md);
  if (any_single) AppendSingleFrame(summaries, &md);
  if (any_seq) {
    AppendTracking(summaries, &md);
    AppendSuccessVsFrames(summaries, &md);
    AppendLatency(summaries, &md);
  }
  AppendNotes(summaries, options, &md);
  return md;
}

std::string RenderJson(const std::vector<ExperimentResult>& results,
                       const std::vector<ExperimentSummary>& summaries,
                       const ReportOptions& options) {
  json doc;
  doc["title"] = options.title;
  doc["suite"] = options.suite;
  doc["command"] = options.command;
  doc["notes"] = options.notes;
  doc["metric_definitions"] =
      "single frame: recall = fraction with position error < threshold (and heading < 30 deg "
      "for sr_1m_30deg); sequences: 100-frame segments from a uniform prior, success at X when "
      "all of the last 10 errors < X, RMSE over those 10 frames averaged over segments "
      "succeeding at 1 m (rmse_succ_m) and over all (rmse_all_m)";
  json exps = json::array();
  for (size_t i = 0; i < summaries.size(); ++i) {
    const ExperimentSummary& s = summaries[i];
    const ExperimentResult& r = results[i];
    const ExperimentConfig& c = r.config;
    json e;
    e["name"] = s.name;
    e["description"] = s.description;
    e["config"] = {{"source", s.source},
                   {"backend", s.backend},
                   {"headings", s.num_headings},
                   {"cell_size_m", s.cell_size_m},
                   {"max_range_m", c.table.max_range_m},
                   {"mode", s.mode},
                   {"cost", s.cost},
                   {"scale", c.localizer.likelihood.scale},
                   {"truncation_m", c.localizer.likelihood.truncation_m},
                   {"short_ray_factor", c.localizer.likelihood.short_ray_factor},
                   {"range_scale_samples", c.localizer.likelihood.range_scale_samples},
                   {"range_scale_max", c.localizer.likelihood.range_scale_max},
                   {"refine_with_observation", c.localizer.refine_with_observation},
                   {"single_frame_stride", c.single.stride},
                   {"segment_length", c.sequence.segment_length},
                   {"segments_per_scene", c.sequence.max_segments_per_scene},
                   {"oracle_noise_m", c.oracle.range_noise_m},
                   {"depth_quantile", c.depth.depth.range_quantile},
                   {"scan_band_m", {c.depth_scan.band_low_m, c.depth_scan.band_high_m}}};
    if (!r.model_version.empty()) {
      e["config"]["encoder_dir"] = c.encoder_dir;
      e["config"]["model_version"] = r.model_version;
    }
    std::vector<std::string> scenes;
    for (const auto& [name, fp] : r.floorplans) scenes.push_back(name);
    e["scenes"] = scenes;
    e["wall_s"] = s.wall_s;
    e["table_build_ms"] = s.table_build_ms;
    e["notes"] = s.notes;
    if (s.has_single) {
      e["single_frame"] = {{"argmax", RecallJson(s.argmax)},
                           {"refined", RecallJson(s.refined)},
                           {"refined_by_group", GroupRecallJson(s.refined_by_group)},
                           {"skipped", s.single_skipped},
                           {"curves",
                            {{"argmax", CurveJson(s.argmax_curve)},
                             {"refined", CurveJson(s.refined_curve)},
                             {"refined_30deg", CurveJson(s.refined_curve_30deg)}}},
                           {"latency",
                            {{"likelihood", LatencyJson(s.likelihood_ms)},
                             {"argmax", LatencyJson(s.argmax_ms)},
                             {"refine", LatencyJson(s.refine_ms)}}}};
    }
    if (s.has_sequences) {
      json svf = json::object();
      svf["frames_used"] = s.success_vs_frames.frames_used;
      svf["thresholds_m"] = s.success_vs_frames.thresholds;
      svf["rate"] = s.success_vs_frames.rate;
      json segs = json::array();
      for (const SegmentRecord& seg : r.sequence.segments) {
        json js;
        js["scene"] = seg.scene;
        js["start_frame"] = seg.start_frame;
        js["tail_rmse_m"] = Num(SegmentTailRmse(seg.errors));
        json succ = json::object();
        for (double t : SequenceThresholds()) {
          succ[absl::StrFormat("%.1fm", t)] = SegmentSucceeds(seg.errors, t);
        }
        js["success"] = succ;
        const std::optional<int> conv = FramesToConvergence(seg.errors, 1.0);
        js["frames_to_converge_1m"] = conv.has_value() ? json(*conv) : json(nullptr);
        const std::optional<int> rep = FramesToReportedTracking(seg.statuses);
        js["frames_to_reported_tracking"] = rep.has_value() ? json(*rep) : json(nullptr);
        js["errors_m"] = NumArray(seg.errors);
        js["heading_errors_deg"] = json::array();
        for (double h : seg.heading_errors) js["heading_errors_deg"].push_back(Num(h / kDeg));
        json st = json::array();
        for (core::TrackStatus t : seg.statuses) st.push_back(core::TrackStatusName(t));
        js["status"] = st;
        segs.push_back(js);
      }
      e["sequences"] = {{"refined", SequenceJson(s.sequence)},
                        {"argmax", SequenceJson(s.sequence_argmax)},
                        {"success_vs_frames", svf},
                        {"convergence",
                         {{"to_1m", ConvergenceJson(s.converge_1m)},
                          {"to_1m_compute", LatencyJson(s.converge_1m_compute)},
                          {"to_0_5m", ConvergenceJson(s.converge_0_5m)},
                          {"reported_tracking", ConvergenceJson(s.reported_tracking)}}},
                        {"false_tracking_rate", s.false_tracking_rate},
                        {"tracking_frames", s.tracking_frames},
                        {"failed_observations", s.failed_observations},
                        {"latency",
                         {{"likelihood", LatencyJson(s.stage_likelihood)},
                          {"predict", LatencyJson(s.stage_predict)},
                          {"update", LatencyJson(s.stage_update)},
                          {"estimate", LatencyJson(s.stage_estimate)},
                          {"round_trip", LatencyJson(s.round_trip)}}},
                        {"segments", segs}};
    }
    exps.push_back(e);
  }
  doc["experiments"] = exps;
  return doc.dump(1);
}

absl::StatusOr<std::vector<std::string>> WriteReport(const std::vector<ExperimentResult>& results,
                                                     const ReportOptions& options) {
  std::error_code ec;
  std::filesystem::create_directories(options.out_dir, ec);
  if (ec) {
    return absl::PermissionDeniedError(
        absl::StrCat("cannot create ", options.out_dir, ": ", ec.message()));
  }
  std::vector<ExperimentSummary> summaries;
  for (const ExperimentResult& r : results) summaries.push_back(Summarize(r));
  std::vector<std::string> written;
  const std::filesystem::path dir(options.out_dir);
  auto write = [&](const std::string& name, const std::string& text) -> absl::Status {
    const std::string path = (dir / name).string();
    if (absl::Status s = WriteText(path, text); !s.ok()) return s;
    written.push_back(path);
    return absl::OkStatus();
  };
  if (absl::Status s = write("results.md", RenderMarkdown(summaries, options)); !s.ok()) return s;
  if (absl::Status s = write("results.json", RenderJson(results, summaries, options)); !s.ok()) {
    return s;
  }
  if (!options.write_plots) return written;
  auto png = [&](const std::string& name, const cv::Mat& img) -> absl::Status {
    const std::string path = (dir / name).string();
    if (absl::Status s = WritePng(path, img); !s.ok()) return s;
    written.push_back(path);
    return absl::OkStatus();
  };

  std::vector<PlotSeries> recall, recall_argmax;
  for (const ExperimentSummary& s : summaries) {
    if (!s.has_single) continue;
    recall.push_back({s.name, s.refined_curve.thresholds, s.refined_curve.recall});
    recall_argmax.push_back({s.name, s.argmax_curve.thresholds, s.argmax_curve.recall});
  }
  if (!recall.empty()) {
    if (absl::Status s = png("recall_curves.png",
                             LinePlot("Single-frame recall (refined)", "position threshold (m)",
                                      "recall", recall, 0, 2, 0, 1));
        !s.ok()) {
      return s;
    }
    if (absl::Status s =
            png("recall_curves_argmax.png",
                LinePlot("Single-frame recall (plain argmax)", "position threshold (m)", "recall",
                         recall_argmax, 0, 2, 0, 1));
        !s.ok()) {
      return s;
    }
  }
  std::vector<PlotSeries> svf_all;
  for (size_t i = 0; i < summaries.size(); ++i) {
    const ExperimentSummary& s = summaries[i];
    const ExperimentResult& r = results[i];
    if (!s.has_sequences) continue;
    std::vector<double> frames(s.success_vs_frames.frames_used.begin(),
                               s.success_vs_frames.frames_used.end());
    std::vector<PlotSeries> per_threshold;
    for (size_t j = 0; j < s.success_vs_frames.thresholds.size(); ++j) {
      PlotSeries ps{absl::StrFormat("< %.1f m", s.success_vs_frames.thresholds[j]), frames, {}};
      for (const std::vector<double>& row : s.success_vs_frames.rate) ps.y.push_back(row[j]);
      if (j == 0) svf_all.push_back({s.name, frames, ps.y});
      per_threshold.push_back(std::move(ps));
    }
    if (absl::Status st =
            png(absl::StrCat("success_vs_frames_", s.name, ".png"),
                LinePlot(absl::StrCat("Success vs frames used: ", s.name), "frames used",
                         "success rate", per_threshold, 0, frames.back(), 0, 1));
        !st.ok()) {
      return st;
    }
    // Trajectories: the first few segments of the first scene.
    const std::string& scene = r.sequence.segments.front().scene;
    std::vector<SegmentRecord> segs;
    for (const SegmentRecord& seg : r.sequence.segments) {
      if (seg.scene == scene && segs.size() < 3) segs.push_back(seg);
    }
    auto fp = r.floorplans.find(scene);
    if (fp != r.floorplans.end() && fp->second != nullptr) {
      if (absl::Status st =
              png(absl::StrCat("trajectories_", s.name, ".png"),
                  TrajectoryPlot(*fp->second, segs, absl::StrCat(s.name, " on ", scene)));
          !st.ok()) {
        return st;
      }
    }
    auto hp = r.floorplans.find(r.sequence.heatmap_scene);
    if (!r.sequence.heatmaps.empty() && hp != r.floorplans.end() && hp->second != nullptr) {
      if (absl::Status st =
              png(absl::StrCat("posterior_", s.name, ".png"),
                  HeatmapSequencePlot(*hp->second, r.sequence.heatmaps,
                                      absl::StrCat("Posterior (max over heading, log) ", s.name,
                                                   " on ", r.sequence.heatmap_scene)));
          !st.ok()) {
        return st;
      }
    }
  }
  if (!svf_all.empty()) {
    const double max_frames = svf_all.front().x.back();
    if (absl::Status s = png("success_vs_frames.png",
                             LinePlot("Sequence success at 1 m vs frames used", "frames used",
                                      "success rate", svf_all, 0, max_frames, 0, 1));
        !s.ok()) {
      return s;
    }
  }
  return written;
}

}  // namespace floc::eval
