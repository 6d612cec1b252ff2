// Draws trajectories over a floorplan and writes a PNG: the map in grey,
// ground truth in green, estimates in red (dots coloured by status: red
// while not tracking), start marked with a circle.
// Frames: trajectories are in the floorplan WORLD frame (metres, x right,
// y up); the image has row 0 at the top.
// Thread-safety: free functions, reentrant.
#ifndef FLOC_CLIENT_TRAJECTORY_PNG_H_
#define FLOC_CLIENT_TRAJECTORY_PNG_H_

#include <string>
#include <vector>

#include "absl/status/status.h"
#include "core/floorplan.h"
#include "core/geometry.h"

namespace floc::client {

struct TrajectoryPlot {
  std::vector<core::Pose2> truth;  // may be empty
  std::vector<core::Pose2> estimates;
  std::vector<bool> tracking;  // per estimate (optional)
  int max_side_px = 1200;
};

absl::Status WriteTrajectoryPng(const core::Floorplan& floorplan, const TrajectoryPlot& plot,
                                const std::string& path);

}  // namespace floc::client

#endif  // FLOC_CLIENT_TRAJECTORY_PNG_H_
