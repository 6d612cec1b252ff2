// `floc floorplan import` (client::RunFloorplanImport) on files: a PDF
// drawing and a raster sheet import, write their preview and ROS map, and
// bad arguments or files give the documented exit codes without output files.
#include <gtest/gtest.h>

#include <filesystem>
#include <opencv2/imgproc.hpp>

#include "client/floorplan_import.h"
#include "core/file_util.h"
#include "core/floorplan.h"
#include "core/image_io.h"
#include "core/testing/pdf_writer.h"
#include "core/testing/temp_dir.h"

namespace floc::testing {
namespace {

namespace fs = std::filesystem;
using core::testing::ScopedTempDir;

client::ImportArgs PdfArgs(const ScopedTempDir& dir) {
  client::ImportArgs a;
  a.image = dir.file("plan.pdf");
  a.resolution_m = 0.02;
  a.preview_png = dir.file("preview.png");
  a.out_yaml = dir.file("clean.yaml");
  a.drawing.values.pdf_scale = 100;
  return a;
}

TEST(CliImportTest, APdfDrawingImportsWithPreviewAndRosMap) {
  ScopedTempDir dir("floc_cli_import");
  ASSERT_TRUE(core::WriteFileAtomic(dir.file("plan.pdf"),
                                    core::testing::MakeTestPdf({core::testing::TwoRoomPlanPage()}))
                  .ok());
  const client::ImportArgs a = PdfArgs(dir);
  ASSERT_EQ(client::RunFloorplanImport(a), 0);
  // The preview has the rendered sheet's size (A4 at 127 dpi).
  absl::StatusOr<std::string> png = core::ReadFile(a.preview_png, 64 << 20);
  ASSERT_TRUE(png.ok()) << png.status();
  absl::StatusOr<core::ImageHeader> header = core::ProbeImage(*png);
  ASSERT_TRUE(header.ok());
  EXPECT_NEAR(header->width, 1050, 1);
  EXPECT_NEAR(header->height, 1485, 1);
  // The ROS map is the cropped 9 x 7 m building at 0.02 m.
  absl::StatusOr<std::string> yaml = core::ReadFile(a.out_yaml, 1 << 20);
  absl::StatusOr<std::string> map_png = core::ReadFile(dir.file("clean.png"), 64 << 20);
  ASSERT_TRUE(yaml.ok() && map_png.ok());
  absl::StatusOr<core::Floorplan> fp = core::ParseRosMap(*yaml, *map_png, {});
  ASSERT_TRUE(fp.ok()) << fp.status();
  EXPECT_NEAR(fp->width_m(), 9.0, 0.1);
  EXPECT_NEAR(fp->height_m(), 7.0, 0.1);
  EXPECT_NEAR(fp->resolution(), 0.02, 1e-12);
}

TEST(CliImportTest, BadArgumentsAndFilesGiveTheirExitCodes) {
  ScopedTempDir dir("floc_cli_import");
  ASSERT_TRUE(core::WriteFileAtomic(dir.file("plan.pdf"),
                                    core::testing::MakeTestPdf({core::testing::TwoRoomPlanPage()}))
                  .ok());
  client::ImportArgs a = PdfArgs(dir);
  a.drawing.values.pdf_scale = 0;  // a PDF without its scale: the import fails (1)
  EXPECT_EQ(client::RunFloorplanImport(a), 1);
  a = PdfArgs(dir);
  a.drawing.values.pdf_page = -1;  // an invalid option: bad arguments (2)
  EXPECT_EQ(client::RunFloorplanImport(a), 2);
  a = PdfArgs(dir);
  a.origin = "1,2";  // not x,y,yaw
  EXPECT_EQ(client::RunFloorplanImport(a), 2);
  a = PdfArgs(dir);
  a.image = dir.file("missing.pdf");
  EXPECT_EQ(client::RunFloorplanImport(a), 1);
  // Nothing was written by the failures.
  EXPECT_FALSE(fs::exists(a.preview_png));
  EXPECT_FALSE(fs::exists(a.out_yaml));
  // A raster sheet needs no scale.
  cv::Mat sheet(300, 400, CV_8UC1, cv::Scalar(255));
  cv::rectangle(sheet, {20, 20}, {380, 280}, cv::Scalar(0), 8);
  absl::StatusOr<std::string> png = core::EncodePng(sheet);
  ASSERT_TRUE(png.ok());
  ASSERT_TRUE(core::WriteFileAtomic(dir.file("sheet.png"), *png).ok());
  a = PdfArgs(dir);
  a.image = dir.file("sheet.png");
  a.drawing.values.pdf_scale = 0;
  EXPECT_EQ(client::RunFloorplanImport(a), 0);
}

}  // namespace
}  // namespace floc::testing
