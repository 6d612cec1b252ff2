#include "client/trajectory_png.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "core/file_util.h"
#include "core/image_io.h"
#include "core/plan_canvas.h"

namespace floc::client {

absl::Status WriteTrajectoryPng(const core::Floorplan& floorplan, const TrajectoryPlot& plot,
                                const std::string& path) {
  core::PlanCanvas canvas(floorplan, plot.max_side_px, /*upscale=*/false);
  cv::Mat& img = canvas.image();
  auto to_px = [&](const core::Pose2& world) { return canvas.ToPixel(world); };
  auto draw = [&](const std::vector<core::Pose2>& poses, const cv::Scalar& colour) {
    for (size_t i = 1; i < poses.size(); ++i) {
      cv::line(img, to_px(poses[i - 1]), to_px(poses[i]), colour, 2, cv::LINE_AA);
    }
    if (!poses.empty()) cv::circle(img, to_px(poses.front()), 6, colour, 2, cv::LINE_AA);
  };
  draw(plot.truth, cv::Scalar(40, 160, 40));
  std::vector<core::Pose2> tracked;
  for (size_t i = 0; i < plot.estimates.size(); ++i) {
    const bool t = i < plot.tracking.size() ? plot.tracking[i] : true;
    cv::circle(img, to_px(plot.estimates[i]), 2,
               t ? cv::Scalar(30, 30, 220) : cv::Scalar(0, 140, 255), cv::FILLED, cv::LINE_AA);
    if (t) tracked.push_back(plot.estimates[i]);
  }
  draw(tracked, cv::Scalar(30, 30, 220));
  cv::putText(img, "truth", {10, 20}, cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(40, 160, 40), 1);
  cv::putText(img, "estimate", {10, 40}, cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(30, 30, 220), 1);
  absl::StatusOr<std::string> png = core::EncodePng(img);
  if (!png.ok()) return png.status();
  return core::WriteFileAtomic(path, *png);
}

}  // namespace floc::client
