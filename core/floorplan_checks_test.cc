// The plausibility warnings on hand-made grids: each mistake the checks
// exist for fires its code, and a sound plan stays quiet.
#include "core/floorplan_checks.h"

#include <gtest/gtest.h>

#include <algorithm>

#include "core/testing/test_maps.h"

namespace floc::core {
namespace {

bool HasWarning(const PlausibilityReport& r, const std::string& code) {
  return std::any_of(r.warnings.begin(), r.warnings.end(),
                     [&](const FloorplanWarning& w) { return w.code == code; });
}

// A row of 6 rooms 3 m x 3 m along a 2 m corridor, with 0.9 m doors, at
// 0.05 m/px (walls 0.1 m), surrounded by unknown.
Floorplan Offices(double stated_resolution) {
  const double res = 0.05;
  const Floorplan fp = testing::MakeFloorplan(19.0, 6.0, res, [](double x, double y) {
    const bool outer = x < 0.5 || x > 18.5 || y < 0.5 || y > 5.5;
    if (outer) return x > 0.4 && x < 18.6 && y > 0.4 && y < 5.6;  // the outer wall ring
    if (y > 2.45 && y < 2.55) {  // corridor wall, doors at each room's centre
      const double in_room = std::fmod(x - 0.5, 3.0);
      return !(in_room > 1.05 && in_room < 1.95);
    }
    if (y > 2.5) {  // room dividers
      const double in_room = std::fmod(x - 0.5, 3.0);
      return in_room < 0.05 || in_room > 2.95;
    }
    return false;
  });
  // Outside the ring: unknown.
  std::vector<Occupancy> cells = fp.cells();
  for (int iy = 0; iy < fp.height(); ++iy)
    for (int ix = 0; ix < fp.width(); ++ix) {
      const double x = (ix + 0.5) * res, y = (iy + 0.5) * res;
      if (x < 0.4 || x > 18.6 || y < 0.4 || y > 5.6)
        cells[static_cast<size_t>(iy) * fp.width() + ix] = Occupancy::kUnknown;
    }
  auto out =
      Floorplan::FromOccupancy(fp.width(), fp.height(), stated_resolution, {}, std::move(cells));
  EXPECT_TRUE(out.ok());
  return std::move(*out);
}

TEST(FloorplanChecksTest, ASoundPlanIsQuietAndItsDoorsGiveItsScale) {
  const PlausibilityReport r = CheckPlausibility(Offices(0.05));
  EXPECT_EQ(r.openings, 6);
  EXPECT_NEAR(r.median_opening_m, 0.9, 0.06);
  EXPECT_NEAR(r.estimated_resolution_m, 0.05, 0.004);
  for (const FloorplanWarning& w : r.warnings) ADD_FAILURE() << w.code << ": " << w.message;
}

TEST(FloorplanChecksTest, AWrongResolutionWarnsWithTheEstimate) {
  const PlausibilityReport r = CheckPlausibility(Offices(0.07));
  EXPECT_TRUE(HasWarning(r, "scale_mismatch"));
  EXPECT_NEAR(r.estimated_resolution_m, 0.05, 0.004);
}

TEST(FloorplanChecksTest, InvertedPolarityAndFreeBordersWarn) {
  // Everything free but one wall: a sheet read with the wrong polarity or
  // margins that count as free.
  const Floorplan open =
      testing::MakeFloorplan(10, 10, 0.05, [](double x, double) { return x > 4.9 && x < 5.1; });
  const PlausibilityReport r = CheckPlausibility(open);
  EXPECT_TRUE(HasWarning(r, "free_fraction_high"));
  EXPECT_TRUE(HasWarning(r, "free_touches_border"));
  EXPECT_TRUE(HasWarning(r, "few_openings"));
  // Almost nothing free.
  const Floorplan closed = testing::MakeFloorplan(
      10, 10, 0.05, [](double x, double y) { return !(x > 4 && x < 4.5 && y > 4 && y < 4.5); });
  EXPECT_TRUE(HasWarning(CheckPlausibility(closed), "free_fraction_low"));
}

TEST(FloorplanChecksTest, ImplausibleExtentsWarn) {
  // The same grid at 0.001 m/px (an F3Loc map read at the wrong scale) and
  // at 1 m/px.
  const Floorplan room = testing::MakeSingleRoom(6, 4, 0.05);
  auto tiny = Floorplan::FromImage(room.ToImage(), 0.001, {}, true);
  auto huge = Floorplan::FromImage(room.ToImage(), 5.0, {}, true);
  ASSERT_TRUE(tiny.ok() && huge.ok());
  EXPECT_TRUE(HasWarning(CheckPlausibility(*tiny), "extent_small"));
  EXPECT_TRUE(HasWarning(CheckPlausibility(*huge), "extent_large"));
}

}  // namespace
}  // namespace floc::core
