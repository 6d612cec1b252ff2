// Histogram filter. Motion kernels are Gaussians integrated over each cell
// (or heading bin), so a shift of any size and any sigma, even below one
// cell, conserves mass and moves it by the exact sub-cell amount; this is
// what F3Loc's fixed 7x7 / 7-tap kernels (motions <= 0.3 m / 30 deg) lack.
#include "core/filter.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <functional>
#include <numeric>
#include <opencv2/imgproc.hpp>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "core/parallel.h"
#include "core/simd.h"

namespace floc::core {
namespace {

constexpr int kTile = 1024;

// Antiderivative of the standard normal CDF: Psi(z) = z Phi(z) + phi(z).
double Psi(double z) {
  return z * 0.5 * std::erfc(-z / std::sqrt(2.0)) + std::exp(-0.5 * z * z) / std::sqrt(2.0 * kPi);
}

// Transition weights for a histogram axis: a source cell's mass, uniform over
// the cell, is shifted by 'shift' cells and blurred by a Gaussian, then
// integrated over each destination cell:
//   k_j = sigma [Psi((j + 1 - s) / sigma) - 2 Psi((j - s) / sigma) + Psi((j - 1 - s) / sigma)].
// For sigma -> 0 this is linear interpolation (the hat function), so even a
// 1 cm step moves the expected position by 1 cm. The box already adds 1/12
// cell^2 of variance, so the Gaussian gets sigma^2 - 1/12 (floored) and the
// total spread matches the motion noise whenever that exceeds quantisation.
struct Kernel {
  int first = 0;
  std::vector<float> w;
};

Kernel MakeKernel(double shift, double sigma) {
  Kernel k;
  sigma = std::sqrt(std::max(sigma * sigma - 1.0 / 12.0, 1e-8));
  const int radius = static_cast<int>(std::ceil(4.0 * sigma)) + 2;
  const int centre = static_cast<int>(std::lround(shift));
  k.first = centre - radius;
  double sum = 0;
  std::vector<double> w(2 * radius + 1);
  for (int j = 0; j <= 2 * radius; ++j) {
    const double x = k.first + j - shift;
    w[j] =
        std::max(0.0, sigma * (Psi((x + 1) / sigma) - 2 * Psi(x / sigma) + Psi((x - 1) / sigma)));
    sum += w[j];
  }
  // Drop negligible tails so the convolutions stay short.
  int lo = 0, hi = 2 * radius;
  while (lo < hi && w[lo] < 1e-7 * sum) ++lo;
  while (hi > lo && w[hi] < 1e-7 * sum) --hi;
  k.first += lo;
  for (int j = lo; j <= hi; ++j) k.w.push_back(static_cast<float>(w[j] / sum));
  return k;
}

// dst[i] += w * src[i] over n elements.
FLOC_HOT_CLONES void Axpy(float w, const float* __restrict src, float* __restrict dst, int n) {
  for (int i = 0; i < n; ++i) dst[i] += w * src[i];
}

FLOC_HOT_CLONES double Sum(const float* __restrict v, int64_t n) {
  // Blocked float sums, combined in double: accurate and vectorisable.
  double total = 0;
  for (int64_t b = 0; b < n; b += 4096) {
    const int64_t e = std::min(n, b + 4096);
    float s = 0;
    for (int64_t i = b; i < e; ++i) s += v[i];
    total += s;
  }
  return total;
}

FLOC_HOT_CLONES void Scale(float* __restrict v, int64_t n, float s) {
  for (int64_t i = 0; i < n; ++i) v[i] *= s;
}

// v[i] = v[i] * keep + (free[i] ? add : 0).
FLOC_HOT_CLONES void ScaleAddMasked(float* __restrict v, const uint8_t* __restrict free, int64_t n,
                                    float keep, float add) {
  for (int64_t i = 0; i < n; ++i) v[i] = v[i] * keep + (free[i] ? add : 0.0f);
}

// v[i] = free[i] ? v[i] : 0; returns the sum.
FLOC_HOT_CLONES double MaskAndSum(float* __restrict v, const uint8_t* __restrict free, int64_t n) {
  double total = 0;
  for (int64_t b = 0; b < n; b += 4096) {
    const int64_t e = std::min(n, b + 4096);
    float s = 0;
    for (int64_t i = b; i < e; ++i) {
      v[i] = free[i] ? v[i] : 0.0f;
      s += v[i];
    }
    total += s;
  }
  return total;
}

// bel[i] *= exp(lik[i] - max); returns the sums before and after.
FLOC_HOT_CLONES void MultiplyExpSums(float* __restrict bel, const float* __restrict lik,
                                     float max_lik, int64_t n, double* before, double* after) {
  double sb = 0, sa = 0;
  for (int64_t b = 0; b < n; b += 4096) {
    const int64_t e = std::min(n, b + 4096);
    float fb = 0, fa = 0;
    for (int64_t i = b; i < e; ++i) {
      fb += bel[i];
      bel[i] *= FastExp(lik[i] - max_lik);
      fa += bel[i];
    }
    sb += fb;
    sa += fa;
  }
  *before = sb;
  *after = sa;
}

// Per-slice statistics gathered in one pass (see Estimate).
struct SliceStats {
  double mass = 0, sum_x = 0, sum_y = 0, entropy = 0;
  float max_value = -1;
  int64_t max_index = 0;
};

// One row: marginal[x] += p[x]; returns sum p, sum p * xc, -sum p log p and
// the max (as int bits: p >= 0 orders like its bit pattern, which lets the
// compiler vectorise the max without fast-math).
FLOC_HOT_CLONES void RowStats(const float* __restrict p, float* __restrict marginal,
                              const float* __restrict xc, int n, float* mass, float* sum_x,
                              float* entropy, int32_t* max_bits) {
  float m = 0, sx = 0, ent = 0;
  int32_t mb = 0;
  for (int i = 0; i < n; ++i) {
    const float v = p[i];
    marginal[i] += v;
    m += v;
    sx += v * xc[i];
    ent -= v > 1e-30f ? v * FastLog(v) : 0.0f;
    const int32_t b = std::bit_cast<int32_t>(v);
    mb = b > mb ? b : mb;
  }
  *mass = m;
  *sum_x = sx;
  *entropy = ent;
  *max_bits = mb;
}

}  // namespace

const char* TrackStatusName(TrackStatus status) {
  switch (status) {
    case TrackStatus::kConverging:
      return "converging";
    case TrackStatus::kAmbiguous:
      return "ambiguous";
    case TrackStatus::kTracking:
      return "tracking";
    case TrackStatus::kLost:
      return "lost";
  }
  return "unknown";
}

absl::Status MotionNoise::Validate() const {
  for (auto [v, name] : {std::pair{sigma_xy_m, "sigma_xy_m"},
                         {sigma_xy_per_m, "sigma_xy_per_m"},
                         {sigma_yaw_rad, "sigma_yaw_rad"},
                         {sigma_yaw_per_rad, "sigma_yaw_per_rad"},
                         {sigma_yaw_per_m, "sigma_yaw_per_m"}}) {
    if (!(v >= 0) || !std::isfinite(v) || v > 100) {
      return absl::InvalidArgumentError(
          absl::StrCat("MotionNoise.", name, " must be finite and in [0, 100]"));
    }
  }
  return absl::OkStatus();
}

absl::Status FilterOptions::Validate() const {
  if (auto s = motion.Validate(); !s.ok()) return s;
  if (!(uniform_floor >= 0 && uniform_floor < 0.5)) {
    return absl::InvalidArgumentError("FilterOptions.uniform_floor must be in [0, 0.5)");
  }
  if (!(tracking_radius_m > 0)) {
    return absl::InvalidArgumentError("FilterOptions.tracking_radius_m must be > 0");
  }
  if (!(tracking_mode_mass > 0 && tracking_mode_mass <= 1)) {
    return absl::InvalidArgumentError("FilterOptions.tracking_mode_mass must be in (0, 1]");
  }
  if (!(ambiguous_mode_mass > 0 && ambiguous_mode_mass <= 0.5)) {
    return absl::InvalidArgumentError("FilterOptions.ambiguous_mode_mass must be in (0, 0.5]");
  }
  if (!(mode_separation_m > 0)) {
    return absl::InvalidArgumentError("FilterOptions.mode_separation_m must be > 0");
  }
  if (max_modes < 1 || max_modes > 100) {
    return absl::InvalidArgumentError("FilterOptions.max_modes must be in [1, 100]");
  }
  if (!(lost_log_evidence < 0) || !std::isfinite(lost_log_evidence)) {
    return absl::InvalidArgumentError("FilterOptions.lost_log_evidence must be < 0");
  }
  if (lost_frames < 1) return absl::InvalidArgumentError("FilterOptions.lost_frames must be >= 1");
  return absl::OkStatus();
}

absl::StatusOr<std::unique_ptr<HistogramFilter>> HistogramFilter::Create(
    const RayTable& table, const FilterOptions& options, ThreadPool* pool) {
  if (auto s = options.Validate(); !s.ok()) return s;
  if (table.num_free_cells() == 0) return absl::InvalidArgumentError("ray table has no free cell");
  auto f = std::unique_ptr<HistogramFilter>(new HistogramFilter(table, options, pool));
  f->ResetUniform();
  return f;
}

HistogramFilter::HistogramFilter(const RayTable& table, const FilterOptions& options,
                                 ThreadPool* pool)
    : table_(table),
      options_(options),
      pool_(pool),
      width_(table.width()),
      height_(table.height()),
      num_headings_(table.num_headings()) {
  belief_.assign(static_cast<size_t>(table.num_cells()) * num_headings_, 0.0f);
  const auto& mask = table.free_mask();
  for (size_t i = 0; i < mask.size(); ++i) {
    if (mask[i]) free_cells_.push_back(static_cast<uint32_t>(i));
  }
}

size_t HistogramFilter::memory_bytes() const {
  return belief_.capacity() * sizeof(float) + free_cells_.capacity() * sizeof(uint32_t) +
         marginal_.capacity() * sizeof(float);
}

void HistogramFilter::ResetUniform() {
  std::fill(belief_.begin(), belief_.end(), 0.0f);
  const float p = static_cast<float>(1.0 / (double(free_cells_.size()) * num_headings_));
  const int64_t n = table_.num_cells();
  for (int o = 0; o < num_headings_; ++o) {
    float* slice = belief_.data() + static_cast<size_t>(o) * n;
    for (uint32_t c : free_cells_) slice[c] = p;
  }
  bad_evidence_frames_ = 0;
  last_update_bad_ = false;
  has_last_pose_ = false;
  steps_ = 0;
  status_ = TrackStatus::kConverging;
}

void HistogramFilter::ResetToPose(const Pose2& map_pose, double sigma_m, double sigma_rad) {
  sigma_m = std::max(sigma_m, 0.25 * table_.cell_size());
  sigma_rad = std::max(sigma_rad, 0.25 * table_.heading_step());
  std::fill(belief_.begin(), belief_.end(), 0.0f);
  const int64_t n = table_.num_cells();
  std::vector<double> heading_w(num_headings_);
  for (int o = 0; o < num_headings_; ++o) {
    const double d = WrapAngle(o * table_.heading_step() - map_pose.yaw);
    heading_w[o] = std::exp(-0.5 * d * d / (sigma_rad * sigma_rad));
  }
  double total = 0;
  for (uint32_t c : free_cells_) {
    const Eigen::Vector2d p = table_.CellCentre(c % width_, c / width_);
    const double d2 = (p - map_pose.translation()).squaredNorm();
    if (d2 > 9.0 * sigma_m * sigma_m) continue;
    const double wp = std::exp(-0.5 * d2 / (sigma_m * sigma_m));
    for (int o = 0; o < num_headings_; ++o) {
      const float v = static_cast<float>(wp * heading_w[o]);
      belief_[static_cast<size_t>(o) * n + c] = v;
      total += v;
    }
  }
  if (!(total > 0)) {
    ResetUniform();
    return;
  }
  Normalize();
  ApplyFloor();
  bad_evidence_frames_ = 0;
  steps_ = 0;
  status_ = TrackStatus::kConverging;
}

double HistogramFilter::Normalize() {
  const int64_t n = table_.num_cells();
  std::vector<double> sums(num_headings_);
  ParallelFor(pool_, num_headings_, 1, [&](int64_t b, int64_t e) {
    for (int64_t o = b; o < e; ++o) sums[o] = Sum(belief_.data() + o * n, n);
  });
  const double total = std::accumulate(sums.begin(), sums.end(), 0.0);
  if (!(total > 0) || !std::isfinite(total)) return total;
  const float s = static_cast<float>(1.0 / total);
  ParallelFor(pool_, num_headings_, 1, [&](int64_t b, int64_t e) {
    for (int64_t o = b; o < e; ++o) Scale(belief_.data() + o * n, n, s);
  });
  return total;
}

void HistogramFilter::ApplyFloor() { ScaleAndFloor(1.0); }

void HistogramFilter::ScaleAndFloor(double scale) {
  const int64_t n = table_.num_cells();
  const double floor = options_.uniform_floor;
  const float keep = static_cast<float>(scale * (1.0 - floor));
  const float add = static_cast<float>(floor / (double(free_cells_.size()) * num_headings_));
  const uint8_t* free = table_.free_mask().data();
  ParallelFor(pool_, num_headings_, 1, [&](int64_t b, int64_t e) {
    for (int64_t o = b; o < e; ++o) ScaleAddMasked(belief_.data() + o * n, free, n, keep, add);
  });
}

double HistogramFilter::TranslateSlices(const Pose2& motion, double sigma_m) {
  const int64_t n = table_.num_cells();
  std::vector<double> slice_mass(num_headings_, 0.0);
  const double cell = table_.cell_size();
  const double sigma_cells = sigma_m / cell;
  const uint8_t* free = table_.free_mask().data();
  ParallelFor(pool_, num_headings_, 1, [&](int64_t b, int64_t e) {
    std::vector<float> tmp(static_cast<size_t>(n));
    for (int64_t o = b; o < e; ++o) {
      const double yaw = o * table_.heading_step();
      const double sx = (std::cos(yaw) * motion.x - std::sin(yaw) * motion.y) / cell;
      const double sy = (std::sin(yaw) * motion.x + std::cos(yaw) * motion.y) / cell;
      const Kernel kx = MakeKernel(sx, sigma_cells);
      const Kernel ky = MakeKernel(sy, sigma_cells);
      float* slice = belief_.data() + o * n;
      // Along x: tmp[y][x] = sum_j kx[j] slice[y][x - shift_j].
      std::fill(tmp.begin(), tmp.end(), 0.0f);
      for (int y = 0; y < height_; ++y) {
        const float* src = slice + static_cast<int64_t>(y) * width_;
        float* dst = tmp.data() + static_cast<int64_t>(y) * width_;
        for (size_t j = 0; j < kx.w.size(); ++j) {
          const int shift = kx.first + static_cast<int>(j);
          const int x0 = std::max(0, shift), x1 = std::min(width_, width_ + shift);
          if (x1 > x0) Axpy(kx.w[j], src + x0 - shift, dst + x0, x1 - x0);
        }
      }
      // Along y: slice[y][x] = sum_j ky[j] tmp[y - shift_j][x].
      std::fill(slice, slice + n, 0.0f);
      for (size_t j = 0; j < ky.w.size(); ++j) {
        const int shift = ky.first + static_cast<int>(j);
        const int y0 = std::max(0, shift), y1 = std::min(height_, height_ + shift);
        for (int y = y0; y < y1; ++y) {
          Axpy(ky.w[j], tmp.data() + static_cast<int64_t>(y - shift) * width_,
               slice + static_cast<int64_t>(y) * width_, width_);
        }
      }
      // Mass that moved into walls or unknown space is impossible.
      slice_mass[o] = MaskAndSum(slice, free, n);
    }
  });
  return std::accumulate(slice_mass.begin(), slice_mass.end(), 0.0);
}

void HistogramFilter::ShiftHeadings(double shift_bins, double sigma_bins) {
  const Kernel k = MakeKernel(shift_bins, sigma_bins);
  // Fold the kernel onto the circle of bins.
  std::vector<float> w(num_headings_, 0.0f);
  for (size_t j = 0; j < k.w.size(); ++j) {
    const int bin =
        ((k.first + static_cast<int>(j)) % num_headings_ + num_headings_) % num_headings_;
    w[bin] += k.w[j];
  }
  if (w[0] == 1.0f) return;  // identity
  const int64_t n = table_.num_cells();
  const int64_t num_tiles = (n + kTile - 1) / kTile;
  ParallelFor(pool_, num_tiles, 4, [&](int64_t tb, int64_t te) {
    std::vector<float> old(static_cast<size_t>(num_headings_) * kTile);
    for (int64_t t = tb; t < te; ++t) {
      const int64_t c0 = t * kTile;
      const int len = static_cast<int>(std::min<int64_t>(kTile, n - c0));
      for (int o = 0; o < num_headings_; ++o) {
        std::copy_n(belief_.data() + o * n + c0, len, old.data() + static_cast<size_t>(o) * kTile);
      }
      for (int o = 0; o < num_headings_; ++o) {
        float* dst = belief_.data() + o * n + c0;
        std::fill(dst, dst + len, 0.0f);
        for (int s = 0; s < num_headings_; ++s) {
          if (w[s] == 0.0f) continue;
          const int from = ((o - s) % num_headings_ + num_headings_) % num_headings_;
          Axpy(w[s], old.data() + static_cast<size_t>(from) * kTile, dst, len);
        }
      }
    }
  });
}

absl::Status HistogramFilter::ValidateMotion(const Pose2& m) {
  if (!m.IsFinite()) return absl::InvalidArgumentError("relative motion must be finite");
  if (std::hypot(m.x, m.y) > kMaxStepM) {
    return absl::InvalidArgumentError(
        absl::StrCat("relative motion of more than ", kMaxStepM, " m in one step"));
  }
  return absl::OkStatus();
}

absl::Status HistogramFilter::Predict(const Pose2& m) {
  if (absl::Status s = ValidateMotion(m); !s.ok()) return s;
  const MotionNoise& noise = options_.motion;
  const double dist = std::hypot(m.x, m.y);
  const double turn = std::abs(WrapAngle(m.yaw));
  // A heading bin is step wide, so a move of 'dist' lands anywhere on an arc
  // of dist * step: add that spread (uniform, variance (dist * step)^2 / 12).
  const double sigma_xy = std::hypot(noise.sigma_xy_m + noise.sigma_xy_per_m * dist,
                                     dist * table_.heading_step() / std::sqrt(12.0));
  const double sigma_yaw =
      noise.sigma_yaw_rad + noise.sigma_yaw_per_rad * turn + noise.sigma_yaw_per_m * dist;
  const double total = TranslateSlices(m, sigma_xy);
  if (!(total > 1e-30) || !std::isfinite(total)) {
    // Every hypothesis walked into a wall: the odometry contradicts the map.
    ResetUniform();
    relocalized_ = true;
    return absl::OkStatus();
  }
  // The heading shift conserves mass; Update renormalises (the belief need
  // not sum to 1 between Predict and Update, which saves a pass).
  ShiftHeadings(WrapAngle(m.yaw) / table_.heading_step(), sigma_yaw / table_.heading_step());
  return absl::OkStatus();
}

std::pair<double, double> HistogramFilter::ApplyLikelihood(const LikelihoodVolume& lik) {
  const int64_t n = table_.num_cells();
  std::vector<double> before(num_headings_), after(num_headings_);
  ParallelFor(pool_, num_headings_, 1, [&](int64_t b, int64_t e) {
    for (int64_t o = b; o < e; ++o) {
      MultiplyExpSums(belief_.data() + o * n, lik.log_likelihood.data() + o * n,
                      lik.max_log_likelihood, n, &before[o], &after[o]);
    }
  });
  return {std::accumulate(before.begin(), before.end(), 0.0),
          std::accumulate(after.begin(), after.end(), 0.0)};
}

absl::Status HistogramFilter::Update(const LikelihoodVolume& lik) {
  if (lik.width != width_ || lik.height != height_ || lik.num_headings != num_headings_ ||
      lik.log_likelihood.size() != belief_.size()) {
    return absl::InvalidArgumentError("likelihood volume does not match the filter's grid");
  }
  if (!std::isfinite(lik.max_log_likelihood)) {
    return absl::InvalidArgumentError("likelihood volume has no finite value");
  }
  relocalized_ = false;
  const auto [mass_before, mass_after] = ApplyLikelihood(lik);
  FinishUpdate(mass_before, mass_after, 0.0, [&] {
    ApplyLikelihood(lik);
    Normalize();
  });
  last_log_marginal_ = last_log_evidence_ + lik.max_log_likelihood;
  return absl::OkStatus();
}

absl::Status HistogramFilter::UpdateWithRays(const Rays& rays, const LikelihoodOptions& options) {
  // The fused pass multiplies the belief in place, so everything that can
  // reject the observation is checked first: a rejected update must leave the
  // filter exactly as it was (no copy of the belief is kept to restore it).
  if (auto s = options.Validate(); !s.ok()) return s;
  if (auto s = rays.Validate(); !s.ok()) return s;
  relocalized_ = false;
  auto stats = MultiplyByLikelihood(table_, rays, options, &belief_, pool_);
  if (!stats.ok()) return stats.status();
  if (!std::isfinite(stats->max_log_likelihood)) {
    // Unreachable with validated inputs: every free cell's cost is finite and
    // Create() refuses a table without free cells.
    // The belief was already multiplied, so start over instead of keeping a
    // zeroed belief.
    ResetUniform();
    return absl::InternalError("observation has no finite likelihood anywhere; belief reset");
  }
  // mass_after used exp(log L - bound); relative to the max it is larger by
  // exp(bound - max).
  FinishUpdate(stats->mass_before, stats->mass_after, stats->log_bound - stats->max_log_likelihood,
               [&] {
                 (void)MultiplyByLikelihood(table_, rays, options, &belief_, pool_);
                 Normalize();
               });
  last_log_marginal_ = last_log_evidence_ + stats->max_log_likelihood;
  return absl::OkStatus();
}

void HistogramFilter::FinishUpdate(double mass_before, double mass_after, double log_scale,
                                   const std::function<void()>& reapply) {
  // Evidence: sum_x bel(x) L(x) / max L, with bel normalised.
  const double evidence = mass_before > 0 ? mass_after / mass_before : 0.0;
  last_log_evidence_ = evidence > 0 ? std::log(evidence) + log_scale : -1e30;
  const bool bad =
      status_ == TrackStatus::kTracking && last_log_evidence_ < options_.lost_log_evidence;
  // A jump of the MAP counts as relocalization if this update or the streak
  // just before it was bad (the floor's mass can take a few frames to win).
  last_update_bad_ = bad || bad_evidence_frames_ > 0;
  bad_evidence_frames_ = bad ? bad_evidence_frames_ + 1 : 0;
  const bool lost = bad_evidence_frames_ >= options_.lost_frames;
  if (!(mass_after > 0) || !std::isfinite(mass_after) || (lost && options_.relocalize_when_lost)) {
    // Global relocalization: start over from this observation alone.
    ResetUniform();
    reapply();
    ApplyFloor();
    relocalized_ = true;
  } else {
    ScaleAndFloor(1.0 / mass_after);
  }
  ++steps_;
  if (lost) {
    status_ = TrackStatus::kLost;
    bad_evidence_frames_ = 0;
  }
}

PoseEstimate HistogramFilter::Estimate() const {
  PoseEstimate est;
  const int64_t n = table_.num_cells();
  const double cell = table_.cell_size();
  const double step = table_.heading_step();
  marginal_.assign(static_cast<size_t>(n), 0.0f);

  // One pass over the volume: position marginal, heading marginal, entropy,
  // first moments per heading and the joint argmax (first maximum in
  // (heading, row, column) order).
  std::vector<float> xc(width_);
  for (int x = 0; x < width_; ++x) xc[x] = static_cast<float>((x + 0.5) * cell);
  std::vector<SliceStats> stats(num_headings_);
  for (int o = 0; o < num_headings_; ++o) {
    const float* slice = belief_.data() + static_cast<size_t>(o) * n;
    SliceStats& st = stats[o];
    int32_t best_bits = -1;
    int best_row = 0;
    for (int y = 0; y < height_; ++y) {
      float m, sx, ent;
      int32_t mb;
      RowStats(slice + static_cast<size_t>(y) * width_,
               marginal_.data() + static_cast<size_t>(y) * width_, xc.data(), width_, &m, &sx, &ent,
               &mb);
      st.mass += m;
      st.sum_x += sx;
      st.sum_y += m * (y + 0.5) * cell;
      st.entropy += ent;
      if (mb > best_bits) best_bits = mb, best_row = y;
    }
    const float* row = slice + static_cast<size_t>(best_row) * width_;
    const int col = static_cast<int>(std::max_element(row, row + width_) - row);
    st.max_value = row[col];
    st.max_index = static_cast<int64_t>(best_row) * width_ + col;
  }
  std::vector<double> heading_mass(num_headings_, 0.0);
  double entropy = 0;
  float best = -1.0f;
  int64_t best_index = 0;
  for (int o = 0; o < num_headings_; ++o) {
    heading_mass[o] = stats[o].mass;
    entropy += stats[o].entropy;
    if (stats[o].max_value > best) {
      best = stats[o].max_value;
      best_index = static_cast<int64_t>(o) * n + stats[o].max_index;
    }
  }
  est.entropy_nats = entropy;
  const int bo = static_cast<int>(best_index / n);
  const int64_t bc = best_index % n;
  const int bx = static_cast<int>(bc % width_), by = static_cast<int>(bc / width_);
  est.argmax_pose = {(bx + 0.5) * cell, (by + 0.5) * cell, WrapAngle(bo * step)};

  // Sub-cell estimate: the posterior mean over a window of +-2 cells and
  // +-2 heading bins around the MAP (a circular mean for heading). Unlike a
  // peak fit this averages out the cell-to-cell jitter of a flat posterior
  // (corridors), and for a sharp one it is the centroid of the peak.
  {
    constexpr int kR = 2;
    double sw = 0, sx = 0, sy = 0, sc = 0, ss = 0;
    for (int dy = -kR; dy <= kR; ++dy) {
      for (int dx = -kR; dx <= kR; ++dx) {
        const int x = bx + dx, y = by + dy;
        if (x < 0 || y < 0 || x >= width_ || y >= height_) continue;
        for (int d = -kR; d <= kR; ++d) {
          const int o = ((bo + d) % num_headings_ + num_headings_) % num_headings_;
          const double p =
              belief_[static_cast<size_t>(o) * n + static_cast<size_t>(y) * width_ + x];
          sw += p;
          sx += p * (x + 0.5) * cell;
          sy += p * (y + 0.5) * cell;
          sc += p * std::cos((bo + d) * step);
          ss += p * std::sin((bo + d) * step);
        }
      }
    }
    est.pose = sw > 0 ? Pose2{sx / sw, sy / sw, std::atan2(ss, sc)} : est.argmax_pose;
  }

  // Covariance (whole posterior, about the estimate), with the spread of a
  // uniform cell / bin added so a point mass is not reported as exact.
  double sxx = 0, syy = 0, sxy = 0;
  std::vector<double> dist_hist;
  const double hist_step = 0.01;  // metres per radius bin
  const double diag = std::hypot(width_ * cell, height_ * cell);
  dist_hist.assign(static_cast<size_t>(diag / hist_step) + 2, 0.0);
  // The 68% radius of a uniform square cell of side c about its centre is
  // 0.465 c; each cell's distance is smeared to sqrt(d^2 + (0.465 c)^2).
  const double cell_term = 0.216 * cell * cell;
  for (int64_t c = 0; c < n; ++c) {
    const float p = marginal_[c];
    if (p <= 0) continue;
    const double dx = ((c % width_) + 0.5) * cell - est.pose.x;
    const double dy = ((c / width_) + 0.5) * cell - est.pose.y;
    sxx += p * dx * dx;
    syy += p * dy * dy;
    sxy += p * dx * dy;
    const double r = std::sqrt(dx * dx + dy * dy + cell_term);
    dist_hist[std::min(dist_hist.size() - 1, static_cast<size_t>(r / hist_step))] += p;
  }
  double syaw = 0, sxyaw = 0, syyaw = 0;
  for (int o = 0; o < num_headings_; ++o) {
    const double d = WrapAngle(o * step - est.pose.yaw);
    syaw += heading_mass[o] * d * d;
  }
  // Cross terms x-yaw, y-yaw from the per-heading first moments.
  for (int o = 0; o < num_headings_; ++o) {
    const double d = WrapAngle(o * step - est.pose.yaw);
    sxyaw += (stats[o].sum_x - stats[o].mass * est.pose.x) * d;
    syyaw += (stats[o].sum_y - stats[o].mass * est.pose.y) * d;
  }
  est.covariance << sxx + cell * cell / 12, sxy, sxyaw, sxy, syy + cell * cell / 12, syyaw, sxyaw,
      syyaw, syaw + step * step / 12;

  double cum = 0;
  for (size_t i = 0; i < dist_hist.size(); ++i) {
    cum += dist_hist[i];
    if (cum >= 0.68) {
      est.horizontal_radius_68_m = (i + 1) * hist_step;
      break;
    }
  }
  // Heading accuracy: smallest a with 68% of the heading mass (each bin
  // spread uniformly over its width) within +-a of the estimate.
  auto mass_within = [&](double a) {
    double m = 0;
    for (int o = 0; o < num_headings_; ++o) {
      const double d = WrapAngle(o * step - est.pose.yaw);
      const double overlap = std::min(a, d + 0.5 * step) - std::max(-a, d - 0.5 * step);
      m += heading_mass[o] * std::clamp(overlap / step, 0.0, 1.0);
    }
    return m;
  };
  double lo = 0, hi = kPi;
  for (int it = 0; it < 40; ++it) {
    const double mid = 0.5 * (lo + hi);
    (mass_within(mid) >= 0.68 ? hi : lo) = mid;
  }
  est.heading_accuracy_68_rad = hi;

  // Modes: window sums of the position marginal over a square of side
  // mode_separation_m, then greedy non-maximum suppression.
  const int r = std::max(1, static_cast<int>(std::lround(0.5 * options_.mode_separation_m / cell)));
  cv::Mat marg(height_, width_, CV_32F, marginal_.data());
  cv::Mat window;
  cv::boxFilter(marg, window, CV_32F, cv::Size(2 * r + 1, 2 * r + 1), cv::Point(-1, -1),
                /*normalize=*/false, cv::BORDER_CONSTANT);
  std::vector<std::pair<float, uint32_t>> candidates;
  const float* wv = window.ptr<float>();
  for (uint32_t c : free_cells_) {
    if (wv[c] >= 0.5 * options_.ambiguous_mode_mass) candidates.emplace_back(wv[c], c);
  }
  std::sort(candidates.begin(), candidates.end(), [](auto& a, auto& b) {
    return a.first > b.first || (a.first == b.first && a.second < b.second);
  });
  const double sep2 = options_.mode_separation_m * options_.mode_separation_m;
  auto add_mode = [&](uint32_t c, double mass) {
    const int cx = c % width_, cy = c / width_;
    // Position: mass-weighted mean in the window; heading: best bin there.
    double sw = 0, mx = 0, my = 0;
    for (int y = std::max(0, cy - r); y <= std::min(height_ - 1, cy + r); ++y) {
      for (int x = std::max(0, cx - r); x <= std::min(width_ - 1, cx + r); ++x) {
        const float p = marginal_[static_cast<size_t>(y) * width_ + x];
        sw += p;
        mx += p * (x + 0.5) * cell;
        my += p * (y + 0.5) * cell;
      }
    }
    int best_o = 0;
    float best_v = -1;
    for (int o = 0; o < num_headings_; ++o) {
      const float v = belief_[static_cast<size_t>(o) * n + c];
      if (v > best_v) best_v = v, best_o = o;
    }
    PoseMode mode;
    mode.pose = sw > 0 ? Pose2{mx / sw, my / sw, WrapAngle(best_o * step)}
                       : Pose2{(cx + 0.5) * cell, (cy + 0.5) * cell, WrapAngle(best_o * step)};
    mode.mass = mass;
    est.modes.push_back(mode);
  };
  // The MAP's own neighbourhood is always the first mode.
  add_mode(static_cast<uint32_t>(bc), wv[bc]);
  est.modes.front().pose = est.pose;
  for (const auto& [mass, c] : candidates) {
    if (static_cast<int>(est.modes.size()) >= options_.max_modes) break;
    const Eigen::Vector2d p = table_.CellCentre(c % width_, c / width_);
    bool far = true;
    for (const PoseMode& m : est.modes) {
      if ((p - m.pose.translation()).squaredNorm() < sep2) far = false;
    }
    if (far) add_mode(c, mass);
  }
  std::stable_sort(est.modes.begin() + 1, est.modes.end(),
                   [](const PoseMode& a, const PoseMode& b) { return a.mass > b.mass; });

  int strong = 0;
  for (const PoseMode& m : est.modes) strong += m.mass >= options_.ambiguous_mode_mass;
  const bool jumped =
      last_update_bad_ && status_ == TrackStatus::kTracking && has_last_pose_ &&
      (est.pose.translation() - last_pose_.translation()).norm() > options_.mode_separation_m;
  if (jumped) est.relocalized = true;
  if (status_ == TrackStatus::kLost || jumped) {
    est.status = TrackStatus::kLost;
  } else if (est.horizontal_radius_68_m <= options_.tracking_radius_m &&
             est.modes.front().mass >= options_.tracking_mode_mass) {
    est.status = TrackStatus::kTracking;
  } else if (strong >= 2) {
    est.status = TrackStatus::kAmbiguous;
  } else {
    est.status = TrackStatus::kConverging;
  }
  // After reporting kLost once, the lost rule starts afresh.
  status_ = est.status == TrackStatus::kLost ? TrackStatus::kConverging : est.status;
  est.log_evidence = last_log_evidence_;
  est.relocalized = est.relocalized || relocalized_;
  est.steps = steps_;
  has_last_pose_ = true;
  last_pose_ = est.pose;
  return est;
}

}  // namespace floc::core
