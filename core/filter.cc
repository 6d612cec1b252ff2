// Histogram filter. Motion kernels are Gaussians integrated over each cell
// (or heading bin), so a shift of any size and any sigma, even below one
// cell, conserves mass and moves it by the exact sub-cell amount; this is
// what F3Loc's fixed 7x7 / 7-tap kernels (motions <= 0.3 m / 30 deg) lack.
// The estimate (pose summary, modes, status) is in filter_estimate.cc.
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
#include "core/wall_crossing.h"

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

}  // namespace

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

absl::Status WallCrossingOptions::Validate() const {
  if (!(crossing_probability >= 0 && crossing_probability <= 1)) {
    return absl::InvalidArgumentError(
        "FilterOptions.wall_crossing.crossing_probability must be in [0, 1]");
  }
  if (!(max_wall_m > 0 && max_wall_m <= 2)) {
    return absl::InvalidArgumentError("FilterOptions.wall_crossing.max_wall_m must be in (0, 2]");
  }
  return absl::OkStatus();
}

absl::Status FilterOptions::Validate() const {
  if (auto s = motion.Validate(); !s.ok()) return s;
  if (auto s = wall_crossing.Validate(); !s.ok()) return s;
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
  return window.Validate();
}

absl::Status FilterWindowOptions::Validate() const {
  if (!(max_area_fraction > 0 && max_area_fraction <= 1)) {
    return absl::InvalidArgumentError("FilterOptions.window.max_area_fraction must be in (0, 1]");
  }
  if (!(dropped_mass > 0 && dropped_mass <= 0.01)) {
    return absl::InvalidArgumentError("FilterOptions.window.dropped_mass must be in (0, 0.01]");
  }
  if (reexamine_every < 1 || reexamine_every > 1000) {
    return absl::InvalidArgumentError("FilterOptions.window.reexamine_every must be in [1, 1000]");
  }
  if (reexamine_max_cells != 0 && reexamine_max_cells < 1024) {
    return absl::InvalidArgumentError(
        "FilterOptions.window.reexamine_max_cells must be 0 (no cap) or >= 1024");
  }
  if (!(background_multiple == 0 || (background_multiple >= 1 && background_multiple <= 1000))) {
    return absl::InvalidArgumentError(
        "FilterOptions.window.background_multiple must be 0 or in [1, 1000]");
  }
  if (!(escape_mass > 0 && escape_mass < 1)) {
    return absl::InvalidArgumentError("FilterOptions.window.escape_mass must be in (0, 1)");
  }
  if (!(suspicious_log_evidence < 0) || !std::isfinite(suspicious_log_evidence)) {
    return absl::InvalidArgumentError("FilterOptions.window.suspicious_log_evidence must be < 0");
  }
  if (max_belief_bytes != 0 && max_belief_bytes < 65536) {
    return absl::InvalidArgumentError(
        "FilterOptions.window.max_belief_bytes must be 0 (no limit) or >= 65536");
  }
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
      num_headings_(table.num_headings()),
      track_(TrackStatusRules{options.tracking_radius_m, options.tracking_mode_mass,
                              options.ambiguous_mode_mass, options.mode_separation_m,
                              options.lost_log_evidence, options.lost_frames}) {
  fine_.width = table.width();
  fine_.height = table.height();
  fine_.cell_size = table.cell_size();
  fine_.free = table.free_mask().data();
  fine_.num_free = table.num_free_cells();
  fine_.moments = MomentsOf(fine_, fine_.all(), nullptr);
  coarse_.factor = 1;
  const int64_t limit = options.window.max_belief_bytes;
  auto bytes = [&](int f) {
    const int64_t w = (fine_.width + f - 1) / f, h = (fine_.height + f - 1) / f;
    return w * h * num_headings_ * int64_t{sizeof(float)};
  };
  if (options.window.enabled && limit > 0 && bytes(1) > limit) {
    int f = 2;
    while (bytes(f) > limit && f < 255) ++f;
    MakeBlocks(f);
  }
  int64_t stride = options.window.reexamine_every;
  if (options.window.reexamine_max_cells > 0) {
    const int64_t cells = fine_.cells();
    stride = std::max(stride, (cells + options.window.reexamine_max_cells - 1) /
                                  options.window.reexamine_max_cells);
  }
  reexamine_stride_ = static_cast<int>(std::clamp<int64_t>(stride, 1, std::max(1, fine_.height)));
}

void HistogramFilter::MakeBlocks(int f) {
  Grid& g = coarse_;
  g.factor = f;
  g.width = (fine_.width + f - 1) / f;
  g.height = (fine_.height + f - 1) / f;
  g.cell_size = fine_.cell_size * f;
  g.free_cells.assign(static_cast<size_t>(g.cells()), 0);
  for (int y = 0; y < fine_.height; ++y) {
    const uint8_t* row = fine_.free + static_cast<size_t>(y) * fine_.width;
    uint16_t* counts = g.free_cells.data() + static_cast<size_t>(y / f) * g.width;
    for (int x = 0; x < fine_.width; ++x) counts[x / f] += row[x] != 0;
  }
  g.own_free.resize(g.free_cells.size());
  for (size_t i = 0; i < g.free_cells.size(); ++i) g.own_free[i] = g.free_cells[i] > 0;
  g.free = g.own_free.data();
  g.num_free = std::count(g.own_free.begin(), g.own_free.end(), 1);
  g.moments = MomentsOf(g, g.all(), nullptr);
}

size_t HistogramFilter::memory_bytes() const {
  return belief_.capacity() * sizeof(float) + box_free_.capacity() +
         marginal_.capacity() * sizeof(float) + coarse_.own_free.capacity() +
         coarse_.free_cells.capacity() * sizeof(uint16_t);
}

bool HistogramFilter::BoxFits(const CellBox& box) const {
  const int64_t limit = options_.window.max_belief_bytes;
  return box.cells() <= options_.window.max_area_fraction * double(fine_.cells()) &&
         (limit == 0 || box.cells() * num_headings_ * int64_t{sizeof(float)} <= limit);
}

HistogramFilter::FreeMoments HistogramFilter::MomentsOf(const Grid& g, const CellBox& box,
                                                        std::vector<uint8_t>* mask) {
  FreeMoments m;
  if (mask != nullptr) mask->assign(static_cast<size_t>(box.cells()), 0);
  const double cell = g.cell_size;
  for (int y = 0; y < box.height; ++y) {
    const uint8_t* row = g.free + static_cast<size_t>(box.y0 + y) * g.width + box.x0;
    const double cy = (box.y0 + y + 0.5) * cell;
    double n = 0, sx = 0, sxx = 0;
    for (int x = 0; x < box.width; ++x) {
      if (!row[x]) continue;
      const double cx = (box.x0 + x + 0.5) * cell;
      n += 1, sx += cx, sxx += cx * cx;
    }
    if (mask != nullptr) {
      std::copy_n(row, box.width, mask->data() + static_cast<size_t>(y) * box.width);
    }
    m.n += n, m.sx += sx, m.sxx += sxx;
    m.sy += n * cy, m.syy += n * cy * cy, m.sxy += sx * cy;
  }
  return m;
}

void HistogramFilter::SetBox(CellBox nb) {
  const int x1 = std::min(grid_->width, nb.x0 + nb.width);
  const int y1 = std::min(grid_->height, nb.y0 + nb.height);
  nb.x0 = std::max(0, nb.x0), nb.y0 = std::max(0, nb.y0);
  nb.width = x1 - nb.x0, nb.height = y1 - nb.y0;
  if (nb == box_ || nb.empty()) return;
  const CellBox old = box_;
  std::vector<uint8_t> nfree;
  const FreeMoments nm = MomentsOf(*grid_, nb, &nfree);
  const int64_t on = old.cells(), nn = nb.cells();
  std::vector<float> next(static_cast<size_t>(nn) * num_headings_);
  std::vector<double> total(num_headings_), kept(num_headings_);
  const float bg = static_cast<float>(background_);
  ParallelFor(pool_, num_headings_, 1, [&](int64_t b, int64_t e) {
    for (int64_t o = b; o < e; ++o) {
      const float* src = belief_.data() + o * on;
      float* dst = next.data() + o * nn;
      total[o] = Sum(src, on);
      double k = 0;
      // Overlap of the old box with each new row, in new-box columns.
      const int ox0 = std::max(nb.x0, old.x0) - nb.x0;
      const int ox1 = std::min(nb.x0 + nb.width, old.x0 + old.width) - nb.x0;
      for (int y = 0; y < nb.height; ++y) {
        const int gy = nb.y0 + y;
        float* row = dst + static_cast<int64_t>(y) * nb.width;
        const uint8_t* fr = nfree.data() + static_cast<int64_t>(y) * nb.width;
        for (int x = 0; x < nb.width; ++x) row[x] = fr[x] ? bg : 0.0f;
        if (gy < old.y0 || gy >= old.y0 + old.height || ox1 <= ox0) continue;
        const float* from =
            src + static_cast<int64_t>(gy - old.y0) * old.width + (nb.x0 + ox0 - old.x0);
        std::copy_n(from, ox1 - ox0, row + ox0);
        k += Sum(from, ox1 - ox0);
      }
      kept[o] = k;
    }
  });
  // Cells entering took the background; the mass of cells leaving (at most
  // dropped_mass, see Rebox) is discarded rather than spread over the map,
  // where it would act as a larger uniform floor; the rest is renormalised.
  double before = outside_mass(), after = 0;
  for (int o = 0; o < num_headings_; ++o) before += total[o], after += kept[o];
  box_ = nb;
  belief_.swap(next);
  box_free_.swap(nfree);
  box_moments_ = nm;
  if (free_outside() == 0) background_ = 0;
  after += outside_mass();
  if (after > 0 && after < before) {
    const float s = static_cast<float>(before / after);
    Scale(belief_.data(), static_cast<int64_t>(belief_.size()), s);
    background_ *= before / after;
  }
}

void HistogramFilter::Rebox(const BoxLikelihood& spread) {
  // While updates are bad (a kidnap or a lost track being confirmed) the
  // whole map stays in play, as the lost-track rule needs it.
  if (!options_.window.enabled || track_.in_bad_streak()) return;
  // After the window had to give way, stay dense a while: a belief that
  // keeps escaping would otherwise pay for the switch twice per frame.
  if (dense_hold_ > 0) {
    --dense_hold_;
    return;
  }
  const int64_t n = box_.cells();
  // Per cell, the mass over headings and its binary exponent.
  std::vector<float> mass(static_cast<size_t>(n), 0.0f);
  ParallelFor(pool_, box_.height, 16, [&](int64_t yb, int64_t ye) {
    for (int o = 0; o < num_headings_; ++o) {
      const float* slice = belief_.data() + static_cast<size_t>(o) * n;
      Axpy(1.0f, slice + yb * box_.width, mass.data() + yb * box_.width,
           static_cast<int>((ye - yb) * box_.width));
    }
  });
  auto exponent = [](float m) {
    return static_cast<int>((std::bit_cast<uint32_t>(m) >> 23) & 0xff);
  };
  // Drop whole exponent bins, least likely first, while the dropped mass
  // stays within budget: cells in bins below 'keep_from' leave the box.
  std::vector<double> bin_mass(256, 0.0);
  for (int64_t i = 0; i < n; ++i) {
    if (mass[i] > 0) bin_mass[exponent(mass[i])] += mass[i];
  }
  // From blocks, a window is taken as soon as it would hold all but
  // escape_mass, the mass at which a window gives way to the whole map (and
  // the window's re-examination keeps watching the rest); a window itself
  // only sheds the floor's dropped_mass, so that it matches the dense filter.
  const double droppable = blocks() ? options_.window.escape_mass : options_.window.dropped_mass;
  int keep_from = 0;
  double dropped = 0;
  while (keep_from < 255 && dropped + bin_mass[keep_from] <= droppable) {
    dropped += bin_mass[keep_from++];
  }
  if (!blocks() && options_.window.background_multiple > 0 && grid_->num_free > 0) {
    // Also every bin whose cells are all within the multiple of the floor's
    // level: bin e holds masses in [2^(e-127), 2^(e-126)).
    const double level = options_.window.background_multiple * options_.uniform_floor /
                         static_cast<double>(grid_->num_free);
    while (keep_from < 255 && std::ldexp(1.0, keep_from - 126) <= level) ++keep_from;
  }
  int x0 = box_.width, x1 = -1, y0 = box_.height, y1 = -1;
  for (int y = 0; y < box_.height; ++y) {
    const float* row = mass.data() + static_cast<size_t>(y) * box_.width;
    int first = 0, last = box_.width - 1;
    while (first < box_.width && !(row[first] > 0 && exponent(row[first]) >= keep_from)) ++first;
    if (first == box_.width) continue;
    while (!(row[last] > 0 && exponent(row[last]) >= keep_from)) --last;
    x0 = std::min(x0, first), x1 = std::max(x1, last);
    y0 = std::min(y0, y), y1 = std::max(y1, y);
  }
  if (x1 < 0) {  // no mass anywhere in the box
    if (!blocks()) GoWide();
    return;
  }
  const CellBox tight{box_.x0 + x0 - 1, box_.y0 + y0 - 1, x1 - x0 + 3, y1 - y0 + 3};
  if (blocks()) {
    // The blocks' table cells, clipped to the grid (which keeps the box
    // aligned to blocks: the last ones end at the grid's edge).
    const int f = coarse_.factor;
    const int bx0 = std::max(0, tight.x0) * f, by0 = std::max(0, tight.y0) * f;
    const CellBox cells{bx0, by0, std::min(fine_.width, (tight.x0 + tight.width) * f) - bx0,
                        std::min(fine_.height, (tight.y0 + tight.height) * f) - by0};
    if (!cells.empty() && BoxFits(cells)) ToFine(cells, spread);
    return;
  }
  if (BoxFits(tight)) {
    SetBox(tight);
  } else {
    GoWide();
  }
}

void HistogramFilter::GoWide() {
  if (coarse_.factor > 1) {
    if (!blocks()) ToBlocks();
  } else {
    SetBox(fine_.all());
  }
}

void HistogramFilter::ToBlocks() {
  const int f = coarse_.factor, cw = coarse_.width;
  const int64_t n = box_.cells(), cn = coarse_.cells();
  std::vector<float> next(static_cast<size_t>(cn) * num_headings_, 0.0f);
  // The background's share of each block: its free cells outside the box.
  std::vector<float> outside(static_cast<size_t>(cn));
  for (int64_t b = 0; b < cn; ++b) outside[b] = coarse_.free_cells[b];
  for (int y = 0; y < box_.height; ++y) {
    const uint8_t* fr = box_free_.data() + static_cast<size_t>(y) * box_.width;
    float* row = outside.data() + static_cast<size_t>((box_.y0 + y) / f) * cw;
    for (int x = 0; x < box_.width; ++x) row[(box_.x0 + x) / f] -= fr[x] != 0;
  }
  const float bg = free_outside() > 0 ? static_cast<float>(background_) : 0.0f;
  ParallelFor(pool_, num_headings_, 1, [&](int64_t b, int64_t e) {
    for (int64_t o = b; o < e; ++o) {
      float* dst = next.data() + o * cn;
      for (int64_t c = 0; c < cn; ++c) dst[c] = bg * outside[c];
      const float* src = belief_.data() + o * n;
      for (int y = 0; y < box_.height; ++y) {
        float* row = dst + static_cast<size_t>((box_.y0 + y) / f) * cw;
        const float* from = src + static_cast<size_t>(y) * box_.width;
        for (int x = 0; x < box_.width; ++x) row[(box_.x0 + x) / f] += from[x];
      }
    }
  });
  grid_ = &coarse_;
  box_ = coarse_.all();
  box_moments_ = MomentsOf(*grid_, box_, &box_free_);
  background_ = 0;
  belief_.swap(next);
}

void HistogramFilter::ToFine(const CellBox& box, const BoxLikelihood& spread) {
  const int f = coarse_.factor, cw = coarse_.width;
  const int64_t n = box.cells(), cn = coarse_.cells();
  grid_ = &fine_;
  std::vector<uint8_t> nfree;
  const FreeMoments nm = MomentsOf(fine_, box, &nfree);
  // Each block's mass spread evenly over its free cells ...
  std::vector<float> next(static_cast<size_t>(n) * num_headings_, 0.0f);
  ParallelFor(pool_, num_headings_, 1, [&](int64_t b, int64_t e) {
    for (int64_t o = b; o < e; ++o) {
      const float* src = belief_.data() + o * cn;
      float* dst = next.data() + o * n;
      for (int y = 0; y < box.height; ++y) {
        const size_t brow = static_cast<size_t>((box.y0 + y) / f) * cw;
        for (int x = 0; x < box.width; ++x) {
          const size_t i = static_cast<size_t>(y) * box.width + x, bi = brow + (box.x0 + x) / f;
          if (nfree[i]) dst[i] = src[bi] / coarse_.free_cells[bi];
        }
      }
    }
  });
  if (spread) {
    // ... then by this frame's likelihood relative to the block's best cell,
    // which is what scored the block: the block's value was prior x max L, a
    // cell's is now prior / n x L (the exact posterior, for a prior even
    // over the block). next *= E, then each block's cells are divided by
    // their largest E (= largest next / the block's even share, which the
    // block belief still gives).
    spread(box, next.data());
    const int bw = (box.width + f - 1) / f + 1, bh = (box.height + f - 1) / f + 1;
    const int bx0 = box.x0 / f, by0 = box.y0 / f;
    ParallelFor(pool_, num_headings_, 1, [&](int64_t b, int64_t e) {
      std::vector<float> best(static_cast<size_t>(bw) * bh);
      for (int64_t o = b; o < e; ++o) {
        std::fill(best.begin(), best.end(), 0.0f);
        const float* src = belief_.data() + o * cn;
        float* v = next.data() + o * n;
        auto block = [&](int y, int x) {
          return static_cast<size_t>((box.y0 + y) / f - by0) * bw + (box.x0 + x) / f - bx0;
        };
        for (int y = 0; y < box.height; ++y) {
          const size_t brow = static_cast<size_t>((box.y0 + y) / f) * cw;
          for (int x = 0; x < box.width; ++x) {
            const size_t i = static_cast<size_t>(y) * box.width + x, bi = brow + (box.x0 + x) / f;
            if (!nfree[i]) continue;
            const float even = src[bi] / coarse_.free_cells[bi];
            if (even > 0) best[block(y, x)] = std::max(best[block(y, x)], v[i] / even);
          }
        }
        for (int y = 0; y < box.height; ++y) {
          for (int x = 0; x < box.width; ++x) {
            const size_t i = static_cast<size_t>(y) * box.width + x;
            const float m = best[block(y, x)];
            v[i] = m > 0 ? v[i] / m : 0.0f;
          }
        }
      }
    });
  }
  box_ = box;
  box_free_.swap(nfree);
  box_moments_ = nm;
  background_ = 0;  // the floor's level returns with the next update
  belief_.swap(next);
  belief_.shrink_to_fit();
  Normalize();
}

std::vector<float> HistogramFilter::DenseBelief() const {
  const int64_t n = fine_.cells(), bn = box_.cells();
  std::vector<float> out(static_cast<size_t>(n) * num_headings_, 0.0f);
  const uint8_t* free = fine_.free;
  if (blocks()) {
    // Each block's mass, even over its free cells.
    for (int o = 0; o < num_headings_; ++o) {
      for (int64_t c = 0; c < n; ++c) {
        if (!free[c]) continue;
        const size_t b = BlockOf(c);
        out[static_cast<size_t>(o) * n + c] =
            belief_[static_cast<size_t>(o) * bn + b] / coarse_.free_cells[b];
      }
    }
    return out;
  }
  const float bg = static_cast<float>(background_);
  for (int o = 0; o < num_headings_; ++o) {
    float* slice = out.data() + static_cast<size_t>(o) * n;
    if (bg > 0) {
      for (int64_t c = 0; c < n; ++c) slice[c] = free[c] ? bg : 0.0f;
    }
    for (int y = 0; y < box_.height; ++y) {
      std::copy_n(belief_.data() + o * bn + static_cast<int64_t>(y) * box_.width, box_.width,
                  slice + static_cast<int64_t>(box_.y0 + y) * fine_.width + box_.x0);
    }
  }
  return out;
}

std::vector<float> HistogramFilter::CellMaxima() const {
  const int64_t n = fine_.cells(), bn = box_.cells();
  std::vector<float> out(static_cast<size_t>(n), 0.0f);
  const uint8_t* free = fine_.free;
  if (blocks()) {
    std::vector<float> block_max(static_cast<size_t>(bn), 0.0f);
    for (int o = 0; o < num_headings_; ++o) {
      for (int64_t b = 0; b < bn; ++b) {
        block_max[b] = std::max(block_max[b], belief_[static_cast<size_t>(o) * bn + b]);
      }
    }
    for (int64_t c = 0; c < n; ++c) {
      if (free[c]) out[c] = block_max[BlockOf(c)] / coarse_.free_cells[BlockOf(c)];
    }
    return out;
  }
  const float bg = static_cast<float>(background_);
  if (bg > 0) {
    for (int64_t c = 0; c < n; ++c) out[c] = free[c] ? bg : 0.0f;
  }
  for (int o = 0; o < num_headings_; ++o) {
    for (int y = 0; y < box_.height; ++y) {
      const float* src = belief_.data() + o * bn + static_cast<int64_t>(y) * box_.width;
      float* dst = out.data() + static_cast<int64_t>(box_.y0 + y) * fine_.width + box_.x0;
      for (int x = 0; x < box_.width; ++x) dst[x] = o == 0 ? src[x] : std::max(dst[x], src[x]);
    }
  }
  return out;
}

void HistogramFilter::ResetUniform() {
  // On a large map the whole-map search runs on blocks.
  const Grid* g = coarse_.factor > 1 ? &coarse_ : &fine_;
  if (grid_ != g || !(box_ == g->all()) || box_free_.empty()) {
    grid_ = g;
    box_ = g->all();
    box_moments_ = MomentsOf(*grid_, box_, &box_free_);
  }
  background_ = 0;
  // Uniform over the table's free poses: a block holds its cells' share.
  const double p = 1.0 / (double(fine_.num_free) * num_headings_);
  const int64_t n = g->cells();
  belief_.assign(static_cast<size_t>(n) * num_headings_, 0.0f);
  belief_.shrink_to_fit();
  for (int o = 0; o < num_headings_; ++o) {
    float* slice = belief_.data() + static_cast<size_t>(o) * n;
    for (int64_t c = 0; c < n; ++c) {
      slice[c] = !box_free_[c] ? 0.0f
                 : blocks()    ? static_cast<float>(p * coarse_.free_cells[c])
                               : static_cast<float>(p);
    }
  }
  track_.Reset();
  steps_ = 0;
}

void HistogramFilter::ResetToPose(const Pose2& map_pose, double sigma_m, double sigma_rad) {
  sigma_m = std::max(sigma_m, 0.25 * table_.cell_size());
  sigma_rad = std::max(sigma_rad, 0.25 * table_.heading_step());
  // The cells within 3 sigma, as a window when that is small enough, else
  // the whole map (on blocks for a large one).
  const double cell = table_.cell_size();
  const double r = 3.0 * sigma_m;
  grid_ = coarse_.factor > 1 ? &coarse_ : &fine_;
  CellBox nb = grid_->all();
  if (options_.window.enabled) {
    const int x0 = std::max(0, static_cast<int>(std::floor((map_pose.x - r) / cell)) - 1);
    const int y0 = std::max(0, static_cast<int>(std::floor((map_pose.y - r) / cell)) - 1);
    const int x1 = std::min(fine_.width, static_cast<int>(std::ceil((map_pose.x + r) / cell)) + 1);
    const int y1 = std::min(fine_.height, static_cast<int>(std::ceil((map_pose.y + r) / cell)) + 1);
    const CellBox disc{x0, y0, x1 - x0, y1 - y0};
    if (!disc.empty() && BoxFits(disc)) {
      grid_ = &fine_;
      nb = disc;
    }
  }
  box_ = nb;
  box_moments_ = MomentsOf(*grid_, box_, &box_free_);
  background_ = 0;
  const int64_t n = box_.cells();
  belief_.assign(static_cast<size_t>(n) * num_headings_, 0.0f);
  belief_.shrink_to_fit();
  std::vector<double> heading_w(num_headings_);
  for (int o = 0; o < num_headings_; ++o) {
    const double d = WrapAngle(o * table_.heading_step() - map_pose.yaw);
    heading_w[o] = std::exp(-0.5 * d * d / (sigma_rad * sigma_rad));
  }
  double total = 0;
  for (int64_t i = 0; i < n; ++i) {
    if (!box_free_[i]) continue;
    const Eigen::Vector2d p = grid_->CellCentre(box_.x0 + static_cast<int>(i % box_.width),
                                                box_.y0 + static_cast<int>(i / box_.width));
    const double d2 = (p - map_pose.translation()).squaredNorm();
    if (d2 > r * r) continue;
    const double wp = std::exp(-0.5 * d2 / (sigma_m * sigma_m));
    for (int o = 0; o < num_headings_; ++o) {
      const float v = static_cast<float>(wp * heading_w[o]);
      belief_[static_cast<size_t>(o) * n + i] = v;
      total += v;
    }
  }
  if (!(total > 0)) {
    ResetUniform();
    return;
  }
  Normalize();
  ApplyFloor();
  track_.Reset();
  steps_ = 0;
}

double HistogramFilter::Normalize() {
  const int64_t n = box_.cells();
  std::vector<double> sums(num_headings_);
  ParallelFor(pool_, num_headings_, 1, [&](int64_t b, int64_t e) {
    for (int64_t o = b; o < e; ++o) sums[o] = Sum(belief_.data() + o * n, n);
  });
  const double total = std::accumulate(sums.begin(), sums.end(), 0.0) + outside_mass();
  if (!(total > 0) || !std::isfinite(total)) return total;
  const float s = static_cast<float>(1.0 / total);
  ParallelFor(pool_, num_headings_, 1, [&](int64_t b, int64_t e) {
    for (int64_t o = b; o < e; ++o) Scale(belief_.data() + o * n, n, s);
  });
  background_ /= total;
  return total;
}

void HistogramFilter::ApplyFloor() { ScaleAndFloor(1.0, 1.0); }

void HistogramFilter::ScaleAndFloor(double scale, double outside_factor) {
  const int64_t n = box_.cells();
  const double floor = options_.uniform_floor;
  const float keep = static_cast<float>(scale * (1.0 - floor));
  // (On blocks the floor is even over blocks, not cells: a regulariser.)
  const double add = floor / (double(grid_->num_free) * num_headings_);
  const uint8_t* free = box_free_.data();
  ParallelFor(pool_, num_headings_, 1, [&](int64_t b, int64_t e) {
    for (int64_t o = b; o < e; ++o) {
      ScaleAddMasked(belief_.data() + o * n, free, n, keep, static_cast<float>(add));
    }
  });
  background_ = free_outside() > 0 ? background_ * outside_factor * keep + add : 0.0;
}

double HistogramFilter::TranslateSlices(const Pose2& motion, double sigma_m) {
  const int bw = box_.width, bh = box_.height;
  const int64_t n = box_.cells();
  std::vector<double> slice_mass(num_headings_, 0.0);
  const double cell = grid_->cell_size;
  const double sigma_cells = sigma_m / cell;
  const uint8_t* free = box_free_.data();
  const WallCrossingOptions& crossing = options_.wall_crossing;
  const double max_wall_cells = crossing.max_wall_m / cell;
  const std::vector<int32_t> crossing_sources =
      crossing.crossing_probability > 0 ? WallCrossingSources(free, bw, bh, max_wall_cells)
                                        : std::vector<int32_t>{};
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
      for (int y = 0; y < bh; ++y) {
        const float* src = slice + static_cast<int64_t>(y) * bw;
        float* dst = tmp.data() + static_cast<int64_t>(y) * bw;
        for (size_t j = 0; j < kx.w.size(); ++j) {
          const int shift = kx.first + static_cast<int>(j);
          const int x0 = std::max(0, shift), x1 = std::min(bw, bw + shift);
          if (x1 > x0) Axpy(kx.w[j], src + x0 - shift, dst + x0, x1 - x0);
        }
      }
      // Along y: slice[y][x] = sum_j ky[j] tmp[y - shift_j][x].
      std::fill(slice, slice + n, 0.0f);
      for (size_t j = 0; j < ky.w.size(); ++j) {
        const int shift = ky.first + static_cast<int>(j);
        const int y0 = std::max(0, shift), y1 = std::min(bh, bh + shift);
        for (int y = y0; y < y1; ++y) {
          Axpy(ky.w[j], tmp.data() + static_cast<int64_t>(y - shift) * bw,
               slice + static_cast<int64_t>(y) * bw, bw);
        }
      }
      if (crossing.crossing_probability > 0) {
        CarryThroughWalls(slice, free, bw, bh, crossing_sources, sx, sy,
                          static_cast<float>(crossing.crossing_probability), max_wall_cells);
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
  const int64_t n = box_.cells();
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
  if (windowed()) {
    // Room for the mass to move into: the step plus the kernel's reach.
    const int margin =
        static_cast<int>(std::ceil((dist + 4.0 * sigma_xy) / table_.cell_size())) + 3;
    CellBox grown{box_.x0 - margin, box_.y0 - margin, box_.width + 2 * margin,
                  box_.height + 2 * margin};
    if (BoxFits(grown)) {
      SetBox(grown);
    } else {
      GoWide();
    }
  }
  const double total = TranslateSlices(m, sigma_xy) + outside_mass();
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
  const int64_t n = fine_.cells();
  std::vector<double> before(num_headings_), after(num_headings_);
  ParallelFor(pool_, num_headings_, 1, [&](int64_t b, int64_t e) {
    std::vector<float> best;
    for (int64_t o = b; o < e; ++o) {
      const float* l = lik.log_likelihood.data() + o * n;
      if (!blocks()) {
        MultiplyExpSums(belief_.data() + o * n, l, lik.max_log_likelihood, n, &before[o],
                        &after[o]);
        continue;
      }
      // Blocks: scored by their best cell, as MultiplyByPooledLikelihood.
      const int64_t bn = coarse_.cells();
      best.assign(static_cast<size_t>(bn), -std::numeric_limits<float>::infinity());
      for (int64_t c = 0; c < n; ++c) {
        if (fine_.free[c]) best[BlockOf(c)] = std::max(best[BlockOf(c)], l[c]);
      }
      MultiplyExpSums(belief_.data() + o * bn, best.data(), lik.max_log_likelihood, bn, &before[o],
                      &after[o]);
    }
  });
  return {std::accumulate(before.begin(), before.end(), 0.0),
          std::accumulate(after.begin(), after.end(), 0.0)};
}

absl::Status HistogramFilter::Update(const LikelihoodVolume& lik) {
  if (lik.width != fine_.width || lik.height != fine_.height || lik.num_headings != num_headings_ ||
      lik.log_likelihood.size() != static_cast<size_t>(fine_.cells()) * num_headings_) {
    return absl::InvalidArgumentError("likelihood volume does not match the filter's grid");
  }
  if (!std::isfinite(lik.max_log_likelihood)) {
    return absl::InvalidArgumentError("likelihood volume has no finite value");
  }
  relocalized_ = false;
  UpdateWithVolume(lik);
  Rebox([&](const CellBox& box, float* v) {
    const int64_t n = box.cells();
    for (int o = 0; o < num_headings_; ++o) {
      for (int y = 0; y < box.height; ++y) {
        const float* l = lik.log_likelihood.data() + static_cast<size_t>(o) * fine_.cells() +
                         static_cast<size_t>(box.y0 + y) * fine_.width + box.x0;
        float* dst = v + o * n + static_cast<int64_t>(y) * box.width;
        for (int x = 0; x < box.width; ++x) {
          dst[x] *= std::isfinite(l[x]) ? std::exp(l[x] - lik.max_log_likelihood) : 0.0f;
        }
      }
    }
  });
  return absl::OkStatus();
}

void HistogramFilter::UpdateWithVolume(const LikelihoodVolume& lik) {
  // A volume covers the whole map anyway: update densely.
  GoWide();
  const auto [mass_before, mass_after] = ApplyLikelihood(lik);
  FinishUpdate(mass_before, mass_after, 0.0, 1.0, [&] {
    ApplyLikelihood(lik);
    Normalize();
  });
  last_log_marginal_ = last_log_evidence_ + lik.max_log_likelihood;
}

absl::Status HistogramFilter::UpdateWithRays(const Rays& rays, const LikelihoodOptions& options) {
  // The fused pass multiplies the belief in place, so everything that can
  // reject the observation is checked first: a rejected update must leave the
  // filter exactly as it was (no copy of the belief is kept to restore it).
  if (auto s = options.Validate(); !s.ok()) return s;
  if (auto s = rays.Validate(); !s.ok()) return s;
  relocalized_ = false;
  absl::Status status = windowed() ? UpdateWindowed(rays, options) : UpdateDense(rays, options);
  if (status.ok()) Rebox(RaysInBox(rays, options));
  return status;
}

absl::StatusOr<FusedUpdateStats> HistogramFilter::MultiplyWide(const Rays& rays,
                                                               const LikelihoodOptions& options,
                                                               std::optional<double> log_bound) {
  if (!blocks()) {
    return MultiplyByLikelihood(table_, rays, options, box_, belief_.data(), pool_, log_bound);
  }
  if (!log_bound.has_value() && !CostIsBounded(options, table_.options().max_range_m)) {
    // An unbounded cost could underflow everywhere relative to its bound: a
    // first read-only pass finds the map's best log L to work relative to.
    auto summary = SummarizeLikelihood(table_, rays, options, table_.grid(), CellBox{}, pool_);
    if (!summary.ok()) return summary.status();
    if (std::isfinite(summary->max_log_likelihood)) log_bound = summary->max_log_likelihood;
  }
  return MultiplyByPooledLikelihood(table_, coarse_.factor, rays, options, belief_.data(), pool_,
                                    log_bound);
}

HistogramFilter::BoxLikelihood HistogramFilter::RaysInBox(const Rays& rays,
                                                          const LikelihoodOptions& options) const {
  return [this, &rays, &options](const CellBox& box, float* v) {
    const std::vector<float> even(v, v + box.cells() * num_headings_);
    auto stats = MultiplyByLikelihood(table_, rays, options, box, v, pool_);
    if (stats.ok() && std::isfinite(stats->max_log_likelihood) &&
        stats->max_log_likelihood < stats->log_bound - 60.0) {
      // Underflow risk (an unbounded cost): again relative to the box's best.
      std::copy(even.begin(), even.end(), v);
      stats = MultiplyByLikelihood(table_, rays, options, box, v, pool_, stats->max_log_likelihood);
    }
    if (!stats.ok()) std::copy(even.begin(), even.end(), v);  // (validated already)
  };
}

absl::Status HistogramFilter::UpdateDense(const Rays& rays, const LikelihoodOptions& options) {
  if (!blocks() && !CostIsBounded(options, table_.options().max_range_m)) {
    // The fused pass could underflow everywhere (exp of the cost relative to
    // a bound of 0): take the volume's true maximum instead.
    LikelihoodVolume volume;
    if (auto s = ComputeLikelihood(table_, rays, options, &volume, pool_); !s.ok()) return s;
    if (!std::isfinite(volume.max_log_likelihood)) {
      return absl::InternalError("observation has no finite likelihood anywhere");
    }
    UpdateWithVolume(volume);
    return absl::OkStatus();
  }
  auto stats = MultiplyWide(rays, options);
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
               1.0, [&] { ReapplyToUniform(rays, options); });
  last_log_marginal_ = last_log_evidence_ + stats->max_log_likelihood;
  return absl::OkStatus();
}

void HistogramFilter::ReapplyToUniform(const Rays& rays, const LikelihoodOptions& options) {
  // After ResetUniform the belief is dense: an unbounded cost needs the
  // volume's true maximum there, as in UpdateDense.
  if (blocks() || CostIsBounded(options, table_.options().max_range_m)) {
    (void)MultiplyWide(rays, options);
  } else {
    LikelihoodVolume volume;
    if (ComputeLikelihood(table_, rays, options, &volume, pool_).ok() &&
        std::isfinite(volume.max_log_likelihood)) {
      ApplyLikelihood(volume);
    }
  }
  Normalize();
}

absl::Status HistogramFilter::UpdateWindowed(const Rays& rays, const LikelihoodOptions& options) {
  auto reapply = [&] { ReapplyToUniform(rays, options); };
  // The window first, on a copy (the window is small), so that the predicted
  // belief is still there if the whole map has to be updated after all.
  std::vector<float> trial = belief_;
  auto stats = MultiplyByLikelihood(table_, rays, options, box_, trial.data(), pool_);
  if (!stats.ok()) return stats.status();
  if (std::isfinite(stats->max_log_likelihood) &&
      stats->max_log_likelihood < stats->log_bound - 60.0) {
    // An unbounded cost left even the window's best far below the bound,
    // where exp() underflows: multiply again relative to that best.
    trial = belief_;
    stats = MultiplyByLikelihood(table_, rays, options, box_, trial.data(), pool_,
                                 stats->max_log_likelihood);
    if (!stats.ok()) return stats.status();
  }
  const double mass_before = stats->mass_before + outside_mass();
  const double outside_poses = double(free_outside()) * num_headings_;
  double max_log = stats->max_log_likelihood;
  double mass_after = stats->mass_after;
  double outside_sum = 0;  // sum of exp(log L - bound) over the outside poses
  auto log_evidence = [&] {
    return mass_after > 0 && mass_before > 0 && std::isfinite(max_log)
               ? std::log(mass_after / mass_before) + stats->log_bound - max_log
               : -1e30;
  };
  // Re-examine every reexamine_every-th row of the map outside the window
  // (interleaved, a different phase each update, so every place is near an
  // examined row at once and examined itself within reexamine_every
  // updates), or the whole map when the window explains the observation
  // poorly (a kidnapped or drifting camera). One heading sample: this pass
  // only has to notice evidence elsewhere, and it runs on every frame.
  const bool whole = log_evidence() < options_.window.suspicious_log_evidence;
  const int step = whole ? 1 : reexamine_stride_;
  const int phase = whole ? 0 : next_strip_ % step;
  next_strip_ = (next_strip_ + 1) % reexamine_stride_;
  {
    ++reexaminations_;
    LikelihoodOptions coarse = options;
    coarse.heading_samples = 1;
    auto summary = SummarizeLikelihood(table_, rays, coarse, table_.grid(), box_, pool_, step,
                                       phase, stats->log_bound);
    if (!summary.ok()) return summary.status();
    max_log = std::max(max_log, summary->max_log_likelihood);
    const double outside_after = background_ * summary->outside_sum;
    mass_after += outside_after;
    const bool bad = track_.armed() && log_evidence() < options_.lost_log_evidence;
    if (!(mass_after > 0) || outside_after > options_.window.escape_mass * mass_after || bad) {
      // The map outside the window matters now: update the whole of it.
      GoWide();
      dense_hold_ = options_.window.reexamine_every;
      return UpdateDense(rays, options);
    }
    if (whole) {
      outside_sum = summary->outside_sum;
    } else {
      mass_after -= outside_after;  // a subset of rows says nothing of the rest
    }
  }
  // Outside, the observation is taken at its mean likelihood when the whole
  // map was re-examined, else to explain nothing (the background returns to the
  // floor; the next re-examination checks). (mass_after = 0, nothing
  // anywhere explaining the observation, went dense above.)
  belief_.swap(trial);
  if (!std::isfinite(max_log)) max_log = stats->log_bound;
  FinishUpdate(mass_before, mass_after, stats->log_bound - max_log,
               outside_poses > 0 ? outside_sum / outside_poses : 0.0, reapply);
  last_log_marginal_ = last_log_evidence_ + max_log;
  return absl::OkStatus();
}

void HistogramFilter::FinishUpdate(double mass_before, double mass_after, double log_scale,
                                   double outside_factor, const std::function<void()>& reapply) {
  // Evidence: sum_x bel(x) L(x) / max L, with bel normalised.
  const double evidence = mass_before > 0 ? mass_after / mass_before : 0.0;
  last_log_evidence_ = evidence > 0 ? std::log(evidence) + log_scale : -1e30;
  const bool lost = track_.OnUpdate(last_log_evidence_);
  if (!(mass_after > 0) || !std::isfinite(mass_after) || (lost && options_.relocalize_when_lost)) {
    // Global relocalization: start over from this observation alone.
    ResetUniform();
    reapply();
    ApplyFloor();
    relocalized_ = true;
  } else {
    ScaleAndFloor(1.0 / mass_after, outside_factor);
  }
  ++steps_;
  if (lost) track_.MarkLost();
}

}  // namespace floc::core
