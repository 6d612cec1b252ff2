#include "bench/bench_maps.h"

#include <cmath>
#include <vector>

#include "sim/building.h"

namespace floc::bench {

core::Floorplan MakeOfficeGrid(double size_m, double res) {
  const int n = static_cast<int>(std::lround(size_m / res));
  std::vector<core::Occupancy> cells(static_cast<size_t>(n) * n, core::Occupancy::kFree);
  const double wall = 0.15, room_w = 5.0, room_h = 4.0, door = 1.0;
  for (int iy = 0; iy < n; ++iy) {
    for (int ix = 0; ix < n; ++ix) {
      const double x = (ix + 0.5) * res, y = (iy + 0.5) * res;
      bool occ = x < wall || y < wall || x > size_m - wall || y > size_m - wall;
      const double rx = std::fmod(x, room_w), ry = std::fmod(y, room_h);
      const int row = static_cast<int>(y / room_h);
      const bool corridor_row = row % 3 == 2;
      // Vertical walls between rooms, each with a door near the bottom.
      if (!corridor_row && rx < wall && !(ry > 1.0 && ry < 1.0 + door)) occ = true;
      // Horizontal walls, with a door in every room; corridors have none.
      if (ry < wall && !(rx > 2.0 && rx < 2.0 + door)) occ = true;
      // A pillar in some rooms breaks the symmetry.
      const int col = static_cast<int>(x / room_w);
      if ((row * 7 + col * 3) % 5 == 0 && std::abs(rx - 3.5) < 0.2 && std::abs(ry - 2.5) < 0.2) {
        occ = true;
      }
      if (occ) cells[static_cast<size_t>(iy) * n + ix] = core::Occupancy::kOccupied;
    }
  }
  return *core::Floorplan::FromOccupancy(n, n, res, {}, std::move(cells));
}

core::Floorplan MakeTerminalFloor() {
  sim::BuildingOptions options;
  options.min_size_m = 150;
  options.max_size_m = 200;
  const sim::Building building = *sim::GenerateBuilding(3, sim::BuildingStyle::kTerminal, options);
  const core::Floorplan raster = *sim::RasterizeBuilding(building, 0.05);
  std::vector<core::Occupancy> cells = raster.cells();
  return *core::Floorplan::FromOccupancy(raster.width(), raster.height(), raster.resolution(),
                                         core::Pose2{}, std::move(cells));
}

}  // namespace floc::bench
