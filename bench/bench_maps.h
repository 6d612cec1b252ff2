// Floorplans for benchmarks: an office-like grid of rooms (5 m x 4 m rooms,
// 0.15 m walls, 1 m doors, 2 m corridors every third row) of a given size,
// at 0.05 m per pixel. Map frame = world frame; metres, x right, y up.
#ifndef FLOC_BENCH_BENCH_MAPS_H_
#define FLOC_BENCH_BENCH_MAPS_H_

#include "core/floorplan.h"

namespace floc::bench {

core::Floorplan MakeOfficeGrid(double size_m, double resolution_m = 0.05);

}  // namespace floc::bench

#endif  // FLOC_BENCH_BENCH_MAPS_H_
