// A session's belief drawn over its floorplan: the GetPosterior image.
//
// Frames: the image's bottom-left corner sits at world_from_image_bottom_left
// (metres, radians; world x right, y up, yaw CCW from +x); one pixel is
// metres_per_pixel on a side.
// Thread-safety: a pure function of its arguments.
#ifndef FLOC_SERVER_POSTERIOR_H_
#define FLOC_SERVER_POSTERIOR_H_

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/floorplan.h"
#include "core/geometry.h"
#include "core/raymap.h"

namespace floc::server {

struct PosteriorImage {
  std::string png;
  int width_px = 0, height_px = 0;
  double metres_per_pixel = 0;
  core::Pose2 world_from_image_bottom_left;
};

// 'cell_maxima': the belief's maximum over headings for every cell of
// 'table' (row-major, table.width() x table.height(); see
// HistogramFilter::CellMaxima), drawn as a heat map over 'floorplan' with
// the longest side at most 'max_side_px' (at least 16). InternalError when
// the sizes disagree.
absl::StatusOr<PosteriorImage> RenderPosterior(const core::Floorplan& floorplan,
                                               const core::RayTable& table,
                                               const std::vector<float>& cell_maxima,
                                               int max_side_px);

}  // namespace floc::server

#endif  // FLOC_SERVER_POSTERIOR_H_
