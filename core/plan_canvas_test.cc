#include "core/plan_canvas.h"

#include <gtest/gtest.h>

#include "core/testing/test_maps.h"

namespace floc::core {
namespace {

// A 6 x 4 m room at 0.02 m/px (300 x 200 px), its map frame moved and turned
// in the world.
Floorplan Room() {
  return testing::MakeFloorplan(
      6.0, 4.0, 0.02, [](double x, double y) { return x < 0.1 || y < 0.1 || x > 5.9 || y > 3.9; },
      Pose2{10.0, -3.0, 0.5});
}

TEST(PlanCanvasTest, FitsTheBudgetAndMapsWorldToPixels) {
  const Floorplan fp = Room();
  const PlanCanvas small(fp, 150, /*upscale=*/false);
  EXPECT_EQ(small.width(), 150);
  EXPECT_EQ(small.height(), 100);
  EXPECT_DOUBLE_EQ(small.metres_per_pixel(), 0.04);
  // The map origin is the image's bottom-left corner; map +y is up (row down).
  EXPECT_NEAR(small.MapToPixel({0, 0, 0}).x, 0.0, 1e-9);
  EXPECT_NEAR(small.MapToPixel({0, 0, 0}).y, 100.0, 1e-9);
  const Pose2 map_point{2.0, 1.0, 0};
  const cv::Point2d p = small.ToPixel(fp.MapToWorld(map_point));
  EXPECT_NEAR(p.x, 50.0, 1e-9);
  EXPECT_NEAR(p.y, 75.0, 1e-9);
  const Eigen::Vector2d back = small.MapPointAt(50, 75);
  EXPECT_NEAR(back.x(), 2.02, 1e-9);  // the pixel's centre
  EXPECT_NEAR(back.y(), 0.98, 1e-9);
  // Without upscaling a plan is never drawn larger than its pixels.
  EXPECT_EQ(PlanCanvas(fp, 900, false).width(), 300);
  EXPECT_EQ(PlanCanvas(fp, 900, true).width(), 900);
  EXPECT_NEAR(PlanCanvas(fp, 900, true).metres_per_pixel(), 0.02 / 3, 1e-12);
}

TEST(PlanCanvasTest, CellHeatPaintsTheHotCellAndLeavesWallsAndColdSpace) {
  const Floorplan fp = Room();
  PlanCanvas canvas(fp, 300, false);  // 1 px = 0.02 m
  const cv::Mat before = canvas.image().clone();
  // 0.5 m cells: 12 x 8; one hot cell at (3, 2) = map [1.5, 2) x [1, 1.5).
  std::vector<float> heat(12 * 8, 0.0f);
  heat[2 * 12 + 3] = 1.0f;
  DrawCellHeat(heat.data(), 12, 8, 0.5, HeatScale::kSqrt, &canvas);
  const cv::Point hot = canvas.ToPixelRounded(fp.MapToWorld({1.75, 1.25, 0}));
  const cv::Point cold = canvas.ToPixelRounded(fp.MapToWorld({4.0, 3.0, 0}));
  EXPECT_NE(canvas.image().at<cv::Vec3b>(hot), before.at<cv::Vec3b>(hot));
  EXPECT_EQ(canvas.image().at<cv::Vec3b>(cold), before.at<cv::Vec3b>(cold));
  // Walls (the room's border) stay black even under heat.
  std::vector<float> all(12 * 8, 1.0f);
  PlanCanvas walls(fp, 300, false);
  DrawCellHeat(all.data(), 12, 8, 0.5, HeatScale::kLogSixDecades, &walls);
  EXPECT_EQ(walls.image().at<cv::Vec3b>(0, 0), cv::Vec3b(0, 0, 0));
  EXPECT_NE(walls.image().at<cv::Vec3b>(100, 150), before.at<cv::Vec3b>(100, 150));
  // Zero heat or empty sizes change nothing.
  PlanCanvas none(fp, 300, false);
  std::vector<float> zero(12 * 8, 0.0f);
  DrawCellHeat(zero.data(), 12, 8, 0.5, HeatScale::kSqrt, &none);
  DrawCellHeat(nullptr, 0, 0, 0.5, HeatScale::kSqrt, &none);
  EXPECT_EQ(cv::norm(none.image(), before, cv::NORM_L1), 0.0);
}

}  // namespace
}  // namespace floc::core
