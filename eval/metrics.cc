#include "eval/metrics.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace floc::eval {
namespace {

// Median of a copy; 0 for empty input. Even counts average the middle two.
double Median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  // NaN (no estimate) ranks as an infinitely large error.
  for (double& x : v) {
    if (std::isnan(x)) x = std::numeric_limits<double>::infinity();
  }
  const size_t mid = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + mid, v.end());
  const double upper = v[mid];
  if (v.size() % 2 == 1) return upper;
  const double lower = *std::max_element(v.begin(), v.begin() + mid);
  return 0.5 * (lower + upper);
}

}  // namespace

double HeadingError(double yaw_a, double yaw_b) {
  // WrapAngle maps to [-pi, pi); the absolute value is then in [0, pi].
  return std::abs(core::WrapAngle(yaw_a - yaw_b));
}

PoseError ComputePoseError(const core::Pose2& estimate, const core::Pose2& truth) {
  return {std::hypot(estimate.x - truth.x, estimate.y - truth.y),
          HeadingError(estimate.yaw, truth.yaw)};
}

double Recall(const std::vector<PoseError>& errors, double max_position_m,
              std::optional<double> max_heading_rad) {
  if (errors.empty()) return 0.0;
  int64_t hits = 0;
  for (const PoseError& e : errors) {
    // Non-finite errors (a failed estimate) compare false and count as misses.
    const bool position_ok = e.position_m < max_position_m;
    const bool heading_ok = !max_heading_rad.has_value() || e.heading_rad < *max_heading_rad;
    if (position_ok && heading_ok) ++hits;
  }
  return static_cast<double>(hits) / static_cast<double>(errors.size());
}

SingleFrameRecall ComputeSingleFrameRecall(const std::vector<PoseError>& errors) {
  SingleFrameRecall r;
  r.num_frames = static_cast<int64_t>(errors.size());
  r.sr_0_1m = Recall(errors, 0.1);
  r.sr_0_5m = Recall(errors, 0.5);
  r.sr_1m = Recall(errors, 1.0);
  r.sr_1m_30deg = Recall(errors, 1.0, 30.0 * kDeg);
  std::vector<double> pos, head;
  pos.reserve(errors.size());
  head.reserve(errors.size());
  for (const PoseError& e : errors) {
    pos.push_back(e.position_m);
    head.push_back(e.heading_rad);
  }
  r.median_position_m = Median(std::move(pos));
  r.median_heading_rad = Median(std::move(head));
  return r;
}

RecallCurve ComputeRecallCurve(const std::vector<PoseError>& errors,
                               const std::vector<double>& thresholds,
                               std::optional<double> max_heading_rad) {
  RecallCurve curve;
  curve.thresholds = thresholds;
  curve.recall.reserve(thresholds.size());
  for (double t : thresholds) curve.recall.push_back(Recall(errors, t, max_heading_rad));
  return curve;
}

std::vector<double> LinearThresholds(double max, int n) {
  std::vector<double> t;
  if (n <= 0 || !(max > 0)) return t;
  t.reserve(n);
  for (int i = 1; i <= n; ++i) t.push_back(max * i / n);
  return t;
}

bool SegmentSucceeds(const std::vector<double>& errors, double threshold_m, int frames_used) {
  const int n = static_cast<int>(errors.size());
  const int used = frames_used < 0 ? n : std::min(frames_used, n);
  if (used <= 0) return false;
  const int first = std::max(0, used - kTailFrames);
  for (int i = first; i < used; ++i) {
    if (!(errors[i] < threshold_m)) return false;  // also rejects NaN
  }
  return true;
}

double SegmentTailRmse(const std::vector<double>& errors) {
  const int n = static_cast<int>(errors.size());
  if (n == 0) return 0.0;
  const int first = std::max(0, n - kTailFrames);
  double sum = 0;
  for (int i = first; i < n; ++i) sum += errors[i] * errors[i];
  return std::sqrt(sum / (n - first));
}

SequenceMetrics ComputeSequenceMetrics(const std::vector<std::vector<double>>& segments) {
  SequenceMetrics m;
  m.num_segments = static_cast<int64_t>(segments.size());
  m.thresholds = SequenceThresholds();
  m.success_rate.assign(m.thresholds.size(), 0.0);
  if (segments.empty()) return m;
  double rmse_succ_sum = 0, rmse_all_sum = 0;
  for (const std::vector<double>& seg : segments) {
    for (size_t j = 0; j < m.thresholds.size(); ++j) {
      if (SegmentSucceeds(seg, m.thresholds[j])) m.success_rate[j] += 1.0;
    }
    const double rmse = SegmentTailRmse(seg);
    rmse_all_sum += rmse;
    if (SegmentSucceeds(seg, 1.0)) {
      rmse_succ_sum += rmse;
      ++m.num_succ_1m;
    }
  }
  for (double& s : m.success_rate) s /= static_cast<double>(segments.size());
  m.rmse_all_m = rmse_all_sum / static_cast<double>(segments.size());
  m.rmse_succ_m = m.num_succ_1m > 0 ? rmse_succ_sum / static_cast<double>(m.num_succ_1m) : 0.0;
  return m;
}

SuccessVsFrames ComputeSuccessVsFrames(const std::vector<std::vector<double>>& segments,
                                       const std::vector<int>& frames_used,
                                       const std::vector<double>& thresholds) {
  SuccessVsFrames s;
  s.frames_used = frames_used;
  s.thresholds = thresholds;
  s.rate.assign(frames_used.size(), std::vector<double>(thresholds.size(), 0.0));
  if (segments.empty()) return s;
  for (size_t i = 0; i < frames_used.size(); ++i) {
    for (size_t j = 0; j < thresholds.size(); ++j) {
      int64_t hits = 0;
      for (const std::vector<double>& seg : segments) {
        if (SegmentSucceeds(seg, thresholds[j], frames_used[i])) ++hits;
      }
      s.rate[i][j] = static_cast<double>(hits) / static_cast<double>(segments.size());
    }
  }
  return s;
}

std::optional<int> FramesToConvergence(const std::vector<double>& errors, double threshold_m) {
  int k = static_cast<int>(errors.size());
  while (k > 0 && errors[k - 1] < threshold_m) --k;
  if (k == static_cast<int>(errors.size())) return std::nullopt;
  return k + 1;
}

std::optional<int> FramesToReportedTracking(const std::vector<core::TrackStatus>& statuses) {
  for (size_t i = 0; i < statuses.size(); ++i) {
    if (statuses[i] == core::TrackStatus::kTracking) return static_cast<int>(i) + 1;
  }
  return std::nullopt;
}

ConvergenceSummary SummarizeConvergence(const std::vector<std::optional<int>>& frames) {
  ConvergenceSummary s;
  s.num_segments = static_cast<int64_t>(frames.size());
  std::vector<double> values;
  for (const std::optional<int>& f : frames) {
    if (f.has_value()) values.push_back(*f);
  }
  s.num_converged = static_cast<int64_t>(values.size());
  if (!values.empty()) {
    double sum = 0;
    for (double v : values) sum += v;
    s.mean_frames = sum / values.size();
    s.median_frames = Median(values);
  }
  return s;
}

LatencySummary SummarizeLatency(std::vector<double> samples_ms) {
  LatencySummary s;
  std::erase_if(samples_ms, [](double v) { return !std::isfinite(v); });
  s.count = static_cast<int64_t>(samples_ms.size());
  if (samples_ms.empty()) return s;
  std::sort(samples_ms.begin(), samples_ms.end());
  double sum = 0;
  for (double v : samples_ms) sum += v;
  s.mean_ms = sum / samples_ms.size();
  s.median_ms = Median(samples_ms);
  const size_t n = samples_ms.size();
  const size_t rank = static_cast<size_t>(std::ceil(0.9 * static_cast<double>(n) - 1e-9));
  s.p90_ms = samples_ms[std::clamp<size_t>(rank, 1, n) - 1];
  s.max_ms = samples_ms.back();
  return s;
}

VolumeArgmax F3LocArgmax(const core::LikelihoodVolume& volume) {
  VolumeArgmax best;
  const int64_t cells = volume.num_cells();
  if (volume.num_headings <= 0 || cells <= 0 ||
      volume.log_likelihood.size() < static_cast<size_t>(cells * volume.num_headings)) {
    return best;
  }
  float best_value = -std::numeric_limits<float>::infinity();
  int64_t best_cell = -1;
  // Max-pool over heading per cell; a strictly greater value is needed to move
  // to a later cell, so the first maximal cell in row-major order wins.
  for (int64_t c = 0; c < cells; ++c) {
    float cell_max = -std::numeric_limits<float>::infinity();
    for (int o = 0; o < volume.num_headings; ++o) {
      cell_max = std::max(cell_max, volume.log_likelihood[o * cells + c]);
    }
    if (cell_max > best_value) {
      best_value = cell_max;
      best_cell = c;
    }
  }
  if (best_cell < 0) return best;
  for (int o = 0; o < volume.num_headings; ++o) {
    if (volume.log_likelihood[o * cells + best_cell] == best_value) {
      best.heading = o;
      break;
    }
  }
  best.cx = static_cast<int>(best_cell % volume.width);
  best.cy = static_cast<int>(best_cell / volume.width);
  best.log_likelihood = best_value;
  return best;
}

}  // namespace floc::eval
