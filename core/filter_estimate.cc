// HistogramFilter's estimate: the pose summary of its belief (mean over the
// strongest mode's neighbourhood, spread, modes) and the status machine's
// decision. Split from filter.cc, which holds the rest of the class.
// Frames and units: map frame (metres, x right, y up), yaw radians CCW from +x.
#include <algorithm>
#include <bit>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "core/filter.h"
#include "core/simd.h"

namespace floc::core {
namespace {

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

PoseEstimate HistogramFilter::Estimate() {
  PoseEstimate est = Summarize();
  int strong = 0;
  for (const PoseMode& m : est.modes) strong += m.mass >= options_.ambiguous_mode_mass;
  const TrackStatusMachine::Decision d =
      track_.Decide({est.pose, est.horizontal_radius_68_m,
                     est.modes.empty() ? 0.0 : est.modes.front().mass, strong});
  est.status = d.status;
  est.relocalized = est.relocalized || d.jumped;
  return est;
}

// Per-heading statistics gathered in one pass (SummarizeSlices); the
// background's share is included.
struct HistogramFilter::SliceStats {
  double mass = 0, sum_x = 0, sum_y = 0, entropy = 0;
  float max_value = -1;
  int64_t max_index = 0;  // in the box
};

std::vector<HistogramFilter::SliceStats> HistogramFilter::SummarizeSlices() const {
  const int bw = box_.width, bh = box_.height;
  const int64_t n = box_.cells();
  const double cell = grid_->cell_size;
  marginal_.assign(static_cast<size_t>(n), 0.0f);
  // Every free pose outside the box holds 'bg'; 'out' are the moments of
  // those cells, so the background's share of every sum is exact.
  const double bg = free_outside() > 0 ? background_ : 0.0;
  const FreeMoments out = grid_->moments - box_moments_;
  std::vector<float> xc(bw);
  for (int x = 0; x < bw; ++x) xc[x] = static_cast<float>((box_.x0 + x + 0.5) * cell);
  std::vector<SliceStats> stats(num_headings_);
  for (int o = 0; o < num_headings_; ++o) {
    const float* slice = belief_.data() + static_cast<size_t>(o) * n;
    SliceStats& st = stats[o];
    int32_t best_bits = -1;
    int best_row = 0;
    for (int y = 0; y < bh; ++y) {
      float m, sx, ent;
      int32_t mb;
      RowStats(slice + static_cast<size_t>(y) * bw, marginal_.data() + static_cast<size_t>(y) * bw,
               xc.data(), bw, &m, &sx, &ent, &mb);
      st.mass += m;
      st.sum_x += sx;
      st.sum_y += m * (box_.y0 + y + 0.5) * cell;
      st.entropy += ent;
      if (mb > best_bits) best_bits = mb, best_row = y;
    }
    const float* row = slice + static_cast<size_t>(best_row) * bw;
    const int col = static_cast<int>(std::max_element(row, row + bw) - row);
    st.max_value = row[col];
    st.max_index = static_cast<int64_t>(best_row) * bw + col;
    if (bg > 0) {
      st.mass += bg * out.n;
      st.sum_x += bg * out.sx;
      st.sum_y += bg * out.sy;
      st.entropy -= bg * std::log(bg) * out.n;
    }
  }
  return stats;
}

Pose2 HistogramFilter::LocalMean(int lx, int ly, int bo) const {
  constexpr int kR = 2;
  const int bw = box_.width, bh = box_.height;
  const int64_t n = box_.cells();
  const double cell = grid_->cell_size;
  const double step = table_.heading_step();
  double sw = 0, sx = 0, sy = 0, sc = 0, ss = 0;
  for (int dy = -kR; dy <= kR; ++dy) {
    for (int dx = -kR; dx <= kR; ++dx) {
      const int x = lx + dx, y = ly + dy;
      if (x < 0 || y < 0 || x >= bw || y >= bh) continue;
      for (int d = -kR; d <= kR; ++d) {
        const int o = ((bo + d) % num_headings_ + num_headings_) % num_headings_;
        const double p = belief_[static_cast<size_t>(o) * n + static_cast<size_t>(y) * bw + x];
        sw += p;
        sx += p * (box_.x0 + x + 0.5) * cell;
        sy += p * (box_.y0 + y + 0.5) * cell;
        sc += p * std::cos((bo + d) * step);
        ss += p * std::sin((bo + d) * step);
      }
    }
  }
  const Pose2 cell_centre{(box_.x0 + lx + 0.5) * cell, (box_.y0 + ly + 0.5) * cell,
                          WrapAngle(bo * step)};
  return sw > 0 ? Pose2{sx / sw, sy / sw, std::atan2(ss, sc)} : cell_centre;
}

void HistogramFilter::Spread(const std::vector<SliceStats>& stats, PoseEstimate* est) const {
  const int bw = box_.width;
  const int64_t n = box_.cells();
  const double cell = grid_->cell_size;
  const double step = table_.heading_step();
  const double bg = free_outside() > 0 ? background_ : 0.0;
  const FreeMoments out = grid_->moments - box_moments_;
  const Pose2& pose = est->pose;
  // Covariance (whole posterior, about the estimate), with the spread of a
  // uniform cell / bin added so a point mass is not reported as exact.
  double sxx = 0, syy = 0, sxy = 0;
  const double hist_step = 0.01;  // metres per radius bin
  const double diag = std::hypot(grid_->width * cell, grid_->height * cell);
  std::vector<double> dist_hist(static_cast<size_t>(diag / hist_step) + 2, 0.0);
  // The 68% radius of a uniform square cell of side c about its centre is
  // 0.465 c; each cell's distance is smeared to sqrt(d^2 + (0.465 c)^2).
  const double cell_term = 0.216 * cell * cell;
  for (int64_t c = 0; c < n; ++c) {
    const float p = marginal_[c];
    if (p <= 0) continue;
    const double dx = (box_.x0 + (c % bw) + 0.5) * cell - pose.x;
    const double dy = (box_.y0 + (c / bw) + 0.5) * cell - pose.y;
    sxx += p * dx * dx;
    syy += p * dy * dy;
    sxy += p * dx * dy;
    const double r = std::sqrt(dx * dx + dy * dy + cell_term);
    dist_hist[std::min(dist_hist.size() - 1, static_cast<size_t>(r / hist_step))] += p;
  }
  if (bg > 0) {
    // Background: a position marginal of bg * O on each outside free cell.
    const double w = bg * num_headings_;
    const double px = pose.x, py = pose.y;
    sxx += w * (out.sxx - 2 * px * out.sx + out.n * px * px);
    syy += w * (out.syy - 2 * py * out.sy + out.n * py * py);
    sxy += w * (out.sxy - px * out.sy - py * out.sx + out.n * px * py);
    // Outside the box, hence beyond the 68% radius of a windowed belief.
    dist_hist.back() += w * out.n;
  }
  // Heading variance and the x-yaw, y-yaw cross terms from the per-heading
  // first moments.
  double syaw = 0, sxyaw = 0, syyaw = 0;
  for (int o = 0; o < num_headings_; ++o) {
    const double d = WrapAngle(o * step - pose.yaw);
    syaw += stats[o].mass * d * d;
    sxyaw += (stats[o].sum_x - stats[o].mass * pose.x) * d;
    syyaw += (stats[o].sum_y - stats[o].mass * pose.y) * d;
  }
  est->covariance << sxx + cell * cell / 12, sxy, sxyaw, sxy, syy + cell * cell / 12, syyaw, sxyaw,
      syyaw, syaw + step * step / 12;
  double cum = 0;
  for (size_t i = 0; i < dist_hist.size(); ++i) {
    cum += dist_hist[i];
    if (cum >= 0.68) {
      est->horizontal_radius_68_m = (i + 1) * hist_step;
      break;
    }
  }
  // Heading accuracy: smallest a with 68% of the heading mass (each bin
  // spread uniformly over its width) within +-a of the estimate.
  auto mass_within = [&](double a) {
    double m = 0;
    for (int o = 0; o < num_headings_; ++o) {
      const double d = WrapAngle(o * step - pose.yaw);
      const double overlap = std::min(a, d + 0.5 * step) - std::max(-a, d - 0.5 * step);
      m += stats[o].mass * std::clamp(overlap / step, 0.0, 1.0);
    }
    return m;
  };
  double lo = 0, hi = kPi;
  for (int it = 0; it < 40; ++it) {
    const double mid = 0.5 * (lo + hi);
    (mass_within(mid) >= 0.68 ? hi : lo) = mid;
  }
  est->heading_accuracy_68_rad = hi;
}

std::vector<PoseMode> HistogramFilter::Modes(int64_t map_cell, const Pose2& pose) const {
  const int bw = box_.width, bh = box_.height;
  const int64_t n = box_.cells();
  const double cell = grid_->cell_size;
  const double step = table_.heading_step();
  // Window sums of the position marginal over a square of side
  // mode_separation_m, then greedy non-maximum suppression. (The background
  // is far too thin to make a mode: its whole mass is about the floor's.)
  const int r = std::max(1, static_cast<int>(std::lround(0.5 * options_.mode_separation_m / cell)));
  cv::Mat marg(bh, bw, CV_32F, marginal_.data());
  cv::Mat window;
  cv::boxFilter(marg, window, CV_32F, cv::Size(2 * r + 1, 2 * r + 1), cv::Point(-1, -1),
                /*normalize=*/false, cv::BORDER_CONSTANT);
  std::vector<std::pair<float, uint32_t>> candidates;
  const float* wv = window.ptr<float>();
  for (int64_t c = 0; c < n; ++c) {
    if (box_free_[c] && wv[c] >= 0.5 * options_.ambiguous_mode_mass) {
      candidates.emplace_back(wv[c], static_cast<uint32_t>(c));
    }
  }
  std::sort(candidates.begin(), candidates.end(), [](auto& a, auto& b) {
    return a.first > b.first || (a.first == b.first && a.second < b.second);
  });
  std::vector<PoseMode> modes;
  // 'c' indexes the box.
  auto add_mode = [&](uint32_t c, double mass) {
    const int cx = c % bw, cy = c / bw;
    // Position: mass-weighted mean in the window; heading: best bin there.
    double sw = 0, mx = 0, my = 0;
    for (int y = std::max(0, cy - r); y <= std::min(bh - 1, cy + r); ++y) {
      for (int x = std::max(0, cx - r); x <= std::min(bw - 1, cx + r); ++x) {
        const float p = marginal_[static_cast<size_t>(y) * bw + x];
        sw += p;
        mx += p * (box_.x0 + x + 0.5) * cell;
        my += p * (box_.y0 + y + 0.5) * cell;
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
                       : Pose2{(box_.x0 + cx + 0.5) * cell, (box_.y0 + cy + 0.5) * cell,
                               WrapAngle(best_o * step)};
    mode.mass = mass;
    modes.push_back(mode);
  };
  // The MAP's own neighbourhood is always the first mode, at the estimate.
  add_mode(static_cast<uint32_t>(map_cell), wv[map_cell]);
  modes.front().pose = pose;
  const double sep2 = options_.mode_separation_m * options_.mode_separation_m;
  for (const auto& [mass, c] : candidates) {
    if (static_cast<int>(modes.size()) >= options_.max_modes) break;
    const Eigen::Vector2d p = grid_->CellCentre(box_.x0 + c % bw, box_.y0 + c / bw);
    bool far = true;
    for (const PoseMode& m : modes) {
      if ((p - m.pose.translation()).squaredNorm() < sep2) far = false;
    }
    if (far) add_mode(c, mass);
  }
  std::stable_sort(modes.begin() + 1, modes.end(),
                   [](const PoseMode& a, const PoseMode& b) { return a.mass > b.mass; });
  return modes;
}

PoseEstimate HistogramFilter::Summarize() const {
  PoseEstimate est;
  const int64_t n = box_.cells();
  const int bw = box_.width;
  const double cell = grid_->cell_size;
  const std::vector<SliceStats> stats = SummarizeSlices();
  // The joint argmax: the first maximum in (heading, row, column) order.
  float best = -1.0f;
  int64_t best_index = 0;
  for (int o = 0; o < num_headings_; ++o) {
    est.entropy_nats += stats[o].entropy;
    if (stats[o].max_value > best) {
      best = stats[o].max_value;
      best_index = static_cast<int64_t>(o) * n + stats[o].max_index;
    }
  }
  const int bo = static_cast<int>(best_index / n);
  const int64_t bc = best_index % n;  // in the box
  const int lx = static_cast<int>(bc % bw), ly = static_cast<int>(bc / bw);
  est.argmax_pose = {(box_.x0 + lx + 0.5) * cell, (box_.y0 + ly + 0.5) * cell,
                     WrapAngle(bo * table_.heading_step())};
  // Sub-cell estimate: the posterior mean over a window of +-2 cells and
  // +-2 heading bins around the MAP (a circular mean for heading). Unlike a
  // peak fit this averages out the cell-to-cell jitter of a flat posterior
  // (corridors), and for a sharp one it is the centroid of the peak.
  est.pose = LocalMean(lx, ly, bo);
  Spread(stats, &est);
  est.modes = Modes(bc, est.pose);
  est.status = track_.status();
  est.log_evidence = last_log_evidence_;
  est.relocalized = relocalized_;
  est.steps = steps_;
  return est;
}

}  // namespace floc::core
