// FrameFromProto converts the wire frame once, at the edge: each observation
// becomes its domain alternative with the payload moved out, and every
// malformed field is refused with the field named.
#include <gtest/gtest.h>

#include <variant>

#include "server/handlers/localize_handler.h"
#include "server/options.h"

namespace floc::server {
namespace {

v1::Frame BaseFrame() {
  v1::Frame f;
  f.set_session_id("s-1");
  f.set_sequence(7);
  f.set_timestamp_s(1.5);
  f.mutable_gravity()->set_y(1.0);
  return f;
}

absl::StatusOr<FrameInput> Convert(v1::Frame f, std::string* id) {
  return FrameFromProto(&f, "", DefaultServerOptions(), id);
}

TEST(FrameFromProtoTest, DepthPngBecomesDepthPng16) {
  v1::Frame f = BaseFrame();
  f.mutable_depth()->set_encoding(v1::DepthImage::ENCODING_PNG16_MM);
  f.mutable_depth()->set_data("png-bytes");
  std::string id;
  absl::StatusOr<FrameInput> in = Convert(f, &id);
  ASSERT_TRUE(in.ok()) << in.status();
  EXPECT_EQ(id, "s-1");
  EXPECT_EQ(in->sequence, 7u);
  ASSERT_TRUE(std::holds_alternative<DepthPng16>(in->observation));
  EXPECT_EQ(std::get<DepthPng16>(in->observation).png, "png-bytes");
  EXPECT_EQ(KindOf(in->observation), ObservationKind::kDepth);
  ASSERT_TRUE(in->gravity.has_value());
  EXPECT_FALSE(in->relative_pose.has_value());
}

TEST(FrameFromProtoTest, RawDepthKeepsItsSize) {
  v1::Frame f = BaseFrame();
  v1::DepthImage* d = f.mutable_depth();
  d->set_encoding(v1::DepthImage::ENCODING_RAW_FLOAT32);
  d->set_width(4);
  d->set_height(3);
  d->set_data(std::string(48, '\0'));
  std::string id;
  absl::StatusOr<FrameInput> in = Convert(f, &id);
  ASSERT_TRUE(in.ok()) << in.status();
  const auto* raw = std::get_if<DepthRawFloat32>(&in->observation);
  ASSERT_NE(raw, nullptr);
  EXPECT_EQ(raw->width, 4);
  EXPECT_EQ(raw->height, 3);
  EXPECT_EQ(raw->data.size(), 48u);
}

TEST(FrameFromProtoTest, RgbAndRaysMapToTheirKinds) {
  std::string id;
  v1::Frame rgb = BaseFrame();
  rgb.mutable_rgb()->set_data("jpeg");
  absl::StatusOr<FrameInput> a = Convert(rgb, &id);
  ASSERT_TRUE(a.ok()) << a.status();
  EXPECT_EQ(KindOf(a->observation), ObservationKind::kRgb);
  EXPECT_EQ(std::get<RgbImage>(a->observation).encoded, "jpeg");

  v1::Frame rays = BaseFrame();
  for (int i = 0; i < 3; ++i) {
    rays.mutable_rays()->add_bearings_rad(0.1 * i);
    rays.mutable_rays()->add_ranges_m(2.0);
  }
  absl::StatusOr<FrameInput> b = Convert(rays, &id);
  ASSERT_TRUE(b.ok()) << b.status();
  EXPECT_EQ(KindOf(b->observation), ObservationKind::kRays);
  EXPECT_EQ(std::get<core::Rays>(b->observation).size(), 3u);
}

TEST(FrameFromProtoTest, RefusesMalformedObservations) {
  std::string id;
  struct Case {
    const char* name;
    void (*mutate)(v1::Frame*);
    absl::StatusCode code;
  };
  const Case cases[] = {
      {"no observation", [](v1::Frame*) {}, absl::StatusCode::kInvalidArgument},
      {"unspecified depth encoding", [](v1::Frame* f) { f->mutable_depth()->set_data("x"); },
       absl::StatusCode::kInvalidArgument},
      {"empty depth",
       [](v1::Frame* f) { f->mutable_depth()->set_encoding(v1::DepthImage::ENCODING_PNG16_MM); },
       absl::StatusCode::kInvalidArgument},
      {"raw depth without size",
       [](v1::Frame* f) {
         f->mutable_depth()->set_encoding(v1::DepthImage::ENCODING_RAW_FLOAT32);
         f->mutable_depth()->set_data("abcd");
       },
       absl::StatusCode::kInvalidArgument},
      {"raw depth over the size limit",
       [](v1::Frame* f) {
         f->mutable_depth()->set_encoding(v1::DepthImage::ENCODING_RAW_FLOAT32);
         f->mutable_depth()->set_width(100000);
         f->mutable_depth()->set_height(1);
         f->mutable_depth()->set_data("abcd");
       },
       absl::StatusCode::kResourceExhausted},
      {"empty rgb", [](v1::Frame* f) { f->mutable_rgb(); }, absl::StatusCode::kInvalidArgument},
      {"sequence 0",
       [](v1::Frame* f) {
         f->set_sequence(0);
         f->mutable_rgb()->set_data("jpeg");
       },
       absl::StatusCode::kInvalidArgument},
  };
  for (const Case& c : cases) {
    v1::Frame f = BaseFrame();
    c.mutate(&f);
    EXPECT_EQ(Convert(f, &id).status().code(), c.code) << c.name;
  }
}

TEST(FrameFromProtoTest, SessionIdMustAgreeWithTheStream) {
  v1::Frame f = BaseFrame();
  f.mutable_rgb()->set_data("jpeg");
  std::string id;
  EXPECT_EQ(FrameFromProto(&f, "other", DefaultServerOptions(), &id).status().code(),
            absl::StatusCode::kInvalidArgument);
  f.clear_session_id();
  ASSERT_TRUE(FrameFromProto(&f, "bound", DefaultServerOptions(), &id).ok());
  EXPECT_EQ(id, "bound");
}

}  // namespace
}  // namespace floc::server
