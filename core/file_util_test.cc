#include "core/file_util.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <opencv2/imgcodecs.hpp>

#include "core/image_io.h"
#include "core/simd.h"
#include "core/testing/matchers.h"

namespace floc::core {
namespace {

using ::floc::core::testing::IsOk;
using ::floc::core::testing::StatusIs;

TEST(FileUtilTest, Sha256KnownVector) {
  EXPECT_EQ(Sha256Hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
}

TEST(FileUtilTest, AtomicWriteReplacesAndLeavesNoTemporaries) {
  const auto dir = std::filesystem::temp_directory_path() / ("floc_fu_" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "f.txt").string();
  ASSERT_THAT(WriteFileAtomic(path, "one"), IsOk());
  ASSERT_THAT(WriteFileAtomic(path, "two"), IsOk());
  EXPECT_EQ(*ReadFile(path), "two");
  // Without the fsync (bulk dataset output) it is the same rename protocol.
  ASSERT_THAT(WriteFileAtomic(path, "three", Durability::kNoSync), IsOk());
  EXPECT_EQ(*ReadFile(path), "three");
  int files = 0;
  for (auto& e : std::filesystem::directory_iterator(dir)) files += e.is_regular_file();
  EXPECT_EQ(files, 1);
  EXPECT_THAT(ReadFile(path, 2), StatusIs(absl::StatusCode::kInvalidArgument));
  EXPECT_THAT(ReadFile((dir / "none").string()), StatusIs(absl::StatusCode::kNotFound));
  EXPECT_THAT(WriteFileAtomic((dir / "no" / "such" / "dir").string(), "x"),
              StatusIs(absl::StatusCode::kInternal));
  EXPECT_THAT(WriteFileAtomic((dir / "no" / "such" / "dir").string(), "x", Durability::kNoSync),
              StatusIs(absl::StatusCode::kInternal));
  std::filesystem::remove_all(dir);
}

TEST(ImageIoTest, ProbesBeforeDecoding) {
  cv::Mat img(30, 40, CV_8UC3, cv::Scalar(1, 2, 3));
  auto png = EncodePng(img);
  ASSERT_THAT(png, IsOk());
  auto header = ProbeImage(*png);
  ASSERT_THAT(header, IsOk());
  EXPECT_EQ(header->width, 40);
  EXPECT_EQ(header->height, 30);
  EXPECT_THAT(DecodeImage(*png, 1000, -1), StatusIs(absl::StatusCode::kInvalidArgument));
  EXPECT_THAT(DecodeImage(*png, 1200, -1), IsOk());
  std::vector<uchar> jpg;
  cv::imencode(".jpg", img, jpg);
  auto jh = ProbeImage(std::string(jpg.begin(), jpg.end()));
  ASSERT_THAT(jh, IsOk());
  EXPECT_EQ(jh->width, 40);
  EXPECT_EQ(jh->height, 30);
  EXPECT_THAT(ProbeImage("GIF89a...."), StatusIs(absl::StatusCode::kInvalidArgument));
  EXPECT_THAT(ProbeImage(std::string("\x89PNG\r\n\x1a\n", 8)),
              StatusIs(absl::StatusCode::kInvalidArgument));
  // A PNG whose header claims a huge size is refused before decoding.
  std::string huge = *png;
  huge[16] = 0x00;
  huge[17] = 0x01;  // width 65536 + ...
  EXPECT_THAT(DecodeImage(huge, 1'000'000, -1), StatusIs(absl::StatusCode::kInvalidArgument));
}

TEST(SimdTest, FastExpAndLogAreAccurate) {
  double worst_exp = 0, worst_log = 0;
  for (float x = -80.0f; x < 80.0f; x += 0.01f) {
    worst_exp = std::max(worst_exp, std::abs(FastExp(x) / std::exp(double(x)) - 1.0));
  }
  for (float x = 1e-30f; x < 1e30f; x *= 1.37f) {
    worst_log = std::max(worst_log, std::abs(FastLog(x) - std::log(double(x))));
  }
  EXPECT_LT(worst_exp, 1e-5);
  EXPECT_LT(worst_log, 2e-5);
  EXPECT_EQ(FastExp(-1000.0f) < 1e-37f, true);
}

}  // namespace
}  // namespace floc::core
