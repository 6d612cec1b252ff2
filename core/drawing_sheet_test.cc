// Tests of DecodeDrawingSheet: PDF pages rendered at the resolution their
// scale implies (vector plans written by core/testing/pdf_writer.h), rasters
// passed through, and every refusal naming its cause.
#include "core/drawing_sheet.h"

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include "core/drawing_import.h"
#include "core/image_io.h"
#include "core/testing/matchers.h"
#include "core/testing/pdf_writer.h"

namespace floc::core {
namespace {

using ::floc::core::testing::IsOk;
using ::floc::core::testing::MakeTestPdf;
using ::floc::core::testing::PdfPage;
using ::floc::core::testing::StatusIs;
using ::floc::core::testing::TwoRoomPlanPage;
using ::testing::HasSubstr;

constexpr double kScale = 100;  // 1:100, as TwoRoomPlanPage draws

DrawingImportOptions PdfOptions(double scale = kScale, int page = 1) {
  DrawingImportOptions o;
  o.pdf_scale = scale;
  o.pdf_page = page;
  return o;
}

TEST(DrawingSheetTest, RendersAPdfPageAtTheResolutionItsScaleImplies) {
  const std::string pdf = MakeTestPdf({TwoRoomPlanPage()});
  ASSERT_TRUE(IsPdf(pdf));
  // 1:100 at 0.02 m per pixel: 100 x 0.0254 / 0.02 = 127 dpi; A4 (210 x 297
  // mm) is then 1050 x 1485 pixels.
  absl::StatusOr<DrawingSheet> sheet = DecodeDrawingSheet(pdf, 0.02, PdfOptions(), 64'000'000);
  ASSERT_THAT(sheet, IsOk());
  EXPECT_TRUE(sheet->from_pdf);
  EXPECT_EQ(sheet->pdf_pages, 1);
  EXPECT_NEAR(sheet->dpi, 127.0, 1e-9);
  EXPECT_NEAR(sheet->page_width_mm, 210, 0.01);
  EXPECT_NEAR(sheet->page_height_mm, 297, 0.01);
  EXPECT_NEAR(sheet->grey.cols, 1050, 1);
  EXPECT_NEAR(sheet->grey.rows, 1485, 1);
  ASSERT_EQ(sheet->grey.type(), CV_8UC1);
  // Row 0 is the page's top: at column 400 (80 mm, mid-building) the top
  // wall (page y 158-160 mm, 137 mm below the top edge) is ink from row
  // ~685; the paper above the building is white.
  EXPECT_LT(sheet->grey.at<uint8_t>(static_cast<int>(137.0 / 25.4 * 127 + 2), 400), 64);
  EXPECT_EQ(sheet->grey.at<uint8_t>(100, 400), 255);
}

TEST(DrawingSheetTest, APdfPlanImportsToTheMetricBuilding) {
  const std::string pdf = MakeTestPdf({TwoRoomPlanPage()});
  const DrawingImportOptions options = PdfOptions();
  absl::StatusOr<DrawingSheet> sheet = DecodeDrawingSheet(pdf, 0.02, options, 64'000'000);
  ASSERT_THAT(sheet, IsOk());
  absl::StatusOr<ImportedDrawing> imported = ImportDrawing(sheet->grey, 0.02, Pose2{}, options);
  ASSERT_THAT(imported, IsOk());
  const Floorplan& fp = imported->floorplan;
  // Cropped to the 8 x 6 m footprint plus the 0.5 m margin on each side.
  EXPECT_NEAR(fp.width_m(), 9.0, 0.1);
  EXPECT_NEAR(fp.height_m(), 7.0, 0.1);
  // The interior, less the partition: 7.6 x 5.6 - 0.15 x 4.7 = 41.855 m^2.
  const double free_m2 = imported->report.free_cells * 0.02 * 0.02;
  EXPECT_NEAR(free_m2, 41.855, 0.03 * 41.855);
  // The thin dimension and grid lines were removed, not kept as walls.
  EXPECT_GT(imported->report.removed_ink_pixels, 0);
  // The lower-left outer corner is 40 mm / 100 mm into the page at 1:100:
  // (4, 10) m in the sheet's frame, so the crop's origin is 0.5 m below and
  // left of it.
  EXPECT_NEAR(fp.world_from_map().x, 3.5, 0.05);
  EXPECT_NEAR(fp.world_from_map().y, 9.5, 0.05);
}

TEST(DrawingSheetTest, ARotatedPageRendersUpright) {
  PdfPage page = TwoRoomPlanPage();
  page.rotate = 90;
  absl::StatusOr<DrawingSheet> sheet =
      DecodeDrawingSheet(MakeTestPdf({page}), 0.02, PdfOptions(), 64'000'000);
  ASSERT_THAT(sheet, IsOk());
  EXPECT_NEAR(sheet->page_width_mm, 297, 0.01);
  EXPECT_NEAR(sheet->grey.cols, 1485, 1);
  EXPECT_NEAR(sheet->grey.rows, 1050, 1);
}

TEST(DrawingSheetTest, PicksThePage) {
  PdfPage cover;
  cover.width_mm = 420;  // an A3 landscape cover sheet first
  cover.height_mm = 297;
  const std::string pdf = MakeTestPdf({cover, TwoRoomPlanPage()});
  absl::StatusOr<DrawingSheet> first = DecodeDrawingSheet(pdf, 0.05, PdfOptions(), 64'000'000);
  absl::StatusOr<DrawingSheet> second =
      DecodeDrawingSheet(pdf, 0.05, PdfOptions(kScale, 2), 64'000'000);
  ASSERT_THAT(first, IsOk());
  ASSERT_THAT(second, IsOk());
  EXPECT_EQ(first->pdf_pages, 2);
  EXPECT_NEAR(first->page_width_mm, 420, 0.01);
  EXPECT_NEAR(second->page_width_mm, 210, 0.01);
}

TEST(DrawingSheetTest, FindsTheScalesATextStates) {
  EXPECT_EQ(FindDrawingScales("GROUND FLOOR  SCALE 1:100  A1"), std::vector<double>{100});
  EXPECT_EQ(FindDrawingScales("M 1 : 50"), std::vector<double>{50});
  EXPECT_EQ(FindDrawingScales("plan 1:100, detail 1:20, again 1:100"),
            (std::vector<double>{20, 100}));
  // Not scales: longer numbers, ratios no plan is drawn at, decimals, times.
  for (const char* text : {"11:100", "1:1000000", "1:7", "1:100.5", "21:50", "1:100:2", "1.1:50",
                           "no scale here", "", "1:"}) {
    EXPECT_TRUE(FindDrawingScales(text).empty()) << text;
  }
}

TEST(DrawingSheetTest, ReadsTheScaleFromThePageWhenNotGiven) {
  PdfPage page = TwoRoomPlanPage();
  page.texts = {{130, 40, "GROUND FLOOR"}, {130, 34, "SCALE 1:100"}};
  const std::string pdf = MakeTestPdf({page});
  absl::StatusOr<DrawingSheet> sheet = DecodeDrawingSheet(pdf, 0.02, PdfOptions(0), 64'000'000);
  ASSERT_THAT(sheet, IsOk());
  EXPECT_TRUE(sheet->pdf_scale_from_text);
  EXPECT_EQ(sheet->pdf_scale, 100);
  EXPECT_NEAR(sheet->dpi, 127.0, 1e-9);
  // A given scale wins over the page's.
  sheet = DecodeDrawingSheet(pdf, 0.02, PdfOptions(50), 64'000'000);
  ASSERT_THAT(sheet, IsOk());
  EXPECT_FALSE(sheet->pdf_scale_from_text);
  EXPECT_NEAR(sheet->dpi, 63.5, 1e-9);
  // Two different scales on the page: refused, listing them.
  page.texts.push_back({130, 28, "DETAIL A 1:20"});
  sheet = DecodeDrawingSheet(MakeTestPdf({page}), 0.02, PdfOptions(0), 64'000'000);
  EXPECT_THAT(sheet, StatusIs(absl::StatusCode::kInvalidArgument));
  EXPECT_THAT(std::string(sheet.status().message()), HasSubstr("several (1:20, 1:100)"));
}

// A scanned drawing is a PDF holding one image: it renders back to the scan
// at the scale's resolution and imports as the raster itself does.
TEST(DrawingSheetTest, AScannedPdfImportsLikeItsRaster) {
  // The scan: a 10 x 8 m sheet at 0.02 m per pixel (1:100 on 100 x 80 mm of
  // paper), an 8 x 6 m room with 0.2 m walls and a thin dimension line.
  cv::Mat scan(400, 500, CV_8UC1, cv::Scalar(250));
  cv::rectangle(scan, cv::Rect(50, 50, 400, 300), cv::Scalar(20), 10);
  cv::rectangle(scan, cv::Rect(245, 55, 8, 120), cv::Scalar(20), cv::FILLED);
  cv::line(scan, {50, 380}, {450, 380}, cv::Scalar(40), 1);
  PdfPage page;
  page.width_mm = 100;
  page.height_mm = 80;
  page.image = {0,
                0,
                100,
                80,
                scan.cols,
                scan.rows,
                std::string(reinterpret_cast<const char*>(scan.data), scan.total())};
  absl::StatusOr<DrawingSheet> sheet =
      DecodeDrawingSheet(MakeTestPdf({page}), 0.02, PdfOptions(), 64'000'000);
  ASSERT_THAT(sheet, IsOk());
  ASSERT_EQ(sheet->grey.size(), scan.size());
  cv::Mat diff;
  cv::absdiff(sheet->grey, scan, diff);
  EXPECT_LT(cv::mean(diff)[0], 4.0);  // resampled at 1:1, a little smoothing at most
  absl::StatusOr<ImportedDrawing> from_pdf = ImportDrawing(sheet->grey, 0.02, Pose2{}, {});
  absl::StatusOr<ImportedDrawing> from_scan = ImportDrawing(scan, 0.02, Pose2{}, {});
  ASSERT_THAT(from_pdf, IsOk());
  ASSERT_THAT(from_scan, IsOk());
  EXPECT_NEAR(static_cast<double>(from_pdf->report.free_cells),
              static_cast<double>(from_scan->report.free_cells),
              0.02 * from_scan->report.free_cells);
  EXPECT_NEAR(from_pdf->floorplan.width_m(), from_scan->floorplan.width_m(), 0.05);
}

TEST(DrawingSheetTest, PassesRastersThrough) {
  cv::Mat img(40, 60, CV_8UC1, cv::Scalar(255));
  cv::rectangle(img, cv::Rect(5, 5, 50, 30), cv::Scalar(0), 3);
  absl::StatusOr<std::string> png = EncodePng(img);
  ASSERT_THAT(png, IsOk());
  absl::StatusOr<DrawingSheet> sheet = DecodeDrawingSheet(*png, 0.05, {}, 64'000'000);
  ASSERT_THAT(sheet, IsOk());
  EXPECT_FALSE(sheet->from_pdf);
  EXPECT_EQ(cv::norm(sheet->grey, img, cv::NORM_INF), 0);
  // The pixel limit holds for rasters too.
  EXPECT_THAT(DecodeDrawingSheet(*png, 0.05, {}, 100),
              StatusIs(absl::StatusCode::kInvalidArgument));
}

TEST(DrawingSheetTest, RefusalsNameTheirCause) {
  const std::string pdf = MakeTestPdf({TwoRoomPlanPage()});
  struct Case {
    std::string what;
    std::string bytes;
    double resolution_m;
    DrawingImportOptions options;
    int64_t max_pixels;
    std::string message;
  };
  const std::vector<Case> cases = {
      {"no scale", pdf, 0.02, PdfOptions(0), 64'000'000, "drawing.pdf_scale"},
      {"no such page", pdf, 0.02, PdfOptions(kScale, 3), 64'000'000, "has 1 page"},
      {"page 0", pdf, 0.02, PdfOptions(kScale, 0), 64'000'000, "drawing.pdf_page"},
      {"negative scale", pdf, 0.02, PdfOptions(-5), 64'000'000, "drawing.pdf_scale"},
      {"dpi too high", pdf, 0.0001, PdfOptions(), 64'000'000, "dpi"},
      {"dpi too low", pdf, 0.5, PdfOptions(), 64'000'000, "dpi"},
      {"bad resolution", pdf, 0, PdfOptions(), 64'000'000, "resolution"},
      {"not a PDF body", "%PDF-1.4\nthis is not a document\n", 0.02, PdfOptions(), 64'000'000,
       "PDF"},
  };
  for (const Case& c : cases) {
    absl::StatusOr<DrawingSheet> sheet =
        DecodeDrawingSheet(c.bytes, c.resolution_m, c.options, c.max_pixels);
    EXPECT_THAT(sheet, StatusIs(absl::StatusCode::kInvalidArgument)) << c.what;
    EXPECT_THAT(std::string(sheet.status().message()), HasSubstr(c.message)) << c.what;
  }
  // Over the pixel limit: refused before rendering, with the resolution
  // that fits (1050 x 1485 px at 0.02 m; 1e6 px fit at 0.025 m).
  absl::StatusOr<DrawingSheet> big = DecodeDrawingSheet(pdf, 0.02, PdfOptions(), 1'000'000);
  EXPECT_THAT(big, StatusIs(absl::StatusCode::kResourceExhausted));
  EXPECT_THAT(std::string(big.status().message()), HasSubstr("at least 0.0250 m"));
}

}  // namespace
}  // namespace floc::core
