#include "server/posterior.h"

#include <algorithm>

#include "core/image_io.h"
#include "core/plan_canvas.h"

namespace floc::server {

absl::StatusOr<PosteriorImage> RenderPosterior(const core::Floorplan& floorplan,
                                               const core::RayTable& table,
                                               const std::vector<float>& cell_maxima,
                                               int max_side_px) {
  if (cell_maxima.size() != static_cast<size_t>(table.width()) * table.height()) {
    return absl::InternalError("belief does not match the grid");
  }
  core::PlanCanvas canvas(floorplan, std::max(16, max_side_px), /*upscale=*/false);
  core::DrawCellHeat(cell_maxima.data(), table.width(), table.height(), table.cell_size(),
                     core::HeatScale::kSqrt, &canvas);
  absl::StatusOr<std::string> png = core::EncodePng(canvas.image());
  if (!png.ok()) return png.status();
  PosteriorImage out;
  out.png = std::move(*png);
  out.width_px = canvas.width();
  out.height_px = canvas.height();
  out.metres_per_pixel = canvas.metres_per_pixel();
  out.world_from_image_bottom_left = canvas.world_from_image_bottom_left();
  return out;
}

}  // namespace floc::server
