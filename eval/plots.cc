#include "eval/plots.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/plan_canvas.h"

namespace floc::eval {
namespace {

// Colour-blind-friendly palette (Okabe-Ito), BGR.
const std::vector<cv::Scalar>& Palette() {
  static const std::vector<cv::Scalar> kColors = {{178, 114, 0},  {0, 159, 230},   {115, 158, 0},
                                                  {0, 94, 213},   {167, 121, 204}, {233, 180, 86},
                                                  {66, 228, 240}, {0, 0, 0}};
  return kColors;
}

void PutText(cv::Mat& img, const std::string& text, cv::Point org, double size = 0.5,
             cv::Scalar color = {0, 0, 0}, int thickness = 1) {
  cv::putText(img, text, org, cv::FONT_HERSHEY_SIMPLEX, size, color, thickness, cv::LINE_AA);
}

std::string TickLabel(double v) {
  if (std::abs(v) >= 10 || std::abs(v - std::round(v)) < 1e-9) return absl::StrFormat("%.0f", v);
  return absl::StrFormat("%.2g", v);
}

}  // namespace

cv::Mat LinePlot(const std::string& title, const std::string& x_label, const std::string& y_label,
                 const std::vector<PlotSeries>& series, double x_min, double x_max, double y_min,
                 double y_max) {
  constexpr int kW = 900, kH = 560, kLeft = 70, kRight = 230, kTop = 60, kBottom = 60;
  cv::Mat img(kH, kW, CV_8UC3, cv::Scalar(255, 255, 255));
  const int pw = kW - kLeft - kRight, ph = kH - kTop - kBottom;
  if (!(x_max > x_min)) x_max = x_min + 1;
  if (!(y_max > y_min)) y_max = y_min + 1;
  auto px = [&](double x, double y) {
    return cv::Point2d(kLeft + (x - x_min) / (x_max - x_min) * pw,
                       kTop + ph - (y - y_min) / (y_max - y_min) * ph);
  };
  // Grid and ticks: 5 intervals per axis.
  for (int i = 0; i <= 5; ++i) {
    const double xv = x_min + (x_max - x_min) * i / 5, yv = y_min + (y_max - y_min) * i / 5;
    const cv::Point2d gx = px(xv, y_min), gy = px(x_min, yv);
    cv::line(img, cv::Point(gx.x, kTop), cv::Point(gx.x, kTop + ph), {225, 225, 225}, 1);
    cv::line(img, cv::Point(kLeft, gy.y), cv::Point(kLeft + pw, gy.y), {225, 225, 225}, 1);
    PutText(img, TickLabel(xv), cv::Point(gx.x - 12, kTop + ph + 20), 0.45);
    PutText(img, TickLabel(yv), cv::Point(kLeft - 45, gy.y + 5), 0.45);
  }
  cv::rectangle(img, cv::Point(kLeft, kTop), cv::Point(kLeft + pw, kTop + ph), {0, 0, 0}, 1);
  PutText(img, title, cv::Point(kLeft, 24), 0.65, {0, 0, 0}, 1);
  PutText(img, x_label, cv::Point(kLeft + pw / 2 - 60, kH - 18), 0.5);
  PutText(img, y_label, cv::Point(kLeft - 45, kTop - 12), 0.5);
  for (size_t s = 0; s < series.size(); ++s) {
    const cv::Scalar color = Palette()[s % Palette().size()];
    const PlotSeries& ps = series[s];
    std::vector<cv::Point> pts;
    for (size_t i = 0; i < ps.x.size() && i < ps.y.size(); ++i) {
      if (!std::isfinite(ps.x[i]) || !std::isfinite(ps.y[i])) continue;
      const cv::Point2d p =
          px(std::clamp(ps.x[i], x_min, x_max), std::clamp(ps.y[i], y_min, y_max));
      pts.emplace_back(cvRound(p.x), cvRound(p.y));
    }
    // Beyond the palette, series differ by marker: dots, squares, triangles.
    const int cycle = static_cast<int>(s / Palette().size()) % 3;
    auto mark = [&](const cv::Point& p) {
      if (cycle == 0) {
        cv::circle(img, p, 3, color, cv::FILLED, cv::LINE_AA);
      } else {
        cv::drawMarker(img, p, color, cycle == 1 ? cv::MARKER_SQUARE : cv::MARKER_TRIANGLE_UP, 8,
                       2);
      }
    };
    if (pts.size() >= 2) cv::polylines(img, pts, false, color, cycle == 0 ? 2 : 1, cv::LINE_AA);
    for (const cv::Point& p : pts) mark(p);
    const int ly = kTop + 15 + static_cast<int>(s) * 22;
    cv::line(img, cv::Point(kLeft + pw + 12, ly - 4), cv::Point(kLeft + pw + 36, ly - 4), color, 3);
    mark(cv::Point(kLeft + pw + 24, ly - 4));
    PutText(img, ps.label.substr(0, 24), cv::Point(kLeft + pw + 42, ly), 0.45);
  }
  return img;
}

cv::Mat TrajectoryPlot(const core::Floorplan& floorplan, const std::vector<SegmentRecord>& segments,
                       const std::string& title) {
  const core::PlanCanvas plan(floorplan, 900, /*upscale=*/true);
  const cv::Mat& img = plan.image();
  cv::Mat canvas(img.rows + 40, img.cols, CV_8UC3, cv::Scalar(255, 255, 255));
  img.copyTo(canvas(cv::Rect(0, 40, img.cols, img.rows)));
  cv::Mat plot = canvas(cv::Rect(0, 40, img.cols, img.rows));
  for (const SegmentRecord& seg : segments) {
    std::vector<cv::Point> gt, est;
    for (const core::Pose2& p : seg.truth) {
      const cv::Point2d q = plan.ToPixel(p);
      gt.emplace_back(cvRound(q.x), cvRound(q.y));
    }
    for (const core::Pose2& p : seg.estimate) {
      if (!p.IsFinite()) continue;
      const cv::Point2d q = plan.ToPixel(p);
      est.emplace_back(cvRound(q.x), cvRound(q.y));
    }
    if (gt.size() >= 2) cv::polylines(plot, gt, false, {0, 160, 0}, 2, cv::LINE_AA);
    // Jumps of the estimate (global relocalization before convergence) are
    // drawn as dots, not as lines across the map.
    const double jump_px = 0.5 / plan.metres_per_pixel();
    for (size_t k = 0; k < est.size(); ++k) {
      if (k > 0 && cv::norm(est[k] - est[k - 1]) < jump_px) {
        cv::line(plot, est[k - 1], est[k], {0, 0, 220}, 1, cv::LINE_AA);
      } else {
        cv::circle(plot, est[k], 2, {120, 120, 255}, cv::FILLED, cv::LINE_AA);
      }
    }
    if (!gt.empty()) cv::circle(plot, gt.front(), 5, {0, 160, 0}, cv::FILLED);
    if (!est.empty()) cv::drawMarker(plot, est.back(), {0, 0, 220}, cv::MARKER_CROSS, 12, 2);
  }
  PutText(canvas, title + "  (green: ground truth, red: estimate)", cv::Point(8, 26), 0.55);
  return canvas;
}

cv::Mat HeatmapSequencePlot(const core::Floorplan& floorplan,
                            const std::vector<HeatmapSnapshot>& snapshots,
                            const std::string& title) {
  constexpr int kTile = 320, kCols = 4;
  const int n = static_cast<int>(snapshots.size());
  const int rows = std::max(1, (n + kCols - 1) / kCols);
  const core::PlanCanvas plan(floorplan, kTile, /*upscale=*/true);
  const cv::Mat& base = plan.image();
  cv::Mat canvas(40 + rows * (base.rows + 24), kCols * base.cols, CV_8UC3,
                 cv::Scalar(255, 255, 255));
  PutText(canvas, title, cv::Point(8, 26), 0.55);
  for (int i = 0; i < n; ++i) {
    const HeatmapSnapshot& snap = snapshots[i];
    core::PlanCanvas tile_canvas = plan;
    tile_canvas.image() = base.clone();
    if (!snap.posterior.empty() && snap.cell_size_m > 0 && snap.posterior.type() == CV_32F &&
        snap.posterior.isContinuous()) {
      core::DrawCellHeat(snap.posterior.ptr<float>(), snap.posterior.cols, snap.posterior.rows,
                         snap.cell_size_m, core::HeatScale::kLogSixDecades, &tile_canvas);
    }
    cv::Mat& tile = tile_canvas.image();
    auto to_px = [&](const core::Pose2& m) {
      const cv::Point2d p = plan.MapToPixel(m);
      return cv::Point(cvRound(p.x), cvRound(p.y));
    };
    const cv::Point t = to_px(snap.truth_map);
    const cv::Point tip(cvRound(t.x + 14 * std::cos(snap.truth_map.yaw)),
                        cvRound(t.y - 14 * std::sin(snap.truth_map.yaw)));
    cv::arrowedLine(tile, t, tip, {255, 255, 255}, 2, cv::LINE_AA, 0, 0.4);
    if (snap.estimate_map.IsFinite()) {
      cv::drawMarker(tile, to_px(snap.estimate_map), {255, 255, 0}, cv::MARKER_CROSS, 10, 2);
    }
    const int r = i / kCols, c = i % kCols;
    const int y0 = 40 + r * (base.rows + 24);
    tile.copyTo(canvas(cv::Rect(c * base.cols, y0 + 20, base.cols, base.rows)));
    PutText(canvas, absl::StrCat("step ", snap.step), cv::Point(c * base.cols + 6, y0 + 16), 0.5);
  }
  return canvas;
}

}  // namespace floc::eval
