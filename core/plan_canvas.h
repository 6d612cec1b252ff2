// Drawing on a floorplan: the plan as a BGR canvas that fits a pixel budget,
// the world -> pixel mapping, and a per-cell heat overlay (a filter's
// posterior). One implementation for the CLI's trajectory PNG, floc-eval's
// plots and flocd's posterior image.
//
// Frames and units: world and map frames in metres (x right, y up, yaw CCW
// from +x); pixels: x = column (right), y = row (DOWN), row 0 = the plan's
// top (largest map y); pixel (c, r) covers [c, c + 1) x [r, r + 1).
// Thread-safety: a PlanCanvas is a value; distinct canvases are independent.
#ifndef FLOC_CORE_PLAN_CANVAS_H_
#define FLOC_CORE_PLAN_CANVAS_H_

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "core/floorplan.h"
#include "core/geometry.h"

namespace floc::core {

class PlanCanvas {
 public:
  // The plan drawn so that its longer side has 'max_side_px' pixels (at least
  // 1); with 'upscale' false it is never drawn larger than its own pixels.
  // Occupied cells are black, free white, unknown grey (Floorplan::ToImage).
  PlanCanvas(const Floorplan& floorplan, int max_side_px, bool upscale);

  cv::Mat& image() { return image_; }  // CV_8UC3, BGR
  const cv::Mat& image() const { return image_; }
  int width() const { return image_.cols; }
  int height() const { return image_.rows; }
  double metres_per_pixel() const { return metres_per_pixel_; }
  // The world pose of the image's bottom-left corner, axes as the map's.
  const Pose2& world_from_image_bottom_left() const { return world_from_map_; }

  // Continuous pixel coordinates of a world / map-frame position.
  cv::Point2d ToPixel(const Pose2& world) const { return MapToPixel(map_from_world_ * world); }
  cv::Point2d MapToPixel(const Pose2& map) const;
  cv::Point ToPixelRounded(const Pose2& world) const;
  // The map-frame point at the centre of pixel (col, row).
  Eigen::Vector2d MapPointAt(int col, int row) const;

 private:
  cv::Mat image_;
  double metres_per_pixel_ = 1;
  Pose2 world_from_map_, map_from_world_;
};

// How heat values become colour intensity: the square root of heat / peak,
// or log(heat / peak) over six decades below the peak (shows the tails).
enum class HeatScale { kSqrt, kLogSixDecades };

// Paints per-cell heat (cells_w x cells_h values, row-major, row 0 = the cells
// at the smallest map y, each cell_size_m wide from the map origin, as
// HistogramFilter::CellMaxima returns them) over the canvas as an inferno
// colour map whose opacity grows with the heat (zero heat leaves a pixel as
// drawn); dark (wall) pixels are never painted. Does nothing for empty sizes
// or when every value is 0.
void DrawCellHeat(const float* heat, int cells_w, int cells_h, double cell_size_m, HeatScale scale,
                  PlanCanvas* canvas);

}  // namespace floc::core

#endif  // FLOC_CORE_PLAN_CANVAS_H_
