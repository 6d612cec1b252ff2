// The wall-crossing step of the histogram filter's motion update
// (WallCrossingOptions in filter.h): mass that a step pushed into a thin plan
// wall continues to the free cell behind it.
// Frames and units: one heading slice of a belief box, row-major cells
// (x right, y up in the map frame); steps and thicknesses in cells.
// Thread-safety: a pure function of its arguments; concurrent calls on
// different slices are safe.
#ifndef FLOC_CORE_WALL_CROSSING_H_
#define FLOC_CORE_WALL_CROSSING_H_

#include <cstdint>
#include <vector>

namespace floc::core {

// The cells CarryThroughWalls may carry from: the non-free cells of the
// bh x bw mask with a free cell within max_cells + 2 cells (Chebyshev) of
// them, in row-major order. Depends on the mask only, so one list serves
// every heading slice of a box.
std::vector<int32_t> WallCrossingSources(const uint8_t* free, int bw, int bh, double max_cells);

// For every cell of 'sources' (WallCrossingSources of the same mask and
// max_cells) that holds mass, adds
// 'share' of that mass to the first free cell along the step direction
// (sx, sy) (cells), when the wall there is at most 'max_cells' thick along
// that direction: the last free cell behind and the first ahead are at most
// 2 (max_cells + 1) half-cell steps apart. The walk advances in half-cell
// steps (cell floor(x + 0.5 + k ux) for step k of a half-cell unit vector u)
// so that a diagonal wall one cell thick is not skipped; a walk that leaves
// the slice finds nothing. The source cells are left as they are (the caller
// clears non-free cells). A zero step direction carries nothing.
// The result is what a scan of every non-free cell of the slice would give:
// cells outside 'sources' have no free cell within reach of the walk.
// Cost: a few integer lookups per source cell (the walk's cell offsets are
// the same for every cell of a slice).
void CarryThroughWalls(float* slice, const uint8_t* free, int bw, int bh,
                       const std::vector<int32_t>& sources, double sx, double sy, float share,
                       double max_cells);

}  // namespace floc::core

#endif  // FLOC_CORE_WALL_CROSSING_H_
