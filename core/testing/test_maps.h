// Small hand-made floorplans for core tests (map frame = world frame unless
// stated). Metres; x right, y up.
#ifndef FLOC_CORE_TESTING_TEST_MAPS_H_
#define FLOC_CORE_TESTING_TEST_MAPS_H_

#include <functional>

#include "core/floorplan.h"

namespace floc::core::testing {

// A floorplan 'w_m' x 'h_m' at 'res' whose pixel (ix, iy) is occupied when
// 'occupied(x, y)' holds at its centre (map-frame metres).
Floorplan MakeFloorplan(double w_m, double h_m, double res,
                        const std::function<bool(double, double)>& occupied,
                        const Pose2& world_from_map = {});

// One rectangular room: 'w_m' x 'h_m' of free space inside 0.1 m walls, plus
// an off-centre pillar so that the room has no symmetry.
Floorplan MakeSingleRoom(double w_m = 6.0, double h_m = 4.0, double res = 0.02);

// Three rooms and a corridor (14 m x 9 m) joined by doors, with pillars and
// alcoves so that no two places look alike.
Floorplan MakeMultiRoom(double res = 0.02);

// Random axis-aligned boxes in a walled square (fixed seed).
Floorplan MakeRandomBoxes(double size_m, double res, int num_boxes, uint32_t seed);

}  // namespace floc::core::testing

#endif  // FLOC_CORE_TESTING_TEST_MAPS_H_
