#include "core/scale_calibration.h"

#include <algorithm>
#include <cmath>

#include "absl/strings/str_cat.h"

namespace floc::core {

absl::Status ScaleCalibrationOptions::Validate() const {
  if (!(min_scale > 0.1 && max_scale < 10 && min_scale < max_scale))
    return absl::InvalidArgumentError(
        "ScaleCalibrationOptions: need 0.1 < min_scale < max_scale < 10");
  if (hypotheses < 3 || hypotheses > 64)
    return absl::InvalidArgumentError("ScaleCalibrationOptions.hypotheses must be in [3, 64]");
  if (!(min_margin_nats >= 0))
    return absl::InvalidArgumentError("ScaleCalibrationOptions.min_margin_nats must be >= 0");
  if (!(max_ray_range_m >= 1 && max_ray_range_m <= 40))
    return absl::InvalidArgumentError(
        "ScaleCalibrationOptions.max_ray_range_m must be in [1, 40] m");
  if (absl::Status s = filter.Validate(); !s.ok()) return s;
  return likelihood.Validate();
}

namespace {

// Rays are kept this far inside the table's clip (at the smallest scale).
constexpr double kClipMargin = 0.95;

// Metric ranges below this are below the table's clip at every scale.
double ClipFor(double table_range_m, const ScaleCalibrationOptions& options) {
  return kClipMargin * table_range_m * options.min_scale;
}

bool Reaches(const RayTable& table, const ScaleCalibrationOptions& options) {
  return ClipFor(table.options().max_range_m, options) >= options.max_ray_range_m - 1e-9;
}

}  // namespace

RayTableOptions CalibrationTableOptions(const RayTableOptions& base,
                                        const ScaleCalibrationOptions& options) {
  RayTableOptions out = base;
  const double needed = options.max_ray_range_m / (kClipMargin * options.min_scale);
  out.max_range_m = std::min(65.0, std::max(base.max_range_m, needed));
  return out;
}

int64_t ScaleCalibrator::TableBytesFor(const Floorplan& plan, const RayTable& table,
                                       const ScaleCalibrationOptions& options) {
  if (Reaches(table, options)) return 0;
  return RayTable::MemoryBytesFor(plan, CalibrationTableOptions(table.options(), options));
}

absl::StatusOr<std::unique_ptr<ScaleCalibrator>> ScaleCalibrator::Create(
    const Floorplan& plan, const RayTable& table, const ScaleCalibrationOptions& options,
    ThreadPool* pool) {
  if (absl::Status s = options.Validate(); !s.ok()) return s;
  if (Reaches(table, options)) return Make(table, options, pool, nullptr);
  absl::StatusOr<RayTable> own =
      RayTable::Build(plan, CalibrationTableOptions(table.options(), options), pool);
  if (!own.ok()) return own.status();
  auto owned = std::make_unique<const RayTable>(std::move(*own));
  const RayTable& ref = *owned;
  return Make(ref, options, pool, std::move(owned));
}

absl::StatusOr<std::unique_ptr<ScaleCalibrator>> ScaleCalibrator::Create(
    const RayTable& table, const ScaleCalibrationOptions& options, ThreadPool* pool) {
  if (absl::Status s = options.Validate(); !s.ok()) return s;
  return Make(table, options, pool, nullptr);
}

absl::StatusOr<std::unique_ptr<ScaleCalibrator>> ScaleCalibrator::Make(
    const RayTable& table, const ScaleCalibrationOptions& options, ThreadPool* pool,
    std::unique_ptr<const RayTable> owned_table) {
  std::vector<double> scales(options.hypotheses);
  const double l0 = std::log(options.min_scale), l1 = std::log(options.max_scale);
  for (int k = 0; k < options.hypotheses; ++k)
    scales[k] = std::exp(l0 + (l1 - l0) * k / (options.hypotheses - 1));
  std::vector<std::unique_ptr<HistogramFilter>> filters;
  for (int k = 0; k < options.hypotheses; ++k) {
    absl::StatusOr<std::unique_ptr<HistogramFilter>> f =
        HistogramFilter::Create(table, options.filter, pool);
    if (!f.ok()) return f.status();
    filters.push_back(std::move(*f));
  }
  const double clip_m =
      std::min(options.max_ray_range_m, ClipFor(table.options().max_range_m, options));
  return std::unique_ptr<ScaleCalibrator>(new ScaleCalibrator(
      options, std::move(scales), std::move(filters), clip_m, std::move(owned_table)));
}

ScaleCalibrator::ScaleCalibrator(const ScaleCalibrationOptions& options, std::vector<double> scales,
                                 std::vector<std::unique_ptr<HistogramFilter>> filters,
                                 double clip_m, std::unique_ptr<const RayTable> owned_table)
    : options_(options),
      owned_table_(std::move(owned_table)),
      clip_m_(clip_m),
      scales_(std::move(scales)),
      filters_(std::move(filters)),
      log_evidence_(scales_.size(), 0.0) {
  // A hypothesis compares plan-metre residuals e / s_k; charging them per
  // METRIC metre (sharpness x s_k, caps / s_k) keeps every hypothesis's
  // likelihood a density over the same metric rays. Charged per plan metre,
  // the larger scales would see every residual shrunk and win on noise alone.
  // (Exact for the L1-family costs; the beam mixture keeps its plan-metre
  // shape terms.)
  for (double s : scales_) {
    LikelihoodOptions l = options_.likelihood;
    l.scale *= s;
    l.truncation_m /= s;
    likelihoods_.push_back(l);
  }
}

absl::Status ScaleCalibrator::Step(const Rays& rays, const Pose2& relative_motion) {
  if (absl::Status s = rays.Validate(); !s.ok()) return s;
  if (frames_ > 0) {
    if (absl::Status s = HistogramFilter::ValidateMotion(relative_motion); !s.ok()) return s;
  }
  // Rays at the clip carry no scale (only "at least this far"), and the
  // table clips its predictions at max_range in PLAN metres: keep the rays
  // every hypothesis sees unclipped, the same set for all.
  Rays usable = rays;
  usable.valid.assign(rays.size(), 1);
  int kept = 0;
  for (size_t i = 0; i < rays.size(); ++i) {
    const bool ok = rays.is_valid(i) && rays.ranges[i] < clip_m_;
    usable.valid[i] = ok ? 1 : 0;
    kept += ok && rays.weight(i) > 0;
  }
  for (size_t k = 0; k < scales_.size(); ++k) {
    const double inv = 1.0 / scales_[k];
    if (frames_ > 0) {
      const Pose2 motion{relative_motion.x * inv, relative_motion.y * inv, relative_motion.yaw};
      if (absl::Status s = filters_[k]->Predict(motion); !s.ok()) return s;
    }
    if (kept == 0) continue;  // nothing to weigh the scales by this frame
    Rays scaled = usable;
    for (double& r : scaled.ranges) r *= inv;
    if (absl::Status s = filters_[k]->UpdateWithRays(scaled, likelihoods_[k]); !s.ok()) return s;
    log_evidence_[k] += filters_[k]->last_log_marginal();
  }
  if (frames_ > 0) travelled_m_ += std::hypot(relative_motion.x, relative_motion.y);
  ++frames_;
  return absl::OkStatus();
}

ScaleEstimate ScaleCalibrator::Estimate() const {
  ScaleEstimate e;
  e.frames = frames_;
  e.travelled_m = travelled_m_;
  e.scales = scales_;
  e.log_evidence = log_evidence_;
  const int n = static_cast<int>(scales_.size());
  if (frames_ == 0) {
    e.interval_low = scales_.front(), e.interval_high = scales_.back();
    return e;
  }
  const int best = static_cast<int>(std::max_element(log_evidence_.begin(), log_evidence_.end()) -
                                    log_evidence_.begin());
  // Parabola through the best and its neighbours, in log s.
  double log_s = std::log(scales_[best]);
  if (best > 0 && best + 1 < n) {
    const double a = log_evidence_[best - 1], b = log_evidence_[best], c = log_evidence_[best + 1];
    const double denom = a - 2 * b + c;
    if (denom < 0) {
      const double step = std::log(scales_[best + 1]) - std::log(scales_[best]);
      log_s += std::clamp(0.5 * (a - c) / denom, -0.5, 0.5) * step;
    }
  }
  e.scale = std::exp(log_s);
  // Tempered posterior over the grid for the interval.
  const double temperature = std::max(1.0, frames_ / 10.0);
  std::vector<double> w(n);
  double total = 0;
  for (int k = 0; k < n; ++k)
    total += w[k] = std::exp((log_evidence_[k] - log_evidence_[best]) / temperature);
  double acc = 0;
  e.interval_low = scales_.front(), e.interval_high = scales_.back();
  bool low_set = false;
  for (int k = 0; k < n; ++k) {
    acc += w[k] / total;
    if (!low_set && acc >= 0.16) e.interval_low = scales_[k], low_set = true;
    if (acc >= 0.84) {
      e.interval_high = scales_[k];
      break;
    }
  }
  // The interval is on the grid; it always holds the refined estimate.
  e.interval_low = std::min(e.interval_low, e.scale);
  e.interval_high = std::max(e.interval_high, e.scale);
  double runner_up = -1e300;
  for (int k = 0; k < n; ++k)
    if (std::abs(k - best) > 1) runner_up = std::max(runner_up, log_evidence_[k]);
  e.resolved =
      best > 0 && best + 1 < n && log_evidence_[best] - runner_up >= options_.min_margin_nats;
  return e;
}

}  // namespace floc::core
