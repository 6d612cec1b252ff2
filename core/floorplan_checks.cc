#include "core/floorplan_checks.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"

namespace floc::core {
namespace {

// The grid as an 8-bit mask (255 where 'o'), row = iy.
cv::Mat Mask(const Floorplan& fp, Occupancy o) {
  cv::Mat m(fp.height(), fp.width(), CV_8U);
  for (int iy = 0; iy < fp.height(); ++iy) {
    uint8_t* row = m.ptr<uint8_t>(iy);
    for (int ix = 0; ix < fp.width(); ++ix) row[ix] = fp.at(ix, iy) == o ? 255 : 0;
  }
  return m;
}

// Openings along x: gaps closed by a horizontal segment of 'max_gap_px' that
// are wider than deep, nearly rectangular, with free space on both sides.
void OpeningsAlongX(const cv::Mat& occupied, const cv::Mat& free, int max_gap_px,
                    std::vector<int>* widths) {
  cv::Mat closed;
  cv::morphologyEx(occupied, closed, cv::MORPH_CLOSE,
                   cv::getStructuringElement(cv::MORPH_RECT, cv::Size(max_gap_px, 1)),
                   cv::Point(-1, -1), 1, cv::BORDER_CONSTANT, cv::Scalar(0));
  const cv::Mat gaps = closed & ~occupied;
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(gaps, labels, stats, centroids, 8, CV_32S);
  auto free_fraction = [&](int row, int x0, int x1) {
    if (row < 0 || row >= free.rows) return 0.0;
    int f = 0;
    for (int x = x0; x <= x1; ++x) f += free.at<uint8_t>(row, x) != 0;
    return static_cast<double>(f) / (x1 - x0 + 1);
  };
  for (int i = 1; i < n; ++i) {
    const int x = stats.at<int>(i, cv::CC_STAT_LEFT), y = stats.at<int>(i, cv::CC_STAT_TOP);
    const int w = stats.at<int>(i, cv::CC_STAT_WIDTH), h = stats.at<int>(i, cv::CC_STAT_HEIGHT);
    const int area = stats.at<int>(i, cv::CC_STAT_AREA);
    if (w < 2 || h * 2 > w || area < 0.5 * w * h) continue;
    // The width is the median over the gap's rows: a ragged wall face (an
    // imported drawing's) adds notches to the bounding box, not to most rows.
    std::vector<int> runs;
    for (int r = y; r < y + h; ++r) {
      const int* l = labels.ptr<int>(r);
      int run = 0;
      for (int c = x; c < x + w; ++c) run += l[c] == i;
      if (run > 0) runs.push_back(run);
    }
    std::nth_element(runs.begin(), runs.begin() + runs.size() / 2, runs.end());
    const int width = runs[runs.size() / 2];
    if (width < 2 || h * 2 > width) continue;
    // Free on both sides of the wall: a passage, not a window to the outside.
    if (free_fraction(y - 1, x, x + w - 1) < 0.8 || free_fraction(y + h, x, x + w - 1) < 0.8)
      continue;
    widths->push_back(width);
  }
}

}  // namespace

std::vector<int> FindDoorOpenings(const Floorplan& floorplan, int max_gap_px) {
  std::vector<int> widths;
  if (max_gap_px < 3) return widths;
  const cv::Mat occupied = Mask(floorplan, Occupancy::kOccupied);
  const cv::Mat free = Mask(floorplan, Occupancy::kFree);
  OpeningsAlongX(occupied, free, max_gap_px, &widths);
  OpeningsAlongX(occupied.t(), free.t(), max_gap_px, &widths);
  return widths;
}

PlausibilityReport CheckPlausibility(const Floorplan& fp, const PlausibilityOptions& options) {
  PlausibilityReport rep;
  const int W = fp.width(), H = fp.height();
  int64_t free = 0;
  for (Occupancy o : fp.cells()) free += o == Occupancy::kFree;
  rep.free_fraction = static_cast<double>(free) / (static_cast<double>(W) * H);
  int64_t border = 0, border_free = 0;
  auto count_border = [&](int ix, int iy) {
    ++border;
    border_free += fp.at(ix, iy) == Occupancy::kFree;
  };
  for (int ix = 0; ix < W; ++ix) count_border(ix, 0), count_border(ix, H - 1);
  for (int iy = 1; iy + 1 < H; ++iy) count_border(0, iy), count_border(W - 1, iy);
  rep.free_border_fraction = border > 0 ? static_cast<double>(border_free) / border : 0;

  auto warn = [&](const char* code, std::string message) {
    rep.warnings.push_back({code, std::move(message)});
  };
  if (rep.free_fraction < options.min_free_fraction) {
    warn("free_fraction_low",
         absl::StrFormat("only %.1f %% of the map is free: is the polarity inverted (free drawn "
                         "dark) or the free space grey? check the format and thresholds",
                         100 * rep.free_fraction));
  }
  if (rep.free_fraction > options.max_free_fraction) {
    warn("free_fraction_high",
         absl::StrFormat("%.0f %% of the map is free: the sheet's margins or the outside of the "
                         "building probably count as free; upload it as a DRAWING (walls are "
                         "extracted and the outside removed) or crop it",
                         100 * rep.free_fraction));
  }
  if (rep.free_border_fraction > options.max_free_border_fraction) {
    warn("free_touches_border",
         absl::StrFormat("%.0f %% of the map's border is free: the outside of the building "
                         "counts as free space (the filter will search it); upload it as a "
                         "DRAWING or mark the outside unknown",
                         100 * rep.free_border_fraction));
  }
  const double extent = std::max(fp.width_m(), fp.height_m());
  if (extent < options.min_extent_m) {
    warn("extent_small", absl::StrFormat("the map is only %.2f m x %.2f m: is the resolution "
                                         "(%.4f m/px) right?",
                                         fp.width_m(), fp.height_m(), fp.resolution()));
  }
  if (extent > options.max_extent_m) {
    warn("extent_large", absl::StrFormat("the map is %.0f m x %.0f m: is the resolution "
                                         "(%.4f m/px) right?",
                                         fp.width_m(), fp.height_m(), fp.resolution()));
  }

  const int max_gap_px = static_cast<int>(std::ceil(options.max_opening_m / fp.resolution()));
  std::vector<int> widths = FindDoorOpenings(fp, std::min(max_gap_px, std::max(W, H)));
  // Doors come in one tight cluster of widths (0.8-1.0 m) among wider
  // passages and shop fronts: take the densest window of widths within a
  // factor 1.25, and its median.
  std::sort(widths.begin(), widths.end());
  size_t best_lo = 0, best_hi = 0;
  for (size_t lo = 0, hi = 0; lo < widths.size(); ++lo) {
    hi = std::max(hi, lo);
    while (hi < widths.size() && widths[hi] <= 1.25 * widths[lo]) ++hi;
    if (hi - lo > best_hi - best_lo) best_lo = lo, best_hi = hi;
  }
  rep.openings = static_cast<int>(best_hi - best_lo);
  if (rep.openings > 0) {
    rep.median_opening_px = widths[best_lo + (best_hi - best_lo) / 2];
    rep.median_opening_m = rep.median_opening_px * fp.resolution();
  }
  if (rep.openings >= options.min_openings) {
    rep.estimated_resolution_m = options.typical_door_m / rep.median_opening_px;
    const double ratio = rep.median_opening_m / options.typical_door_m;
    if (std::abs(ratio - 1.0) > options.door_tolerance) {
      warn("scale_mismatch",
           absl::StrFormat(
               "the %d door openings are %.2f m wide (median) at the stated %.4f m/px; doors are "
               "typically %.1f m, which implies %.4f m/px (%.0f %% %s): check the resolution "
               "(or the format option: F3Loc's map.png is 0.01 m/px unless told otherwise)",
               rep.openings, rep.median_opening_m, fp.resolution(), options.typical_door_m,
               rep.estimated_resolution_m, 100 * std::abs(1.0 / ratio - 1.0),
               ratio > 1 ? "smaller" : "larger"));
    }
  } else {
    warn("few_openings",
         absl::StrFormat("found %d door-like openings (need %d): the scale was not checked",
                         rep.openings, options.min_openings));
  }
  return rep;
}

}  // namespace floc::core
