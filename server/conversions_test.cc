#include "server/conversions.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/gravity.h"

namespace floc::server {
namespace {

TEST(ConversionsTest, Pose3Validation) {
  v1::Pose3 p;
  p.mutable_rotation()->set_w(1);
  EXPECT_TRUE(Pose3FromProto(p).ok());
  p.mutable_rotation()->set_w(0.5);
  EXPECT_EQ(Pose3FromProto(p).status().code(), absl::StatusCode::kInvalidArgument);
  p.mutable_rotation()->set_w(1);
  p.mutable_translation_m()->set_x(std::nan(""));
  EXPECT_EQ(Pose3FromProto(p).status().code(), absl::StatusCode::kInvalidArgument);
}

TEST(ConversionsTest, GravityValidation) {
  v1::Vector3 g;
  g.set_y(1.0);
  EXPECT_TRUE(GravityFromProto(g).ok());
  g.set_y(9.81);  // m/s^2, not unit
  EXPECT_EQ(GravityFromProto(g).status().code(), absl::StatusCode::kInvalidArgument);
  g.set_y(std::nan(""));
  EXPECT_EQ(GravityFromProto(g).status().code(), absl::StatusCode::kInvalidArgument);
}

TEST(ConversionsTest, IntrinsicsValidation) {
  v1::CameraIntrinsics k;
  k.set_fx(100), k.set_fy(100), k.set_cx(80), k.set_cy(60), k.set_width(160), k.set_height(120);
  EXPECT_TRUE(IntrinsicsFromProto(k, 4096).ok());
  EXPECT_EQ(IntrinsicsFromProto(k, 100).status().code(), absl::StatusCode::kResourceExhausted);
  k.set_cx(500);
  EXPECT_EQ(IntrinsicsFromProto(k, 4096).status().code(), absl::StatusCode::kInvalidArgument);
}

TEST(ConversionsTest, RaysValidation) {
  v1::RayObservation r;
  r.add_bearings_rad(0.1);
  r.add_ranges_m(2.0);
  EXPECT_TRUE(RaysFromProto(r, 10).ok());
  r.add_bearings_rad(0.2);
  EXPECT_EQ(RaysFromProto(r, 10).status().code(), absl::StatusCode::kInvalidArgument);
  r.add_ranges_m(2.0);
  EXPECT_EQ(RaysFromProto(r, 1).status().code(), absl::StatusCode::kResourceExhausted);
  r.add_no_return(true);  // one flag for two rays
  EXPECT_EQ(RaysFromProto(r, 10).status().code(), absl::StatusCode::kInvalidArgument);
  r.add_no_return(false);
  absl::StatusOr<core::Rays> rays = RaysFromProto(r, 10);
  ASSERT_TRUE(rays.ok()) << rays.status();
  EXPECT_TRUE(rays->is_no_return(0));
  EXPECT_FALSE(rays->is_no_return(1));
  v1::RayObservation back;
  ToProto(*rays, &back);
  ASSERT_EQ(back.no_return_size(), 2);
  EXPECT_TRUE(back.no_return(0));
}

}  // namespace
}  // namespace floc::server
