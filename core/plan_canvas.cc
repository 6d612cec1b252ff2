#include "core/plan_canvas.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

namespace floc::core {

PlanCanvas::PlanCanvas(const Floorplan& floorplan, int max_side_px, bool upscale)
    : world_from_map_(floorplan.world_from_map()),
      map_from_world_(floorplan.world_from_map().Inverse()) {
  const int longest = std::max(1, std::max(floorplan.width(), floorplan.height()));
  double scale = static_cast<double>(std::max(1, max_side_px)) / longest;  // px per plan px
  if (!upscale) scale = std::min(scale, 1.0);
  metres_per_pixel_ = floorplan.resolution() / scale;
  const int w = std::max(1, static_cast<int>(std::lround(floorplan.width() * scale)));
  const int h = std::max(1, static_cast<int>(std::lround(floorplan.height() * scale)));
  cv::Mat grey = floorplan.ToImage(), resized;
  cv::resize(grey, resized, cv::Size(w, h), 0, 0, scale < 1 ? cv::INTER_AREA : cv::INTER_NEAREST);
  cv::cvtColor(resized, image_, cv::COLOR_GRAY2BGR);
}

cv::Point2d PlanCanvas::MapToPixel(const Pose2& map) const {
  return {map.x / metres_per_pixel_, image_.rows - map.y / metres_per_pixel_};
}

cv::Point PlanCanvas::ToPixelRounded(const Pose2& world) const {
  const cv::Point2d p = ToPixel(world);
  return {static_cast<int>(std::floor(p.x)), static_cast<int>(std::floor(p.y))};
}

Eigen::Vector2d PlanCanvas::MapPointAt(int col, int row) const {
  return {(col + 0.5) * metres_per_pixel_, (image_.rows - row - 0.5) * metres_per_pixel_};
}

void DrawCellHeat(const float* heat, int cells_w, int cells_h, double cell_size_m, HeatScale scale,
                  PlanCanvas* canvas) {
  if (heat == nullptr || cells_w <= 0 || cells_h <= 0 || !(cell_size_m > 0)) return;
  const size_t n = static_cast<size_t>(cells_w) * cells_h;
  const float peak = *std::max_element(heat, heat + n);
  if (!(peak > 0)) return;
  cv::Mat& img = canvas->image();
  cv::Mat level(img.rows, img.cols, CV_8UC1, cv::Scalar(0));
  const double log_floor = std::log(1e-6);
  for (int row = 0; row < img.rows; ++row) {
    for (int col = 0; col < img.cols; ++col) {
      const Eigen::Vector2d m = canvas->MapPointAt(col, row);
      const int cx = static_cast<int>(m.x() / cell_size_m);
      const int cy = static_cast<int>(m.y() / cell_size_m);
      if (cx < 0 || cy < 0 || cx >= cells_w || cy >= cells_h) continue;
      const double v = heat[static_cast<size_t>(cy) * cells_w + cx] / peak;
      double u = 0;
      if (scale == HeatScale::kSqrt) {
        u = std::sqrt(std::max(0.0, v));
      } else if (v > 0) {
        u = std::max(0.0, 1.0 - std::log(v) / log_floor);
      }
      level.at<uint8_t>(row, col) = static_cast<uint8_t>(std::lround(255.0 * u));
    }
  }
  cv::Mat colour;
  cv::applyColorMap(level, colour, cv::COLORMAP_INFERNO);
  for (int row = 0; row < img.rows; ++row) {
    for (int col = 0; col < img.cols; ++col) {
      cv::Vec3b& b = img.at<cv::Vec3b>(row, col);
      if (b[0] < 128) continue;  // walls stay black
      const double a = std::min(1.0, level.at<uint8_t>(row, col) / 255.0 * 1.5);
      const cv::Vec3b& c = colour.at<cv::Vec3b>(row, col);
      for (int k = 0; k < 3; ++k) {
        b[k] = static_cast<uint8_t>(std::lround((1 - a) * b[k] + a * c[k]));
      }
    }
  }
}

}  // namespace floc::core
