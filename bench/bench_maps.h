// Floorplans for benchmarks: an office-like grid of rooms (5 m x 4 m rooms,
// 0.15 m walls, 1 m doors, 2 m corridors every third row) of a given size,
// at 0.05 m per pixel, and a procedural terminal floor. Map frame = world frame; metres, x right, y
// up.
#ifndef FLOC_BENCH_BENCH_MAPS_H_
#define FLOC_BENCH_BENCH_MAPS_H_

#include "core/floorplan.h"

namespace floc::bench {

core::Floorplan MakeOfficeGrid(double size_m, double resolution_m = 0.05);

// A floc-synth terminal floor (issue 14's very large building: concourses,
// offices, shops and halls; seed 3 gives 180 m x 151 m, 97 % free) at 0.05 m per
// pixel, outside the footprint unknown, re-anchored so that the map frame is
// the world frame (like the office grids).
core::Floorplan MakeTerminalFloor();

}  // namespace floc::bench

#endif  // FLOC_BENCH_BENCH_MAPS_H_
