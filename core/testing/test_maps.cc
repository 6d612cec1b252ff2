#include "core/testing/test_maps.h"

#include <cmath>
#include <random>
#include <vector>

namespace floc::core::testing {
namespace {

bool InBox(double x, double y, double x0, double y0, double x1, double y1) {
  return x >= x0 && x < x1 && y >= y0 && y < y1;
}

}  // namespace

Floorplan MakeFloorplan(double w_m, double h_m, double res,
                        const std::function<bool(double, double)>& occupied,
                        const Pose2& world_from_map) {
  const int w = static_cast<int>(std::lround(w_m / res));
  const int h = static_cast<int>(std::lround(h_m / res));
  std::vector<Occupancy> cells(static_cast<size_t>(w) * h);
  for (int iy = 0; iy < h; ++iy) {
    for (int ix = 0; ix < w; ++ix) {
      cells[static_cast<size_t>(iy) * w + ix] =
          occupied((ix + 0.5) * res, (iy + 0.5) * res) ? Occupancy::kOccupied : Occupancy::kFree;
    }
  }
  return *Floorplan::FromOccupancy(w, h, res, world_from_map, std::move(cells));
}

Floorplan MakeSingleRoom(double w_m, double h_m, double res) {
  const double t = 0.1;
  return MakeFloorplan(w_m + 2 * t, h_m + 2 * t, res, [=](double x, double y) {
    const bool wall = x < t || y < t || x >= w_m + t || y >= h_m + t;
    const bool pillar =
        InBox(x, y, t + 0.7 * w_m, t + 0.25 * h_m, t + 0.7 * w_m + 0.3, t + 0.25 * h_m + 0.5);
    return wall || pillar;
  });
}

Floorplan MakeMultiRoom(double res) {
  // Outer 14 x 9. Corridor along y in [4, 5.5]. Rooms: A (0..6, 0..4),
  // B (6..14, 0..4), C (0..9, 5.5..9), D (9..14, 5.5..9).
  return MakeFloorplan(14.0, 9.0, res, [](double x, double y) {
    const double t = 0.1;
    bool wall = x < t || y < t || x >= 14 - t || y >= 9 - t;
    // Horizontal walls around the corridor with doors.
    if (std::abs(y - 4.0) < t / 2 &&
        !(InBox(x, y, 2.0, 3.0, 3.0, 5.0) || InBox(x, y, 10.0, 3.0, 11.2, 5.0))) {
      wall = true;
    }
    if (std::abs(y - 5.5) < t / 2 &&
        !(InBox(x, y, 4.0, 5.0, 5.0, 6.0) || InBox(x, y, 12.0, 5.0, 12.9, 6.0))) {
      wall = true;
    }
    // Vertical walls between rooms (with a door between A and B).
    if (std::abs(x - 6.0) < t / 2 && y < 4.0 && !InBox(x, y, 5.0, 1.0, 7.0, 1.9)) wall = true;
    if (std::abs(x - 9.0) < t / 2 && y > 5.5) wall = true;
    // Pillars and an alcove make the layout asymmetric.
    wall |= InBox(x, y, 1.5, 1.0, 1.9, 1.4);
    wall |= InBox(x, y, 8.0, 2.2, 9.0, 2.5);
    wall |= InBox(x, y, 3.0, 7.0, 3.3, 8.2);
    wall |= InBox(x, y, 11.0, 7.5, 11.4, 7.9);
    wall |= InBox(x, y, 13.0, 4.0, 14.0, 4.6);
    wall |= InBox(x, y, 7.0, 4.0, 7.25, 4.3);  // a column in the corridor
    wall |= InBox(x, y, 5.2, 5.25, 5.6, 5.5);  // and a cabinet opposite
    return wall;
  });
}

Floorplan MakeRandomBoxes(double size_m, double res, int num_boxes, uint32_t seed) {
  std::mt19937 rng(seed);
  struct Box {
    double x0, y0, x1, y1;
  };
  std::vector<Box> boxes;
  for (int i = 0; i < num_boxes; ++i) {
    const double x = (rng() % 10000) / 10000.0 * size_m;
    const double y = (rng() % 10000) / 10000.0 * size_m;
    const double w = 0.05 + (rng() % 10000) / 10000.0 * 0.15 * size_m;
    const double h = 0.05 + (rng() % 10000) / 10000.0 * 0.15 * size_m;
    boxes.push_back({x, y, x + w, y + h});
  }
  return MakeFloorplan(size_m, size_m, res, [&](double x, double y) {
    if (x < 0.1 || y < 0.1 || x > size_m - 0.1 || y > size_m - 0.1) return true;
    for (const Box& b : boxes) {
      if (InBox(x, y, b.x0, b.y0, b.x1, b.y1)) return true;
    }
    return false;
  });
}

}  // namespace floc::core::testing
