// Exact pixel traversal (Amanatides-Woo) of a ray over an occupancy grid:
// the one implementation behind CastRay (plain traversal, raymap.cc) and
// RayCaster (sphere tracing that finishes with this traversal).
//
// Units: pixels. The ray starts at (px, py) (pixel (ix, iy) covers
// [ix, ix + 1) x [iy, iy + 1)) and runs along the unit direction (dx, dy);
// axis directions must have exact zero components. A ray passing exactly
// through a pixel corner hits when either side pixel is occupied, so it
// cannot leak through walls whose pixels meet diagonally.
// Thread-safety: a pure function of its arguments.
#ifndef FLOC_CORE_PIXEL_TRAVERSAL_H_
#define FLOC_CORE_PIXEL_TRAVERSAL_H_

#include <cmath>
#include <limits>

namespace floc::core {

// Distance t (pixels along the ray) where it enters its first occupied
// pixel: 0 when the start pixel is occupied, 't_limit' when no hit lies
// within it. Visits at most 'max_cells' pixels; when that budget runs out
// first it returns -1 and sets '*resume_t' (non-null then) to the distance of
// the last pixel entered, from which a caller may resume. 'occupied(ix, iy)'
// must be true outside the grid.
template <typename OccupiedFn>
double TraversePixels(double px, double py, double dx, double dy, double t_limit, int max_cells,
                      const OccupiedFn& occupied, double* resume_t = nullptr) {
  int ix = static_cast<int>(std::floor(px));
  int iy = static_cast<int>(std::floor(py));
  if (occupied(ix, iy)) return 0.0;
  const int step_x = dx > 0 ? 1 : -1;
  const int step_y = dy > 0 ? 1 : -1;
  constexpr double kInf = std::numeric_limits<double>::infinity();
  const double t_delta_x = dx != 0 ? std::abs(1.0 / dx) : kInf;
  const double t_delta_y = dy != 0 ? std::abs(1.0 / dy) : kInf;
  double t_max_x = dx > 0 ? (ix + 1 - px) * t_delta_x : dx < 0 ? (px - ix) * t_delta_x : kInf;
  double t_max_y = dy > 0 ? (iy + 1 - py) * t_delta_y : dy < 0 ? (py - iy) * t_delta_y : kInf;
  for (int visited = 0; visited < max_cells; ++visited) {
    double t;
    if (dx != 0 && dy != 0 && std::abs(t_max_x - t_max_y) <= 1e-9 * (1.0 + t_max_x)) {
      t = t_max_x;  // through a pixel corner
      if (t > t_limit) return t_limit;
      if (occupied(ix + step_x, iy) || occupied(ix, iy + step_y)) return t;
      ix += step_x;
      iy += step_y;
      t_max_x += t_delta_x;
      t_max_y += t_delta_y;
    } else if (t_max_x < t_max_y) {
      t = t_max_x;
      ix += step_x;
      t_max_x += t_delta_x;
    } else {
      t = t_max_y;
      iy += step_y;
      t_max_y += t_delta_y;
    }
    if (t > t_limit) return t_limit;
    if (occupied(ix, iy)) return t;
    if (resume_t != nullptr) *resume_t = t;
  }
  return -1.0;
}

}  // namespace floc::core

#endif  // FLOC_CORE_PIXEL_TRAVERSAL_H_
