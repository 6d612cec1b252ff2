#include "core/wall_crossing.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

namespace floc::core {
namespace {

// The rule as CarryThroughWalls's contract states it, walked in floating
// point from every cell: the reference the offset tables must reproduce.
void ReferenceCarry(float* slice, const uint8_t* free, int bw, int bh, double sx, double sy,
                    float share, double max_cells) {
  const double len = std::hypot(sx, sy);
  if (!(len > 1e-6)) return;
  const double ux = 0.5 * sx / len, uy = 0.5 * sy / len;
  const int max_span = static_cast<int>(std::floor(2 * (max_cells + 1)));
  auto first_free = [&](int x, int y, int sign, int* at) {
    for (int k = 1; k <= max_span; ++k) {
      const int tx = static_cast<int>(std::floor(x + 0.5 + sign * k * ux));
      const int ty = static_cast<int>(std::floor(y + 0.5 + sign * k * uy));
      if (tx < 0 || ty < 0 || tx >= bw || ty >= bh) return 0;
      if (free[ty * bw + tx]) {
        *at = ty * bw + tx;
        return k;
      }
    }
    return 0;
  };
  for (int y = 0; y < bh; ++y) {
    for (int x = 0; x < bw; ++x) {
      const int c = y * bw + x;
      if (free[c] || !(slice[c] > 0)) continue;
      int ahead = 0, behind = 0;
      const int k_ahead = first_free(x, y, +1, &ahead);
      if (k_ahead == 0) continue;
      const int k_behind = first_free(x, y, -1, &behind);
      if (k_behind == 0 || k_ahead + k_behind > max_span) continue;
      slice[ahead] += share * slice[c];
    }
  }
}

// A bw x bh slice of free space crossed by random straight walls 1-6 cells
// thick at random angles, with mass on every cell (walls included, as after
// a blur) but for a few empty ones.
struct Slice {
  int bw = 0, bh = 0;
  std::vector<uint8_t> free;
  std::vector<float> mass;
};

Slice RandomSlice(std::mt19937& rng, int bw, int bh) {
  Slice s{bw, bh, std::vector<uint8_t>(bw * bh, 1), std::vector<float>(bw * bh)};
  std::uniform_real_distribution<double> u(0, 1);
  for (int wall = 0; wall < 6; ++wall) {
    const double cx = u(rng) * bw, cy = u(rng) * bh, angle = u(rng) * M_PI;
    const double half = 0.5 * (1 + std::floor(u(rng) * 6));
    for (int y = 0; y < bh; ++y) {
      for (int x = 0; x < bw; ++x) {
        const double d = (x + 0.5 - cx) * std::sin(angle) - (y + 0.5 - cy) * std::cos(angle);
        if (std::abs(d) < half) s.free[y * bw + x] = 0;
      }
    }
  }
  for (float& m : s.mass) m = u(rng) < 0.05 ? 0.0f : static_cast<float>(u(rng));
  return s;
}

TEST(WallCrossingTest, OffsetTablesMatchTheFloatingPointWalkFromEveryCell) {
  std::mt19937 rng(20261225);
  std::uniform_real_distribution<double> u(-1, 1);
  int carried = 0;
  for (int trial = 0; trial < 60; ++trial) {
    const Slice s = RandomSlice(rng, 37 + trial % 5, 29 + trial % 7);
    // Random steps, the axes and the diagonals (where floor() sits on
    // half-cell boundaries), and a wall limit from 1 to 6 cells.
    double sx = 3 * u(rng), sy = 3 * u(rng);
    if (trial % 6 == 0) sx = 0;
    if (trial % 6 == 1) sy = 0;
    if (trial % 6 == 2) sy = sx;
    if (trial % 6 == 3) sy = -sx;
    const double max_cells = 1 + (trial % 6) * 0.9;
    std::vector<float> fast = s.mass, reference = s.mass;
    const std::vector<int32_t> sources = WallCrossingSources(s.free.data(), s.bw, s.bh, max_cells);
    CarryThroughWalls(fast.data(), s.free.data(), s.bw, s.bh, sources, sx, sy, 0.3f, max_cells);
    ReferenceCarry(reference.data(), s.free.data(), s.bw, s.bh, sx, sy, 0.3f, max_cells);
    for (size_t i = 0; i < fast.size(); ++i) {
      ASSERT_EQ(fast[i], reference[i]) << "trial " << trial << " cell " << i;
      if (fast[i] != s.mass[i]) ++carried;
    }
  }
  EXPECT_GT(carried, 1000);  // the slices do carry mass, so the comparison means something
}

TEST(WallCrossingTest, SourcesAreTheWallCellsNearFreeSpace) {
  // Free columns 0-1 of a 20-cell row; walls from column 2 on.
  const int bw = 20, bh = 1;
  std::vector<uint8_t> free(bw, 0);
  free[0] = free[1] = 1;
  // max_cells 1.5: reach ceil(1.5) + 2 = 4 cells, so wall columns 2-5.
  EXPECT_EQ(WallCrossingSources(free.data(), bw, bh, 1.5), (std::vector<int32_t>{2, 3, 4, 5}));
  EXPECT_TRUE(WallCrossingSources(free.data(), 0, 0, 1.5).empty());
}

TEST(WallCrossingTest, NothingCrossesWithoutADirectionOrThroughAThickWall) {
  // Free columns 0-3 and 8-11, a wall of columns 4-7 (4 cells thick).
  const int bw = 12, bh = 3;
  std::vector<uint8_t> free(bw * bh, 1);
  for (int y = 0; y < bh; ++y) {
    for (int x = 4; x < 8; ++x) free[y * bw + x] = 0;
  }
  std::vector<float> mass(bw * bh, 1.0f);
  std::vector<float> before = mass;
  const std::vector<int32_t> sources = WallCrossingSources(free.data(), bw, bh, 4);
  EXPECT_EQ(sources.size(), 4u * bh);
  CarryThroughWalls(mass.data(), free.data(), bw, bh, sources, 0, 0, 0.5f, 10);
  EXPECT_EQ(mass, before);
  CarryThroughWalls(mass.data(), free.data(), bw, bh, sources, 1, 0, 0.5f, 3);  // 4 cells > 3
  EXPECT_EQ(mass, before);
  CarryThroughWalls(mass.data(), free.data(), bw, bh, sources, 1, 0, 0.5f, 4);
  // Each row's four wall cells send half their mass to column 8.
  for (int y = 0; y < bh; ++y) EXPECT_FLOAT_EQ(mass[y * bw + 8], 1.0f + 4 * 0.5f);
  EXPECT_FLOAT_EQ(mass[7], 1.0f);  // sources are left for the caller to clear
}

}  // namespace
}  // namespace floc::core
