// Wall crossing. The walk from cell (x, y) visits floor(x + 0.5 + k u):
// for integer x that is x + floor(0.5 + k u), so each slice computes the
// walk's distinct cell offsets once and every massive wall cell then costs
// a few integer additions instead of a floating-point walk; and only wall
// cells near free space are visited (the box's list, shared by its slices).
#include "core/wall_crossing.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <vector>

namespace floc::core {
namespace {

// One cell of the walk: its offset from the start and the first half-step
// k (1-based) that reaches it.
struct WalkCell {
  int dx = 0, dy = 0, k = 0;
  int64_t offset = 0;  // dy * bw + dx
};

// The distinct cells the walk in direction sign * (ux, uy) visits within
// max_span half-steps, in order, without the start cell itself (never free
// when walked from). A straight walk never returns to a cell it left, so
// dropping consecutive repeats leaves each cell once.
std::vector<WalkCell> Walk(double ux, double uy, int sign, int max_span, int bw) {
  std::vector<WalkCell> cells;
  int last_dx = 0, last_dy = 0;
  for (int k = 1; k <= max_span; ++k) {
    const int dx = static_cast<int>(std::floor(0.5 + sign * k * ux));
    const int dy = static_cast<int>(std::floor(0.5 + sign * k * uy));
    if (dx == last_dx && dy == last_dy) continue;
    last_dx = dx;
    last_dy = dy;
    cells.push_back({dx, dy, k, static_cast<int64_t>(dy) * bw + dx});
  }
  return cells;
}

// The half-steps to the first free cell of 'walk' from (x, y), at most
// max_k, or 0 when there is none (or the walk leaves the slice first);
// *at receives its index.
inline int FirstFree(const std::vector<WalkCell>& walk, const uint8_t* free, int bw, int bh, int x,
                     int y, int64_t c, int max_k, int64_t* at) {
  for (const WalkCell& w : walk) {
    if (w.k > max_k) return 0;
    const int tx = x + w.dx, ty = y + w.dy;
    if (tx < 0 || ty < 0 || tx >= bw || ty >= bh) return 0;
    if (free[c + w.offset]) {
      *at = c + w.offset;
      return w.k;
    }
  }
  return 0;
}

}  // namespace

std::vector<int32_t> WallCrossingSources(const uint8_t* free, int bw, int bh, double max_cells) {
  std::vector<int32_t> sources;
  if (bw <= 0 || bh <= 0) return sources;
  // The walk reaches at most max_span / 2 <= max_cells + 1 cells from its
  // start, plus one for the floor(): a free cell it can find lies within
  // max_cells + 2 cells on both axes.
  const int reach = static_cast<int>(std::ceil(max_cells)) + 2;
  const cv::Mat mask(bh, bw, CV_8U, const_cast<uint8_t*>(free));
  cv::Mat near_free;
  cv::dilate(mask, near_free, cv::Mat::ones(2 * reach + 1, 2 * reach + 1, CV_8U), cv::Point(-1, -1),
             1, cv::BORDER_CONSTANT, cv::Scalar(0));
  for (int y = 0; y < bh; ++y) {
    const uint8_t* f = free + static_cast<int64_t>(y) * bw;
    const uint8_t* n = near_free.ptr<uint8_t>(y);
    for (int x = 0; x < bw; ++x) {
      if (!f[x] && n[x]) sources.push_back(y * bw + x);
    }
  }
  return sources;
}

void CarryThroughWalls(float* slice, const uint8_t* free, int bw, int bh,
                       const std::vector<int32_t>& sources, double sx, double sy, float share,
                       double max_cells) {
  const double len = std::hypot(sx, sy);
  if (!(len > 1e-6)) return;  // no direction: mass that blurred into a wall crossed nothing
  const double ux = 0.5 * sx / len, uy = 0.5 * sy / len;
  const int max_span = static_cast<int>(std::floor(2 * (max_cells + 1)));  // half cells
  const std::vector<WalkCell> ahead = Walk(ux, uy, +1, max_span, bw);
  const std::vector<WalkCell> behind = Walk(ux, uy, -1, max_span, bw);
  for (const int32_t c : sources) {
    if (!(slice[c] > 0)) continue;
    const int x = c % bw, y = c / bw;
    int64_t to = 0, from = 0;
    const int k_ahead = FirstFree(ahead, free, bw, bh, x, y, c, max_span, &to);
    if (k_ahead == 0) continue;
    if (FirstFree(behind, free, bw, bh, x, y, c, max_span - k_ahead, &from) == 0) continue;
    slice[to] += share * slice[c];
  }
}

}  // namespace floc::core
