// RayCaster against the plain traversal (CastRay), and CastMany against
// Cast, on maps with many walls. Frames: map frame, metres, radians.
#include "core/ray_caster.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "core/raymap.h"
#include "core/testing/test_maps.h"

namespace floc::core {
namespace {

TEST(RayCasterTest, AgreesWithPlainTraversalAndCastManyIsBitForBitCast) {
  const Floorplan map = testing::MakeRandomBoxes(12.0, 0.05, 40, /*seed=*/7);
  const RayCaster caster = *RayCaster::Create(map);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> pos(0.0, 12.0), yaw(-M_PI, M_PI);
  int compared = 0;
  for (int trial = 0; trial < 300; ++trial) {
    const Eigen::Vector2d p(pos(rng), pos(rng));
    // Fans of every size around the 8-ray lanes, with axis headings (exact
    // zero components) among them.
    const int n = 1 + trial % 21;
    std::vector<double> headings(n);
    for (int i = 0; i < n; ++i) headings[i] = i % 5 == 0 ? (i / 5) * M_PI / 2 : yaw(rng);
    std::vector<double> many(n, -1.0);
    caster.CastMany(p, headings.data(), n, 8.0, many.data());
    for (int i = 0; i < n; ++i) {
      const double one = caster.Cast(p, headings[i], 8.0);
      ASSERT_EQ(many[i], one) << "trial " << trial << " ray " << i;
      EXPECT_NEAR(one, CastRay(map, p, headings[i], 8.0), 1e-6) << "trial " << trial;
      ++compared;
    }
  }
  EXPECT_GT(compared, 3000);
  // Out of range and outside the map.
  double out[2];
  const double far[2] = {0.0, M_PI};
  caster.CastMany(Eigen::Vector2d(-1.0, -1.0), far, 2, 8.0, out);
  EXPECT_EQ(out[0], caster.Cast(Eigen::Vector2d(-1.0, -1.0), 0.0, 8.0));
}

}  // namespace
}  // namespace floc::core
