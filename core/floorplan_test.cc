#include "core/floorplan.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>

#include "core/file_util.h"
#include "core/testing/matchers.h"
#include "core/testing/temp_dir.h"
#include "core/testing/test_maps.h"

namespace floc::core {
namespace {

using ::floc::core::testing::IsOk;
using ::floc::core::testing::StatusIs;

class FloorplanFilesTest : public ::testing::Test {
 protected:
  std::string Write(const std::string& name, const std::string& text) {
    const std::string path = (dir_ / name).string();
    std::ofstream(path, std::ios::binary) << text;
    return path;
  }
  // 4x3 image, row 0 at the top: top row occupied (0), middle unknown (205),
  // bottom free (254).
  std::string WriteImage(const std::string& name) {
    cv::Mat img(3, 4, CV_8U);
    img.row(0).setTo(0);
    img.row(1).setTo(205);
    img.row(2).setTo(254);
    const std::string path = (dir_ / name).string();
    cv::imwrite(path, img);
    return path;
  }
  testing::ScopedTempDir tmp_{"floc_floorplan_test"};
  const std::filesystem::path& dir_ = tmp_.path();
};

TEST_F(FloorplanFilesTest, LoadsRosTrinaryWithYUpFlip) {
  WriteImage("m.pgm");
  const auto yaml = Write("m.yaml",
                          "image: m.pgm\nresolution: 0.05\norigin: [1.0, -2.0, 0.0]\n"
                          "negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n");
  auto map = LoadRosMap(yaml);
  ASSERT_THAT(map, IsOk());
  EXPECT_EQ(map->width(), 4);
  EXPECT_EQ(map->height(), 3);
  EXPECT_DOUBLE_EQ(map->resolution(), 0.05);
  // Bottom image row is iy = 0.
  EXPECT_EQ(map->at(0, 0), Occupancy::kFree);
  EXPECT_EQ(map->at(0, 1), Occupancy::kUnknown);
  EXPECT_EQ(map->at(0, 2), Occupancy::kOccupied);
  const Pose2 w = map->MapToWorld({0.0, 0.0, 0.0});
  EXPECT_DOUBLE_EQ(w.x, 1.0);
  EXPECT_DOUBLE_EQ(w.y, -2.0);
}

TEST_F(FloorplanFilesTest, NegateAndThresholdsAndModes) {
  WriteImage("m.png");
  auto negated = LoadRosMap(Write("n.yaml",
                                  "image: m.png\nresolution: 0.1\norigin: [0, 0, 0]\nnegate: 1\n"
                                  "occupied_thresh: 0.65\nfree_thresh: 0.196\n"));
  ASSERT_THAT(negated, IsOk());
  EXPECT_EQ(negated->at(0, 0), Occupancy::kOccupied);  // 254 with negate -> p ~ 1
  EXPECT_EQ(negated->at(0, 2), Occupancy::kFree);
  auto loose = LoadRosMap(Write("l.yaml",
                                "image: m.png\nresolution: 0.1\norigin: [0, 0, 0]\n"
                                "occupied_thresh: 0.1\nfree_thresh: 0.05\nmode: scale\n"));
  ASSERT_THAT(loose, IsOk());
  EXPECT_EQ(loose->at(0, 1), Occupancy::kOccupied);  // p(205) = 0.196 > 0.1
  auto raw =
      LoadRosMap(Write("r.yaml", "image: m.png\nresolution: 0.1\norigin: [0, 0, 0]\nmode: raw\n"));
  ASSERT_THAT(raw, IsOk());
  EXPECT_EQ(raw->at(0, 2), Occupancy::kFree);  // value 0 in raw mode is free
  EXPECT_THAT(LoadRosMap(Write("bad.yaml",
                               "image: m.png\nresolution: 0.1\norigin: [0, 0, 0]\n"
                               "mode: fuzzy\n")),
              StatusIs(absl::StatusCode::kInvalidArgument));
}

TEST_F(FloorplanFilesTest, BadInputsGiveClearErrors) {
  WriteImage("m.png");
  EXPECT_THAT(LoadRosMap((dir_ / "missing.yaml").string()), StatusIs(absl::StatusCode::kNotFound));
  EXPECT_THAT(LoadRosMap(Write("a.yaml", "image: [unclosed\n")),
              StatusIs(absl::StatusCode::kInvalidArgument));
  EXPECT_THAT(LoadRosMap(Write("b.yaml", "image: m.png\norigin: [0, 0, 0]\n")),
              StatusIs(absl::StatusCode::kInvalidArgument));  // no resolution
  EXPECT_THAT(LoadRosMap(Write("c.yaml", "image: m.png\nresolution: -1\norigin: [0, 0, 0]\n")),
              StatusIs(absl::StatusCode::kInvalidArgument));
  EXPECT_THAT(LoadRosMap(Write("d.yaml", "image: m.png\nresolution: abc\norigin: [0, 0, 0]\n")),
              StatusIs(absl::StatusCode::kInvalidArgument));
  EXPECT_THAT(LoadRosMap(Write("e.yaml", "image: m.png\nresolution: 0.1\norigin: [0, 0]\n")),
              StatusIs(absl::StatusCode::kInvalidArgument));
  EXPECT_THAT(LoadRosMap(Write("f.yaml", "image: nope.png\nresolution: 0.1\norigin: [0, 0, 0]\n")),
              StatusIs(absl::StatusCode::kNotFound));
  Write("garbage.png", "this is not an image");
  EXPECT_THAT(
      LoadRosMap(Write("g.yaml", "image: garbage.png\nresolution: 0.1\norigin: [0, 0, 0]\n")),
      StatusIs(absl::StatusCode::kInvalidArgument));
  FloorplanLimits tiny;
  tiny.max_pixels = 5;
  EXPECT_THAT(
      LoadRosMap(Write("h.yaml", "image: m.png\nresolution: 0.1\norigin: [0, 0, 0]\n"), tiny),
      StatusIs(absl::StatusCode::kInvalidArgument));
  FloorplanLimits small;
  small.max_extent_m = 0.2;
  EXPECT_THAT(LoadRosMap((dir_ / "h.yaml").string(), small),
              StatusIs(absl::StatusCode::kInvalidArgument));
}

TEST(FloorplanTest, SameWorldFrameComparesResolutionAndOrigin) {
  const WorldFrame a{0.05, Pose2{-7.45, -8.0, 0.0}};
  EXPECT_TRUE(SameWorldFrame(a, a));
  EXPECT_TRUE(SameWorldFrame(a, WorldFrame{0.05, Pose2{-7.45 + 1e-9, -8.0, 2 * M_PI}}));
  EXPECT_FALSE(SameWorldFrame(a, WorldFrame{0.05, Pose2{-6.45, -8.0, 0.0}}));
  EXPECT_FALSE(SameWorldFrame(a, WorldFrame{0.05, Pose2{-7.45, -8.0, 1e-3}}));
  EXPECT_FALSE(SameWorldFrame(a, WorldFrame{0.025, Pose2{-7.45, -8.0, 0.0}}));
}

TEST(FloorplanTest, RejectsEmptyAndAllOccupied) {
  EXPECT_THAT(Floorplan::FromImage(cv::Mat(), 0.1, {}, true),
              StatusIs(absl::StatusCode::kInvalidArgument));
  EXPECT_THAT(Floorplan::FromImage(cv::Mat(5, 5, CV_8U, cv::Scalar(0)), 0.1, {}, true),
              StatusIs(absl::StatusCode::kInvalidArgument));
  EXPECT_THAT(Floorplan::FromImage(cv::Mat(5, 5, CV_8U, cv::Scalar(255)), 0.0, {}, true),
              StatusIs(absl::StatusCode::kInvalidArgument));
  EXPECT_THAT(Floorplan::FromOccupancy(2, 2, 0.1, {}, {Occupancy::kFree}),
              StatusIs(absl::StatusCode::kInvalidArgument));
}

TEST(FloorplanTest, F3LocMapHasCentredOriginAndMirroredY) {
  cv::Mat img(200, 300, CV_8U, cv::Scalar(255));
  img.row(199).setTo(0);  // F3Loc's row 199 is its largest y_f3loc, floc's smallest y
  std::vector<uchar> png;
  cv::imencode(".png", img, png);
  auto map = DecodeF3LocMap(std::string(png.begin(), png.end()));
  ASSERT_THAT(map, IsOk());
  EXPECT_EQ(map->at(10, 0), Occupancy::kOccupied);
  EXPECT_EQ(map->at(10, 199), Occupancy::kFree);
  // A pose converts by mirroring y, so a point at F3Loc row 199 maps to floc's bottom.
  const Pose2 w = WorldFromF3LocPose({0.5, 0.995, 0.3});
  EXPECT_DOUBLE_EQ(w.y, -0.995);
  EXPECT_DOUBLE_EQ(w.yaw, -0.3);
  EXPECT_EQ(F3LocFromWorldPose(w).y, 0.995);
  const Pose2 world = map->MapToWorld({1.5, 1.0, 0.0});  // the image centre
  EXPECT_NEAR(world.x, 0.0, 1e-12);
  EXPECT_NEAR(world.y, 0.0, 1e-12);
  EXPECT_THAT(DecodeF3LocMap("nonsense"), StatusIs(absl::StatusCode::kInvalidArgument));
}

TEST_F(FloorplanFilesTest, RosAndF3LocRoundTrips) {
  const Floorplan room = testing::MakeSingleRoom(3.0, 2.0, 0.05);
  ASSERT_THAT(WriteRosMap(room, (dir_ / "room.yaml").string(), "room.png"), IsOk());
  auto back = LoadRosMap((dir_ / "room.yaml").string());
  ASSERT_THAT(back, IsOk());
  EXPECT_EQ(back->content_hash(), room.content_hash());

  auto f3 = testing::MakeFloorplan(
      2.0, 1.0, 0.01, [](double x, double) { return x < 0.3; }, Pose2{-1.0, -0.5, 0.0});
  ASSERT_THAT(WriteF3LocMap(f3, (dir_ / "map.png").string()), IsOk());
  auto f3_back = LoadF3LocMap((dir_ / "map.png").string());
  ASSERT_THAT(f3_back, IsOk());
  EXPECT_EQ(f3_back->content_hash(), f3.content_hash());
  EXPECT_THAT(WriteF3LocMap(room, (dir_ / "bad.png").string()),
              StatusIs(absl::StatusCode::kInvalidArgument));
}

TEST(FloorplanTest, HashDependsOnContentAndFrame) {
  const Floorplan a = testing::MakeSingleRoom(3.0, 2.0, 0.05);
  const Floorplan b = testing::MakeSingleRoom(3.0, 2.05, 0.05);
  EXPECT_NE(a.content_hash(), b.content_hash());
  auto moved =
      Floorplan::FromOccupancy(a.width(), a.height(), a.resolution(), {1, 0, 0}, a.cells());
  ASSERT_THAT(moved, IsOk());
  EXPECT_NE(moved->content_hash(), a.content_hash());
  EXPECT_EQ(testing::MakeSingleRoom(3.0, 2.0, 0.05).content_hash(), a.content_hash());
}

TEST(FloorplanTest, LoadsRealMapsWhenShared) {
  const std::filesystem::path maps = "../shared/data/maps";
  const std::filesystem::path yaml = maps / "willow_garage_2010" / "willow-2010-02-18-0.10.yaml";
  if (!std::filesystem::exists(yaml)) GTEST_SKIP() << "shared maps not present at " << maps;
  auto map = LoadRosMap(yaml.string());
  ASSERT_THAT(map, IsOk());
  EXPECT_NEAR(map->width_m(), 56.6, 0.1);
}

}  // namespace
}  // namespace floc::core
