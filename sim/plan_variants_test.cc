// Raw drawings of floc-synth buildings through core's import, and the
// plausibility checks on true and mis-scaled plans.
#include "sim/plan_variants.h"

#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/drawing_import.h"
#include "core/floorplan_checks.h"

namespace floc::sim {
namespace {

constexpr BuildingStyle kStyles[] = {BuildingStyle::kApartment, BuildingStyle::kOffice,
                                     BuildingStyle::kHall, BuildingStyle::kMall};

struct Agreement {
  double wall_iou = 0, free_iou = 0;
};

// Compares 'got' with 'truth' cell by cell in the world frame: every cell of
// either grid is looked up in the other at its centre.
Agreement Compare(const core::Floorplan& truth, const core::Floorplan& got) {
  int64_t wall_and = 0, wall_or = 0, free_and = 0, free_or = 0;
  auto lookup = [](const core::Floorplan& fp, const core::Pose2& world) {
    const core::Pose2 m = fp.WorldToMap(world);
    const int ix = static_cast<int>(std::floor(m.x / fp.resolution()));
    const int iy = static_cast<int>(std::floor(m.y / fp.resolution()));
    return fp.InBounds(ix, iy) ? fp.at(ix, iy) : core::Occupancy::kUnknown;
  };
  auto count = [&](const core::Floorplan& a, const core::Floorplan& b, bool a_is_truth) {
    for (int iy = 0; iy < a.height(); ++iy) {
      for (int ix = 0; ix < a.width(); ++ix) {
        const core::Pose2 w =
            a.MapToWorld({(ix + 0.5) * a.resolution(), (iy + 0.5) * a.resolution(), 0});
        const core::Occupancy oa = a.at(ix, iy), ob = lookup(b, w);
        const core::Occupancy ot = a_is_truth ? oa : ob, og = a_is_truth ? ob : oa;
        // Each pair is counted from both grids; halves cancel in the ratio.
        wall_and += ot == core::Occupancy::kOccupied && og == core::Occupancy::kOccupied;
        wall_or += ot == core::Occupancy::kOccupied || og == core::Occupancy::kOccupied;
        free_and += ot == core::Occupancy::kFree && og == core::Occupancy::kFree;
        free_or += ot == core::Occupancy::kFree || og == core::Occupancy::kFree;
      }
    }
  };
  count(truth, got, true);
  count(got, truth, false);
  return {static_cast<double>(wall_and) / wall_or, static_cast<double>(free_and) / free_or};
}

// Wall extraction recovers the plan from a raw drawing with text, grid and
// dimension lines, hatching, door swings, grey partitions, a title block and
// a sheet frame: walls IoU >= 0.85 and free IoU >= 0.95 against the true
// plan at the drawing's resolution (the residue is stubs of thin lines
// touching walls, a pixel or two long).
TEST(PlanVariantsTest, RawDrawingImportRecoversThePlan) {
  for (BuildingStyle style : kStyles) {
    SCOPED_TRACE(BuildingStyleName(style));
    auto b = GenerateBuilding(7, style, {.min_size_m = 12, .max_size_m = 30});
    ASSERT_TRUE(b.ok()) << b.status();
    DrawingOptions dopt;
    auto drawing = RenderDrawing(*b, dopt);
    ASSERT_TRUE(drawing.ok()) << drawing.status();
    auto imported =
        core::ImportDrawing(drawing->sheet, drawing->resolution_m, drawing->world_from_sheet);
    ASSERT_TRUE(imported.ok()) << imported.status();
    auto truth = RasterizeBuilding(*b, dopt.resolution_m);
    ASSERT_TRUE(truth.ok());
    const Agreement a = Compare(*truth, imported->floorplan);
    EXPECT_GE(a.wall_iou, 0.85);
    EXPECT_GE(a.free_iou, 0.95);
    EXPECT_EQ(imported->report.wall_stroke_rule, "bimodal");
    EXPECT_EQ(imported->report.removed_frames, 1);
    // Cropped to the footprint: the margins, grid bubbles and the title
    // block are gone.
    EXPECT_LE(imported->floorplan.width_m(), b->bounds.width() + 2 * 0.5 + 0.1);
    EXPECT_LE(imported->floorplan.height_m(), b->bounds.height() + 2 * 0.5 + 0.1);
    // The same drawing loaded naively (ROS grey levels) is what the issue
    // saw: the sheet counts as free and the checks say so.
    auto naive = core::Floorplan::FromImage(drawing->sheet, drawing->resolution_m,
                                            drawing->world_from_sheet, true);
    ASSERT_TRUE(naive.ok());
    const core::PlausibilityReport naive_check = core::CheckPlausibility(*naive);
    bool warned = false;
    for (const auto& w : naive_check.warnings)
      warned |= w.code == "free_fraction_high" || w.code == "free_touches_border";
    EXPECT_TRUE(warned);
    const core::PlausibilityReport check = core::CheckPlausibility(imported->floorplan);
    for (const auto& w : check.warnings) {
      EXPECT_NE(w.code, "free_fraction_high") << w.message;
      EXPECT_NE(w.code, "free_touches_border") << w.message;
    }
  }
}

// A scanned sheet: blur, sensor noise, a grey paper tone and JPEG at
// quality 60. The automatic thresholds follow the paper level and the
// noise specks are too small to be walls.
TEST(PlanVariantsTest, ScannedJpegDrawingStillImports) {
  auto b = GenerateBuilding(11, BuildingStyle::kOffice, {.min_size_m = 12, .max_size_m = 25});
  ASSERT_TRUE(b.ok());
  auto drawing = RenderDrawing(*b, {});
  ASSERT_TRUE(drawing.ok());
  cv::Mat scan;
  cv::GaussianBlur(drawing->sheet, scan, {3, 3}, 0.8);
  scan.convertTo(scan, CV_32F, 220.0 / 255.0, 10.0);  // paper ~230, ink ~10
  cv::Mat noise(scan.size(), CV_32F);
  cv::RNG rng(3);
  rng.fill(noise, cv::RNG::NORMAL, 0.0, 12.0);
  scan += noise;
  scan.convertTo(scan, CV_8U);
  std::vector<uchar> jpeg;
  cv::imencode(".jpg", scan, jpeg, {cv::IMWRITE_JPEG_QUALITY, 60});
  const cv::Mat decoded = cv::imdecode(jpeg, cv::IMREAD_GRAYSCALE);
  auto imported = core::ImportDrawing(decoded, drawing->resolution_m, drawing->world_from_sheet);
  ASSERT_TRUE(imported.ok()) << imported.status();
  auto truth = RasterizeBuilding(*b, 0.02);
  ASSERT_TRUE(truth.ok());
  const Agreement a = Compare(*truth, imported->floorplan);
  EXPECT_GE(a.wall_iou, 0.8);
  EXPECT_GE(a.free_iou, 0.95);
  EXPECT_LT(imported->report.paper_level, 250);
}

// Without the clutter the import keeps the walls nearly exactly (interior
// 0.12 m and exterior 0.25 m walls are both walls: no split between them).
TEST(PlanVariantsTest, CleanDrawingImportIsNearlyExact) {
  auto b = GenerateBuilding(3, BuildingStyle::kOffice, {.min_size_m = 12, .max_size_m = 25});
  ASSERT_TRUE(b.ok());
  DrawingOptions dopt{.text = false,
                      .grid = false,
                      .dimensions = false,
                      .door_swings = false,
                      .hatching = false,
                      .title_block = false,
                      .frame = false};
  auto drawing = RenderDrawing(*b, dopt);
  ASSERT_TRUE(drawing.ok());
  auto imported =
      core::ImportDrawing(drawing->sheet, drawing->resolution_m, drawing->world_from_sheet);
  ASSERT_TRUE(imported.ok()) << imported.status();
  auto truth = RasterizeBuilding(*b, dopt.resolution_m);
  const Agreement a = Compare(*truth, imported->floorplan);
  // The residue is the one-pixel rounding of wall edges.
  EXPECT_GE(a.wall_iou, 0.95);
  EXPECT_GE(a.free_iou, 0.99);
}

// The door-opening scale check: silent at the true resolution; at a
// resolution stated 20-30 % off it estimates the true one within 12 %, and
// warns when 25-30 % off.
TEST(PlanVariantsTest, DoorOpeningsRevealAWrongResolution) {
  int checked = 0;
  for (BuildingStyle style : {BuildingStyle::kApartment, BuildingStyle::kOffice}) {
    for (uint64_t seed = 1; seed <= 3; ++seed) {
      SCOPED_TRACE(absl::StrCat(BuildingStyleName(style), " seed ", seed));
      auto b = GenerateBuilding(seed, style);
      ASSERT_TRUE(b.ok());
      auto fp = RasterizeBuilding(*b, 0.05);
      ASSERT_TRUE(fp.ok());
      const core::PlausibilityReport ok = core::CheckPlausibility(*fp);
      if (ok.openings < 3) continue;
      ++checked;
      EXPECT_NEAR(ok.estimated_resolution_m, 0.05, 0.05 * 0.12);
      for (const auto& w : ok.warnings) EXPECT_NE(w.code, "scale_mismatch") << w.message;
      for (double factor : {0.75, 0.8, 1.25, 1.3}) {
        // The same pixels, a wrong stated resolution.
        auto wrong = core::Floorplan::FromImage(fp->ToImage(), 0.05 * factor, {}, true);
        ASSERT_TRUE(wrong.ok());
        const core::PlausibilityReport r = core::CheckPlausibility(*wrong);
        bool warned = false;
        for (const auto& w : r.warnings) warned |= w.code == "scale_mismatch";
        // Doors vary by +-15 % themselves: 25-30 % off always warns, 20 %
        // only when the building's doors are on the matching side of 0.9 m.
        if (factor < 0.78 || factor > 1.28) {
          EXPECT_TRUE(warned) << factor;
        }
        EXPECT_NEAR(r.estimated_resolution_m, 0.05, 0.05 * 0.12) << factor;
      }
    }
  }
  EXPECT_GE(checked, 4);
}

TEST(PlanVariantsTest, PerturbedPlansDifferAsAsked) {
  auto b = GenerateBuilding(5, BuildingStyle::kOffice);
  ASSERT_TRUE(b.ok());
  auto same = PerturbPlan(*b, {});
  ASSERT_TRUE(same.ok());
  EXPECT_EQ(same->walls.size(), b->walls.size());
  auto fewer = PerturbPlan(*b, {.seed = 2, .remove_wall_fraction = 0.3});
  ASSERT_TRUE(fewer.ok());
  EXPECT_LT(fewer->walls.size(), b->walls.size());
  auto closed = PerturbPlan(*b, {.seed = 2, .close_door_fraction = 1.0});
  ASSERT_TRUE(closed.ok());
  EXPECT_EQ(closed->walls.size(), b->walls.size() + b->doors.size());
  EXPECT_FALSE(PerturbPlan(*b, {.remove_wall_fraction = 1.5}).ok());
}

}  // namespace
}  // namespace floc::sim
