// Wall extraction from raster drawings: a two-room sheet with thin clutter,
// and every way the import refuses a sheet.
#include "core/drawing_import.h"

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

namespace floc::core {
namespace {

// A 12 m x 8 m building at 0.02 m/px on a 16 m x 12 m sheet: 0.2 m outer
// walls, a grey 0.12 m partition with a 1 m door, text, a thin grid line
// through everything and a dimension line outside.
cv::Mat TwoRoomSheet(bool clutter) {
  cv::Mat s(600, 800, CV_8U, cv::Scalar(255));
  cv::rectangle(s, {100, 100}, {699, 499}, 0, cv::FILLED);
  cv::rectangle(s, {110, 110}, {689, 489}, 255, cv::FILLED);
  cv::rectangle(s, {397, 110}, {402, 489}, 150, cv::FILLED);  // partition, grey 150
  cv::rectangle(s, {397, 280}, {402, 329}, 255, cv::FILLED);  // its 1 m door
  if (clutter) {
    cv::putText(s, "OFFICE 1", {180, 300}, cv::FONT_HERSHEY_SIMPLEX, 0.6, 0, 1);
    cv::putText(s, "24.0 m2", {480, 300}, cv::FONT_HERSHEY_SIMPLEX, 0.5, 0, 1);
    cv::line(s, {0, 200}, {799, 200}, 60, 1);              // grid line
    cv::line(s, {100, 540}, {699, 540}, 0, 1);             // dimension line
    cv::ellipse(s, {402, 280}, {50, 50}, 0, 0, 90, 0, 1);  // door swing
  }
  return s;
}

TEST(DrawingImportTest, ExtractsWallsRemovesClutterAndCrops) {
  for (bool clutter : {false, true}) {
    SCOPED_TRACE(clutter ? "with clutter" : "clean");
    auto im = ImportDrawing(TwoRoomSheet(clutter), 0.02, {10.0, 20.0, 0.0});
    ASSERT_TRUE(im.ok()) << im.status();
    const Floorplan& fp = im->floorplan;
    // Cropped to the walls plus 0.5 m: 12 m + 1 m across.
    EXPECT_NEAR(fp.width_m(), 13.0, 0.05);
    EXPECT_NEAR(fp.height_m(), 9.0, 0.05);
    // The world frame is kept: the outer wall's lower-left corner, sheet
    // pixel (100, 499), is at world (10 + 2, 20 + 100 * 0.02).
    const Pose2 corner = fp.WorldToMap({12.01, 22.01, 0});
    EXPECT_EQ(fp.at(static_cast<int>(corner.x / 0.02), static_cast<int>(corner.y / 0.02)),
              Occupancy::kOccupied);
    // Room centres are free (text removed), the grey partition is a wall,
    // its door is free, and outside the walls is unknown.
    auto at_world = [&](double x, double y) {
      const Pose2 m = fp.WorldToMap({x, y, 0});
      return fp.at(static_cast<int>(m.x / 0.02), static_cast<int>(m.y / 0.02));
    };
    EXPECT_EQ(at_world(10 + 4.0, 20 + 6.0), Occupancy::kFree);       // "OFFICE 1" was here
    EXPECT_EQ(at_world(10 + 5.0, 20 + 8.0), Occupancy::kFree);       // the grid line crossed here
    EXPECT_EQ(at_world(10 + 7.99, 20 + 4.0), Occupancy::kOccupied);  // partition
    EXPECT_EQ(at_world(10 + 7.99, 20 + 6.1), Occupancy::kFree);      // its door
    EXPECT_EQ(at_world(10 + 1.7, 20 + 1.7), Occupancy::kUnknown);    // outside
    if (clutter) {
      EXPECT_EQ(im->report.wall_stroke_rule, "bimodal");
      EXPECT_GT(im->report.removed_ink_pixels, 1000);
    }
    const cv::Mat preview = RenderDrawingImportPreview(*im);
    EXPECT_EQ(preview.size(), cv::Size(800, 600));
    EXPECT_EQ(preview.type(), CV_8UC3);
  }
}

TEST(DrawingImportTest, OverridesAreHonoured) {
  DrawingImportOptions o;
  o.wall_stroke_px = 3;
  o.ink_threshold = 100;  // the grey partition (150) is now paper
  o.crop = false;
  auto im = ImportDrawing(TwoRoomSheet(true), 0.02, {}, o);
  ASSERT_TRUE(im.ok()) << im.status();
  EXPECT_EQ(im->report.wall_stroke_rule, "override");
  EXPECT_EQ(im->report.ink_threshold, 100);
  EXPECT_EQ(im->floorplan.width(), 800);
  const Floorplan& fp = im->floorplan;
  EXPECT_EQ(fp.at(400, 600 - 1 - 200), Occupancy::kFree);  // partition gone
}

TEST(DrawingImportTest, RefusesWhatItCannotImport) {
  EXPECT_FALSE(ImportDrawing(cv::Mat(), 0.02, {}).ok());
  EXPECT_FALSE(ImportDrawing(TwoRoomSheet(false), 0.0, {}).ok());
  EXPECT_FALSE(ImportDrawing(TwoRoomSheet(false), 0.02, {NAN, 0, 0}).ok());
  // Dark paper.
  cv::Mat dark = 255 - TwoRoomSheet(false);
  auto d = ImportDrawing(dark, 0.02, {});
  ASSERT_FALSE(d.ok());
  EXPECT_NE(d.status().message().find("invert"), std::string::npos);
  // Blank paper.
  EXPECT_FALSE(ImportDrawing(cv::Mat(100, 100, CV_8U, cv::Scalar(255)), 0.02, {}).ok());
  // An outer wall open over 9 m (both rooms): no enclosed interior at
  // max_gap_m = 2, one at max_gap_m = 10.
  cv::Mat open = TwoRoomSheet(false);
  cv::rectangle(open, {200, 100}, {649, 109}, 255, cv::FILLED);
  auto o = ImportDrawing(open, 0.02, {});
  ASSERT_FALSE(o.ok());
  EXPECT_NE(o.status().message().find("max_gap_m"), std::string::npos);
  DrawingImportOptions wide;
  wide.max_gap_m = 10.0;
  EXPECT_TRUE(ImportDrawing(open, 0.02, {}, wide).ok());
  // Bad options name the field.
  DrawingImportOptions bad;
  bad.ink_threshold = 300;
  auto b = ImportDrawing(TwoRoomSheet(false), 0.02, {}, bad);
  ASSERT_FALSE(b.ok());
  EXPECT_NE(b.status().message().find("ink_threshold"), std::string::npos);
  DrawingImportOptions small;
  small.max_pixels = 1000;
  EXPECT_FALSE(ImportDrawing(TwoRoomSheet(false), 0.02, {}, small).ok());
}

}  // namespace
}  // namespace floc::core
