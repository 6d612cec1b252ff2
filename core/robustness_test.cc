// Hostile inputs: every external byte stream core parses (images, map YAML,
// F3Loc maps, ray-table caches) is fed mutated and random data. The contract
// is a status, never a crash, hang or huge allocation. Fixed seeds.
#include <gtest/gtest.h>

#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <random>

#include "core/file_util.h"
#include "core/floorplan.h"
#include "core/image_io.h"
#include "core/raymap.h"
#include "core/testing/test_maps.h"

namespace floc::core {
namespace {

std::string Mutate(std::string bytes, std::mt19937& rng) {
  if (bytes.empty()) return bytes;
  const int edits = 1 + static_cast<int>(rng() % 8);
  for (int e = 0; e < edits; ++e) {
    const size_t at = rng() % bytes.size();
    switch (rng() % 3) {
      case 0:
        bytes[at] = static_cast<char>(rng());
        break;
      case 1:
        bytes.resize(at);  // truncate
        break;
      default:
        bytes.insert(at, 1 + rng() % 16, static_cast<char>(rng()));
    }
    if (bytes.empty()) break;
  }
  return bytes;
}

TEST(RobustnessTest, MutatedImagesNeverCrashDecoders) {
  std::mt19937 rng(1234);
  const Floorplan room = testing::MakeSingleRoom(2.0, 1.5, 0.05);
  const std::string png = *EncodePng(room.ToImage());
  std::vector<uchar> jpg;
  cv::imencode(".jpg", room.ToImage(), jpg);
  const std::string pgm = "P5\n# c\n4 3\n255\n" + std::string(12, '\x80');
  // Each call either decodes to something well-formed or fails with a
  // caller's-fault status (the documented InvalidArgument, or
  // ResourceExhausted for a header over the pixel limit), never Internal or
  // Unknown, and never crashes.
  auto bad_input = [](const absl::Status& st) {
    return st.code() == absl::StatusCode::kInvalidArgument ||
           st.code() == absl::StatusCode::kResourceExhausted;
  };
  int ok = 0, failed = 0;
  for (const std::string& seed : {png, std::string(jpg.begin(), jpg.end()), pgm}) {
    for (int i = 0; i < 300; ++i) {
      const std::string m = Mutate(seed, rng);
      auto img = DecodeImage(m, 1 << 20, cv::IMREAD_UNCHANGED);
      if (img.ok()) {
        EXPECT_FALSE(img->empty());
        EXPECT_LE(static_cast<int64_t>(img->cols) * img->rows, 1 << 20);
      } else {
        EXPECT_TRUE(bad_input(img.status())) << img.status();
      }
      auto f3 = DecodeF3LocMap(m);
      if (f3.ok()) {
        EXPECT_GT(f3->width(), 0);
        EXPECT_GT(f3->height(), 0);
      } else {
        EXPECT_TRUE(bad_input(f3.status())) << f3.status();
      }
      auto ros = ParseRosMap("image: m.png\nresolution: 0.05\norigin: [0, 0, 0]\n", m);
      if (ros.ok()) {
        EXPECT_GT(ros->width(), 0);
        EXPECT_GT(ros->height(), 0);
      } else {
        EXPECT_TRUE(bad_input(ros.status())) << ros.status();
      }
      ok += img.ok() + f3.ok() + ros.ok();
      failed += !img.ok() + !f3.ok() + !ros.ok();
    }
  }
  // The mutations must exercise both paths, or the test says nothing.
  EXPECT_GT(ok, 0);
  EXPECT_GT(failed, 0);
}

TEST(RobustnessTest, RandomAndMutatedYamlNeverCrashes) {
  std::mt19937 rng(99);
  const std::string png = *EncodePng(testing::MakeSingleRoom(1.0, 1.0, 0.05).ToImage());
  const std::string yaml =
      "image: m.png\nresolution: 0.05\norigin: [1.0, 2.0, 0.5]\nnegate: 0\n"
      "occupied_thresh: 0.65\nfree_thresh: 0.196\nmode: trinary\n";
  ASSERT_TRUE(ParseRosMap(yaml, png).ok());
  for (int i = 0; i < 500; ++i) {
    (void)ParseRosMap(Mutate(yaml, rng), png);
  }
  for (const char* bad : {"", "[]", "image: {a: b}", "resolution: [1, 2]\nimage: x\norigin: 1",
                          "image: m.png\nresolution: 1e308\norigin: [0, 0, 0]",
                          "image: m.png\nresolution: nan\norigin: [0, 0, 0]",
                          "image: m.png\nresolution: 0.05\norigin: [inf, 0, 0]",
                          "image: m.png\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 7",
                          "image: m.png\nresolution: 0.05\norigin: [0, 0, 0]\nfree_thresh: 0.9"}) {
    EXPECT_FALSE(ParseRosMap(bad, png).ok()) << bad;
  }
}

TEST(RobustnessTest, MutatedRayTableCachesAreRejectedNotTrusted) {
  const Floorplan room = testing::MakeSingleRoom(2.0, 1.5, 0.05);
  auto table = RayTable::Build(room, {});
  ASSERT_TRUE(table.ok());
  const auto dir = std::filesystem::temp_directory_path() / ("floc_rt_" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "t.bin").string();
  ASSERT_TRUE(table->Save(path).ok());
  const std::string bytes = *ReadFile(path);
  std::mt19937 rng(5);
  for (int i = 0; i < 200; ++i) {
    const std::string m = Mutate(bytes, rng);
    if (m == bytes) continue;
    ASSERT_TRUE(WriteFileAtomic(path, m).ok());
    EXPECT_FALSE(RayTable::Load(path, room.content_hash(), {}).ok());
  }
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace floc::core
