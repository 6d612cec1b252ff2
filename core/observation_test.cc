#include "core/observation.h"

#include <gtest/gtest.h>

#include "core/geometry.h"
#include "core/testing/matchers.h"

namespace floc::core {
namespace {

using ::floc::core::testing::IsOk;
using ::floc::core::testing::StatusIs;

PinholeIntrinsics Gibson() {
  PinholeIntrinsics k;
  k.fx = k.fy = 240;
  k.cx = 320;
  k.cy = 240;
  k.width = 640;
  k.height = 480;
  return k;
}

TEST(ObservationTest, SubsampleRaysBoundsTheCountAndSpreadsOverBearings) {
  Rays many;
  for (int k = 0; k < 1000; ++k) {
    many.bearings.push_back(-1.0 + 2.0 * ((k * 7919) % 1000) / 1000.0);  // shuffled order
    many.ranges.push_back(1.0 + k);
    many.valid.push_back(k % 10 != 3);  // 900 usable
  }
  ASSERT_TRUE(many.Validate().ok());
  const Rays few = SubsampleRays(many, 64);
  ASSERT_EQ(few.size(), 64u);
  EXPECT_TRUE(few.Validate().ok());
  for (size_t i = 1; i < few.size(); ++i) {
    const double gap = few.bearings[i] - few.bearings[i - 1];
    EXPECT_GT(gap, 0.02);  // increasing and evenly spread: 2 rad / 64 = 0.031
    EXPECT_LT(gap, 0.045);
  }
  EXPECT_LT(few.bearings.front(), -0.97);
  EXPECT_GT(few.bearings.back(), 0.96);
  // Each kept ray is one of the usable input rays, range and all.
  for (size_t i = 0; i < few.size(); ++i) {
    const int k = static_cast<int>(few.ranges[i] - 1.0);
    EXPECT_NE(k % 10, 3);
    EXPECT_DOUBLE_EQ(many.bearings[k], few.bearings[i]);
  }
  // Under the cap: the usable rays, in their order.
  Rays small;
  small.bearings = {0.3, -0.2, 0.1};
  small.ranges = {1, 2, 3};
  small.weights = {1.0f, 0.0f, 2.0f};
  small.no_return = {0, 1, 1};
  const Rays kept = SubsampleRays(small, 64);
  EXPECT_EQ(kept.bearings, (std::vector<double>{0.3, 0.1}));
  EXPECT_EQ(kept.weights, (std::vector<float>{1.0f, 2.0f}));
  EXPECT_EQ(kept.no_return, (std::vector<uint8_t>{0, 1}));  // travels with its ray
}

TEST(ObservationTest, ColumnBearingsMatchF3LocFormula) {
  const auto b = ColumnBearings(Gibson(), 40);
  ASSERT_EQ(b.size(), 40u);
  for (int i = 0; i < 40; ++i) {
    // F3Loc: a_i = atan((i - 19.5) / (40 * F_W)), F_W = 3/8, image right +.
    EXPECT_NEAR(b[i], -std::atan((i - 19.5) / (40 * 0.375)), 1e-12);
  }
}

TEST(ObservationTest, FlatWallDepthsGiveRangesOverCos) {
  const PinholeIntrinsics k = Gibson();
  const std::vector<double> depths(40, 2.0);  // wall 2 m in front, facing the camera
  const auto bearings = EquiangularBearings(11, 10.0 * kPi / 180.0);
  auto rays = RaysFromColumnDepths(depths, k, bearings);
  ASSERT_THAT(rays, IsOk());
  for (size_t i = 0; i < bearings.size(); ++i) {
    ASSERT_TRUE(rays->is_valid(i));
    EXPECT_NEAR(rays->ranges[i], 2.0 / std::cos(bearings[i]), 1e-9);
  }
}

TEST(ObservationTest, InterpolatesColumnsLinearly) {
  const PinholeIntrinsics k = Gibson();
  std::vector<double> depths(40);
  for (int i = 0; i < 40; ++i) depths[i] = 1.0 + 0.1 * i;
  const auto cols = ColumnBearings(k, 40);
  // A bearing halfway between columns 10 and 11 (in image x).
  const double u = 0.5 * ((10 + 0.5) * 16 + (11 + 0.5) * 16);
  const double b = -std::atan((u - k.cx) / k.fx);
  auto rays = RaysFromColumnDepths(depths, k, {b, cols[3]});
  ASSERT_THAT(rays, IsOk());
  EXPECT_NEAR(rays->ranges[0] * std::cos(b), 2.05, 1e-9);
  EXPECT_NEAR(rays->ranges[1] * std::cos(cols[3]), 1.3, 1e-9);
}

TEST(ObservationTest, OutOfViewAndBadDepthsAreInvalid) {
  const PinholeIntrinsics k = Gibson();
  std::vector<double> depths(40, 2.0);
  depths[20] = 0.0;
  auto rays = RaysFromColumnDepths(depths, k, {1.2, 0.0, -0.005});
  ASSERT_THAT(rays, IsOk());
  EXPECT_FALSE(rays->is_valid(0));                       // 69 degrees: outside a 106-degree view
  EXPECT_FALSE(rays->is_valid(1) && rays->is_valid(2));  // next to the zero depth
  EXPECT_THAT(RaysFromColumnDepths({1.0}, k, {0.0}), StatusIs(absl::StatusCode::kInvalidArgument));
}

TEST(ObservationTest, DefaultFanFitsAnyFieldOfView) {
  EXPECT_EQ(DefaultMatchingBearings(Gibson()).size(), 11u);  // F3Loc's fan
  for (double fov_deg : {50.0, 60.0, 80.0, 90.0, 120.0}) {
    const auto k = PinholeIntrinsics::FromHorizontalFov(640, 480, fov_deg * kPi / 180);
    ASSERT_THAT(k.Validate(), IsOk());
    const auto b = DefaultMatchingBearings(k);
    EXPECT_GE(b.size(), 3u) << fov_deg;
    // Every ray lies inside the view, so depth columns can be interpolated.
    auto rays = RaysFromColumnDepths(std::vector<double>(40, 3.0), k, b);
    ASSERT_THAT(rays, IsOk());
    for (size_t i = 0; i < b.size(); ++i) EXPECT_TRUE(rays->is_valid(i)) << fov_deg << " " << i;
  }
}

TEST(ObservationTest, ValidateRejectsMalformedRays) {
  Rays r;
  EXPECT_THAT(r.Validate(), StatusIs(absl::StatusCode::kInvalidArgument));
  r.bearings = {0.0, 0.1};
  r.ranges = {1.0};
  EXPECT_THAT(r.Validate(), StatusIs(absl::StatusCode::kInvalidArgument));
  r.ranges = {1.0, std::nan("")};
  EXPECT_THAT(r.Validate(), StatusIs(absl::StatusCode::kInvalidArgument));
  r.valid = {1, 0};  // the NaN ray is marked invalid: fine
  EXPECT_THAT(r.Validate(), IsOk());
  r.weights = {-1.0f, 1.0f};
  EXPECT_THAT(r.Validate(), StatusIs(absl::StatusCode::kInvalidArgument));
  r.weights = {0.0f, 1.0f};  // only the invalid ray has weight
  EXPECT_THAT(r.Validate(), StatusIs(absl::StatusCode::kInvalidArgument));
  r.weights.clear();
  r.no_return = {1};  // one flag for two rays
  EXPECT_THAT(r.Validate(), StatusIs(absl::StatusCode::kInvalidArgument));
  r.no_return = {1, 0};
  EXPECT_THAT(r.Validate(), IsOk());
  PinholeIntrinsics k = Gibson();
  k.fx = -1;
  EXPECT_THAT(k.Validate(), StatusIs(absl::StatusCode::kInvalidArgument));
}

}  // namespace
}  // namespace floc::core
