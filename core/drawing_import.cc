#include "core/drawing_import.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"

namespace floc::core {
namespace {

constexpr uint8_t kWall = 0, kFreeLabel = 1, kOutside = 2, kRemovedInk = 3;

// Grey level below which 'fraction' of the pixels lie.
int Percentile(const cv::Mat& grey, double fraction) {
  std::array<int64_t, 256> hist{};
  for (int r = 0; r < grey.rows; ++r) {
    const uint8_t* row = grey.ptr<uint8_t>(r);
    for (int c = 0; c < grey.cols; ++c) ++hist[row[c]];
  }
  const double target = fraction * static_cast<double>(grey.total());
  int64_t acc = 0;
  for (int v = 0; v < 256; ++v) {
    acc += hist[v];
    if (static_cast<double>(acc) >= target) return v;
  }
  return 255;
}

// Exact Euclidean distance (pixels) from every non-zero pixel of 'mask' to
// the nearest zero pixel.
cv::Mat DistanceToZero(const cv::Mat& mask) {
  cv::Mat dist;
  cv::distanceTransform(mask, dist, cv::DIST_L2, cv::DIST_MASK_PRECISE, CV_32F);
  return dist;
}

// Pixels of 'mask' (0/255) within 'radius' of a non-zero pixel of 'mask':
// dilation by a disk, linear in the image size.
cv::Mat DilateDisk(const cv::Mat& mask, double radius) {
  cv::Mat inverse = mask == 0;
  cv::Mat dist = DistanceToZero(inverse);
  return dist <= radius;
}

// Pixels of 'mask' whose distance to the nearest zero pixel exceeds 'radius'.
cv::Mat ErodeDisk(const cv::Mat& mask, double radius) { return DistanceToZero(mask) > radius; }

struct StrokeSplit {
  double wall_stroke_px = 0;
  std::string rule;
  double thin_px = 0, wall_px = 0;
};

double MedianOfHistogram(const std::vector<int64_t>& hist, int lo, int hi) {
  int64_t total = 0;
  for (int w = lo; w < hi; ++w) total += hist[w];
  if (total == 0) return 0;
  int64_t acc = 0;
  for (int w = lo; w < hi; ++w) {
    acc += hist[w];
    if (2 * acc >= total) return w;
  }
  return hi - 1;
}

// Chooses the wall stroke from the widths of the ink's medial pixels (local
// maxima of the distance to paper): width = 2 d - 1 pixels.
StrokeSplit ChooseWallStroke(const cv::Mat& ink, const cv::Mat& dist, double resolution_m,
                             double override_px) {
  constexpr int kMaxWidth = 256;
  std::vector<int64_t> hist(kMaxWidth, 0);
  cv::Mat local_max;
  cv::dilate(dist, local_max, cv::Mat::ones(3, 3, CV_8U));
  for (int r = 0; r < ink.rows; ++r) {
    const uint8_t* in = ink.ptr<uint8_t>(r);
    const float* d = dist.ptr<float>(r);
    const float* m = local_max.ptr<float>(r);
    for (int c = 0; c < ink.cols; ++c) {
      if (in[c] == 0 || d[c] < m[c]) continue;
      const int w = std::clamp(static_cast<int>(std::lround(2.0 * d[c] - 1.0)), 1, kMaxWidth - 1);
      ++hist[w];
    }
  }
  StrokeSplit split;
  const double fallback = std::max(2.0, 0.05 / resolution_m);
  if (override_px > 0) {
    split.wall_stroke_px = override_px;
    split.rule = "override";
  } else {
    // Otsu's split of log(width): thin lines and walls differ by a factor,
    // not by a number of pixels.
    double n = 0, sum = 0, sum2 = 0;
    for (int w = 1; w < kMaxWidth; ++w) {
      const double lw = std::log(static_cast<double>(w));
      n += static_cast<double>(hist[w]);
      sum += hist[w] * lw;
      sum2 += hist[w] * lw * lw;
    }
    double best_between = 0, best_t = 0, best_m0 = 0, best_m1 = 0;
    if (n > 0) {
      double n0 = 0, s0 = 0;
      for (int t = 2; t < kMaxWidth; ++t) {  // class 0: widths < t
        n0 += static_cast<double>(hist[t - 1]);
        s0 += hist[t - 1] * std::log(static_cast<double>(t - 1));
        const double n1 = n - n0;
        if (n0 <= 0 || n1 <= 0) continue;
        const double m0 = s0 / n0, m1 = (sum - s0) / n1;
        const double between = n0 * n1 / (n * n) * (m1 - m0) * (m1 - m0);
        if (between > best_between) best_between = between, best_t = t, best_m0 = m0, best_m1 = m1;
      }
    }
    const double variance = n > 0 ? sum2 / n - (sum / n) * (sum / n) : 0;
    // Bimodal: the split explains most of the variance and the classes are
    // a factor of 2 apart (1-2 px lines against 5+ px walls, typically).
    // The split may not exceed 0.09 m at the stated scale: both classes are
    // walls then (interior against exterior ones), not lines against walls.
    const double max_split = std::max(2.0, 0.09 / resolution_m);
    if (variance > 0 && best_between / variance > 0.6 && best_m1 - best_m0 > std::log(2.0) &&
        best_t >= 2 && best_t <= max_split) {
      split.wall_stroke_px = best_t;
      split.rule = "bimodal";
    } else {
      split.wall_stroke_px = fallback;
      split.rule = "resolution";
    }
  }
  const int t = std::clamp(static_cast<int>(std::ceil(split.wall_stroke_px)), 1, kMaxWidth);
  split.thin_px = MedianOfHistogram(hist, 1, t);
  split.wall_px = MedianOfHistogram(hist, t, kMaxWidth);
  return split;
}

}  // namespace

absl::Status DrawingImportOptions::Validate() const {
  if (ink_threshold < 0 || ink_threshold > 255)
    return absl::InvalidArgumentError("drawing.ink_threshold must be 0 (automatic) or 1..255");
  if (!std::isfinite(wall_stroke_px) || wall_stroke_px < 0 || wall_stroke_px > 200)
    return absl::InvalidArgumentError(
        "drawing.wall_stroke_px must be 0 (automatic) or in (0, 200]");
  if (!std::isfinite(min_wall_extent_m) || min_wall_extent_m < 0 || min_wall_extent_m > 10)
    return absl::InvalidArgumentError("drawing.min_wall_extent_m must be in [0, 10] metres");
  if (!std::isfinite(max_gap_m) || max_gap_m < 0 || max_gap_m > 20)
    return absl::InvalidArgumentError("drawing.max_gap_m must be in [0, 20] metres");
  if (!std::isfinite(margin_m) || margin_m < 0 || margin_m > 50)
    return absl::InvalidArgumentError("drawing.margin_m must be in [0, 50] metres");
  if (max_pixels <= 0) return absl::InvalidArgumentError("drawing.max_pixels must be > 0");
  if (pdf_page < 1 || pdf_page > 100000)
    return absl::InvalidArgumentError("drawing.pdf_page must be 1..100000 (1-based)");
  if (!std::isfinite(pdf_scale) || pdf_scale < 0 || pdf_scale > 100000)
    return absl::InvalidArgumentError(
        "drawing.pdf_scale must be 0 (not a PDF) or the scale denominator, up to 100000");
  return absl::OkStatus();
}

DrawingImportOptions DrawingImportOverrides::Resolve() const {
  DrawingImportOptions o;
  o.ink_threshold = ink_threshold;    // 0 is the automatic threshold already
  o.wall_stroke_px = wall_stroke_px;  // likewise
  if (min_wall_extent_m != 0) o.min_wall_extent_m = min_wall_extent_m;
  if (max_gap_m != 0) o.max_gap_m = max_gap_m;
  if (margin_m != 0) o.margin_m = margin_m;
  o.crop = !no_crop;
  if (pdf_page != 0) o.pdf_page = pdf_page;
  o.pdf_scale = pdf_scale;  // 0 is "no scale given" already
  return o;
}

absl::StatusOr<ImportedDrawing> ImportDrawing(const cv::Mat& sheet, double resolution_m,
                                              const Pose2& world_from_sheet,
                                              const DrawingImportOptions& options,
                                              const FloorplanLimits& limits) {
  if (absl::Status s = options.Validate(); !s.ok()) return s;
  if (sheet.empty()) return absl::InvalidArgumentError("drawing is empty");
  if (!(resolution_m > 0) || !std::isfinite(resolution_m))
    return absl::InvalidArgumentError(
        absl::StrCat("drawing resolution must be > 0 metres per pixel, got ", resolution_m));
  if (!world_from_sheet.IsFinite())
    return absl::InvalidArgumentError("drawing origin must be finite");
  if (static_cast<int64_t>(sheet.total()) > options.max_pixels)
    return absl::InvalidArgumentError(absl::StrCat(
        "drawing has ", sheet.total(), " pixels; drawing.max_pixels is ", options.max_pixels));
  absl::StatusOr<cv::Mat> grey_or = GreyLevels(sheet);
  if (!grey_or.ok()) return grey_or.status();
  const cv::Mat& grey = *grey_or;
  const int W = grey.cols, H = grey.rows;

  DrawingImportReport rep;
  cv::Mat labels;
  rep.sheet_width = W;
  rep.sheet_height = H;
  rep.paper_level = Percentile(grey, 0.9);
  if (rep.paper_level < 64 && options.ink_threshold == 0) {
    return absl::InvalidArgumentError(absl::StrCat(
        "drawing is mostly dark (paper grey level ", rep.paper_level,
        "): floc expects dark ink on light paper; invert the image or set drawing.ink_threshold"));
  }
  rep.ink_threshold_automatic = options.ink_threshold == 0;
  rep.ink_threshold = options.ink_threshold > 0
                          ? options.ink_threshold
                          : static_cast<int>(std::lround(0.7 * rep.paper_level));
  const cv::Mat ink = grey < rep.ink_threshold;
  rep.ink_pixels = cv::countNonZero(ink);
  if (rep.ink_pixels == 0) {
    return absl::InvalidArgumentError(absl::StrCat(
        "drawing has no ink darker than grey ", rep.ink_threshold, "; set drawing.ink_threshold"));
  }

  // Walls: the opening of the ink by a disk of the wall stroke.
  const cv::Mat dist = DistanceToZero(ink);
  const StrokeSplit split = ChooseWallStroke(ink, dist, resolution_m, options.wall_stroke_px);
  rep.wall_stroke_px = split.wall_stroke_px;
  rep.wall_stroke_rule = split.rule;
  rep.thin_stroke_px = split.thin_px;
  rep.wall_width_px = split.wall_px;
  // A stroke w pixels wide has centre distance d = ceil(w / 2) to the paper
  // and is measured as 2 d - 1 wide: strokes measured >= wall_stroke_px are
  // those with d >= (wall_stroke_px + 1) / 2.
  const double core_dist = (split.wall_stroke_px + 1.0) / 2.0;
  const cv::Mat core = dist >= core_dist;
  cv::Mat walls = DilateDisk(core, core_dist + 0.5) & ink;

  // Small pieces (bold text, arrowheads, symbols) are not walls. Pieces
  // shorter than the widest bridged gap stay walls but do not take part in
  // closing the footprint: a stub of a dimension tick next to the building
  // must not enclose the paper between them.
  cv::Mat footprint_walls = cv::Mat::zeros(H, W, CV_8U);
  {
    cv::Mat cc, stats, centroids;
    const int n = cv::connectedComponentsWithStats(walls, cc, stats, centroids, 8, CV_32S);
    const double min_px = options.min_wall_extent_m / resolution_m;
    std::vector<uint8_t> drop(static_cast<size_t>(n), 0);
    for (int i = 1; i < n; ++i) {
      const int w = stats.at<int>(i, cv::CC_STAT_WIDTH), h = stats.at<int>(i, cv::CC_STAT_HEIGHT);
      const int area = stats.at<int>(i, cv::CC_STAT_AREA);
      if (std::max(w, h) < min_px) {
        drop[i] = 1, ++rep.removed_components;
      } else if (w >= 0.95 * W && h >= 0.95 * H && area < 0.2 * static_cast<double>(w) * h) {
        // A sheet frame: a thin ring along the sheet's edges would enclose
        // the margins and the title block as if they were rooms.
        drop[i] = 1, ++rep.removed_frames;
      }
    }
    const double footprint_px = options.max_gap_m / resolution_m;
    std::vector<uint8_t> long_piece(static_cast<size_t>(n), 0);
    for (int i = 1; i < n; ++i) {
      long_piece[i] = !drop[i] && std::max(stats.at<int>(i, cv::CC_STAT_WIDTH),
                                           stats.at<int>(i, cv::CC_STAT_HEIGHT)) >= footprint_px;
    }
    for (int r = 0; r < H; ++r) {
      const int* l = cc.ptr<int>(r);
      uint8_t* wr = walls.ptr<uint8_t>(r);
      uint8_t* fw = footprint_walls.ptr<uint8_t>(r);
      for (int c = 0; c < W; ++c) {
        if (drop[l[c]]) wr[c] = 0;
        fw[c] = long_piece[l[c]] ? 255 : 0;
      }
    }
  }
  if (cv::countNonZero(walls) == 0) {
    return absl::InvalidArgumentError(absl::StrCat(
        "no ink stroke is as thick as a wall (drawing.wall_stroke_px = ", rep.wall_stroke_px,
        ", chosen by rule '", rep.wall_stroke_rule, "'); set a thinner drawing.wall_stroke_px"));
  }

  // Footprint: walls closed over max_gap_m; what the border reaches outside
  // it is outside.
  const double gap_radius = options.max_gap_m / resolution_m / 2.0;
  const cv::Mat closed =
      (gap_radius >= 0.5 ? ErodeDisk(DilateDisk(footprint_walls, gap_radius), gap_radius)
                         : footprint_walls) |
      walls;
  cv::Mat open_space = closed == 0;
  cv::Mat cc;
  const int n = cv::connectedComponents(open_space, cc, 4, CV_32S);
  std::vector<uint8_t> touches_border(static_cast<size_t>(n), 0);
  for (int c = 0; c < W; ++c)
    touches_border[cc.at<int>(0, c)] = touches_border[cc.at<int>(H - 1, c)] = 1;
  for (int r = 0; r < H; ++r)
    touches_border[cc.at<int>(r, 0)] = touches_border[cc.at<int>(r, W - 1)] = 1;
  touches_border[0] = 0;  // label 0 is the closed walls
  // A label that counts as outside (for detached parts): one touching the
  // border, or a fresh one.
  int outside_label = n;
  for (int i = 1; i < n; ++i)
    if (touches_border[i]) {
      outside_label = i;
      break;
    }
  if (outside_label == n) touches_border.push_back(1);

  // The building is the largest part not outside; detached parts (a title
  // block's boxes, a legend) are outside too.
  {
    cv::Mat inside = cv::Mat::zeros(H, W, CV_8U);
    for (int r = 0; r < H; ++r) {
      const int* l = cc.ptr<int>(r);
      const uint8_t* wr = walls.ptr<uint8_t>(r);
      uint8_t* in = inside.ptr<uint8_t>(r);
      for (int c = 0; c < W; ++c) in[c] = (wr[c] || !touches_border[l[c]]) ? 255 : 0;
    }
    cv::Mat parts, stats, centroids;
    const int np = cv::connectedComponentsWithStats(inside, parts, stats, centroids, 8, CV_32S);
    int largest = 0;
    for (int i = 1; i < np; ++i)
      if (largest == 0 ||
          stats.at<int>(i, cv::CC_STAT_AREA) > stats.at<int>(largest, cv::CC_STAT_AREA))
        largest = i;
    rep.detached_parts = std::max(0, np - 2);
    for (int r = 0; r < H; ++r) {
      const int* p = parts.ptr<int>(r);
      uint8_t* wr = walls.ptr<uint8_t>(r);
      int* l = cc.ptr<int>(r);
      for (int c = 0; c < W; ++c) {
        if (p[c] != 0 && p[c] != largest) {
          wr[c] = 0;
          l[c] = outside_label;
        }
      }
    }
  }

  labels.create(H, W, CV_8U);
  int x0 = W, y0 = H, x1 = -1, y1 = -1;
  int64_t outside = 0;
  for (int r = 0; r < H; ++r) {
    const int* l = cc.ptr<int>(r);
    const uint8_t* wr = walls.ptr<uint8_t>(r);
    const uint8_t* in = ink.ptr<uint8_t>(r);
    uint8_t* lab = labels.ptr<uint8_t>(r);
    for (int c = 0; c < W; ++c) {
      const bool is_outside = wr[c] == 0 && touches_border[l[c]];
      outside += is_outside;
      if (!is_outside)
        x0 = std::min(x0, c), x1 = std::max(x1, c), y0 = std::min(y0, r), y1 = std::max(y1, r);
      lab[c] = wr[c] ? kWall : in[c] ? kRemovedInk : is_outside ? kOutside : kFreeLabel;
    }
  }
  rep.wall_pixels = cv::countNonZero(walls);
  rep.removed_ink_pixels = rep.ink_pixels - rep.wall_pixels;
  rep.outside_fraction = static_cast<double>(outside) / static_cast<double>(grey.total());
  if (x1 < 0) {
    return absl::InvalidArgumentError(absl::StrCat(
        "the drawing has no enclosed interior: the outer walls have openings wider than "
        "drawing.max_gap_m = ",
        options.max_gap_m, " m or the wall stroke (", rep.wall_stroke_px,
        " px) removed walls; raise max_gap_m or lower wall_stroke_px"));
  }
  if (options.crop) {
    const int margin = static_cast<int>(std::ceil(options.margin_m / resolution_m));
    x0 = std::max(0, x0 - margin), y0 = std::max(0, y0 - margin);
    x1 = std::min(W - 1, x1 + margin), y1 = std::min(H - 1, y1 + margin);
  } else {
    x0 = 0, y0 = 0, x1 = W - 1, y1 = H - 1;
  }
  rep.crop_x = x0, rep.crop_y = y0, rep.crop_width = x1 - x0 + 1, rep.crop_height = y1 - y0 + 1;

  const int w = rep.crop_width, h = rep.crop_height;
  std::vector<Occupancy> cells(static_cast<size_t>(w) * h);
  for (int r = y0; r <= y1; ++r) {
    const uint8_t* lab = labels.ptr<uint8_t>(r);
    const int iy = y1 - r;  // row y1 is the crop's bottom row
    for (int c = x0; c <= x1; ++c) {
      Occupancy o = Occupancy::kUnknown;
      if (lab[c] == kWall) {
        o = Occupancy::kOccupied;
      } else if (lab[c] == kFreeLabel ||
                 (lab[c] == kRemovedInk && !touches_border[cc.at<int>(r, c)])) {
        o = Occupancy::kFree;
      }
      rep.free_cells += o == Occupancy::kFree;
      rep.occupied_cells += o == Occupancy::kOccupied;
      rep.unknown_cells += o == Occupancy::kUnknown;
      cells[static_cast<size_t>(iy) * w + (c - x0)] = o;
    }
  }
  // A building's interior is mostly free; a few percent means the flood
  // from the border got in (the closing then leaves only rounded room
  // corners behind).
  if (rep.free_cells < 0.05 * static_cast<double>(w) * h) {
    return absl::InvalidArgumentError(
        absl::StrCat("the drawing has no enclosed interior (", rep.free_cells, " free pixels of ",
                     int64_t{w} * h,
                     " in the footprint): the outer walls have openings wider than "
                     "drawing.max_gap_m = ",
                     options.max_gap_m, " m, or drawing.ink_threshold (", rep.ink_threshold,
                     ") makes the rooms ink"));
  }
  const Pose2 sheet_from_crop{x0 * resolution_m, (H - 1 - y1) * resolution_m, 0.0};
  absl::StatusOr<Floorplan> fp = Floorplan::FromOccupancy(
      w, h, resolution_m, world_from_sheet * sheet_from_crop, std::move(cells), limits);
  if (!fp.ok()) return fp.status();
  return ImportedDrawing{std::move(*fp), rep, std::move(labels)};
}

cv::Mat RenderDrawingImportPreview(const ImportedDrawing& imported) {
  const cv::Mat& labels = imported.labels;
  cv::Mat bgr(labels.size(), CV_8UC3);
  static const cv::Vec3b kColours[4] = {{0, 0, 0}, {255, 255, 255}, {200, 200, 200}, {40, 40, 230}};
  for (int r = 0; r < labels.rows; ++r) {
    const uint8_t* l = labels.ptr<uint8_t>(r);
    cv::Vec3b* o = bgr.ptr<cv::Vec3b>(r);
    for (int c = 0; c < labels.cols; ++c) o[c] = kColours[std::min<uint8_t>(l[c], 3)];
  }
  const DrawingImportReport& rep = imported.report;
  const int thickness = std::max(1, std::min(labels.cols, labels.rows) / 400);
  cv::rectangle(bgr, cv::Rect(rep.crop_x, rep.crop_y, rep.crop_width, rep.crop_height),
                cv::Scalar(220, 120, 0), thickness);
  return bgr;
}

}  // namespace floc::core
