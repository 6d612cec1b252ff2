// PNG plots drawn with OpenCV (no plotting library in Debian's C++ stack
// fits): line charts, trajectories over the floorplan, posterior heatmaps.
// Images are BGR CV_8UC3; floorplan images have row 0 at the top.
// Frames: trajectories and snapshots as in eval/runner.h (WORLD / MAP frame).
// Thread-safety: pure functions.
#ifndef FLOC_EVAL_PLOTS_H_
#define FLOC_EVAL_PLOTS_H_

#include <opencv2/core/mat.hpp>
#include <string>
#include <vector>

#include "core/floorplan.h"
#include "eval/runner.h"

namespace floc::eval {

struct PlotSeries {
  std::string label;
  std::vector<double> x, y;
};
// A line chart on a white 900x560 canvas (BGR, CV_8UC3) with axes, ticks,
// title and legend. Axis ranges are fixed by the caller.
cv::Mat LinePlot(const std::string& title, const std::string& x_label, const std::string& y_label,
                 const std::vector<PlotSeries>& series, double x_min, double x_max, double y_min,
                 double y_max);

// The floorplan with ground-truth (green) and estimated (red) trajectories.
cv::Mat TrajectoryPlot(const core::Floorplan& floorplan, const std::vector<SegmentRecord>& segments,
                       const std::string& title);

// Tiles of the posterior (max over heading, log scale) over the floorplan,
// ground truth as a white arrow and the estimate as a cyan cross.
cv::Mat HeatmapSequencePlot(const core::Floorplan& floorplan,
                            const std::vector<HeatmapSnapshot>& snapshots,
                            const std::string& title);

}  // namespace floc::eval

#endif  // FLOC_EVAL_PLOTS_H_
