// The FloorplanAdmin handlers against a real registry in a temp dir and a
// mocked SessionManager (for the "in use" checks), through a gRPC server on
// 127.0.0.1:0.
#include <gmock/gmock.h>
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/testing/pdf_writer.h"
#include "floc/v1/floorplan_admin.grpc.pb.h"
#include "server/options.h"
#include "server/services.h"
#include "server/testing/loopback_server.h"
#include "server/testing/mock_session_manager.h"

namespace floc::server {
namespace {

using ::testing::NiceMock;
using ::testing::Return;

std::string RoomPng() {
  cv::Mat img(60, 80, CV_8UC1, cv::Scalar(255));
  cv::rectangle(img, {0, 0}, {79, 59}, cv::Scalar(0), 2);
  cv::rectangle(img, {30, 20}, {40, 30}, cv::Scalar(0), cv::FILLED);
  std::vector<uchar> buf;
  cv::imencode(".png", img, buf);
  return std::string(buf.begin(), buf.end());
}

class FloorplanAdminHandlersTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("floc-admin-test-" + std::to_string(::getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    ASSERT_NO_FATAL_FAILURE(OpenRegistry());
    pool_ = std::make_unique<core::ThreadPool>(2, 8);
    ctx_.sessions = &mock_;
    ctx_.pool = pool_.get();
    ctx_.options = DefaultServerOptions();
    service_ = std::make_unique<FloorplanAdminService>(&ctx_);
    LoopbackServer started = StartLoopbackServer(service_.get());
    ASSERT_NE(started.server, nullptr);
    server_ = std::move(started.server);
    stub_ = v1::FloorplanAdmin::NewStub(started.channel);
  }
  // Opens the registry on dir_ and points the service's context at it.
  void OpenRegistry() {
    FloorplanRegistry::Options ro;
    ro.data_dir = dir_.string();
    auto reg = FloorplanRegistry::Open(ro, nullptr);
    ASSERT_TRUE(reg.ok()) << reg.status();
    registry_ = std::move(*reg);
    ctx_.registry = registry_.get();
  }
  // A restart: the registry closed and reopened on the same data dir.
  void RestartRegistry() {
    registry_.reset();
    OpenRegistry();
  }
  void TearDown() override {
    server_->Shutdown(std::chrono::system_clock::now() + std::chrono::seconds(2));
    pool_->Shutdown();
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }
  grpc::Status Upload(const std::string& id, const std::string& png,
                      v1::UploadFloorplanResponse* out, size_t chunk = 100) {
    v1::UploadMetadata m;
    m.set_id(id);
    m.set_format(v1::FLOORPLAN_FORMAT_RAW_IMAGE);
    m.set_resolution_m(0.05);
    return Upload(m, png, out, chunk);
  }
  // Uploads 'png' with 'meta' (its image_bytes set here).
  grpc::Status Upload(v1::UploadMetadata meta, const std::string& png,
                      v1::UploadFloorplanResponse* out, size_t chunk = 4096) {
    grpc::ClientContext c;
    auto w = stub_->UploadFloorplan(&c, out);
    v1::UploadFloorplanRequest r;
    meta.set_image_bytes(static_cast<int64_t>(png.size()));
    *r.mutable_metadata() = meta;
    w->Write(r);
    for (size_t off = 0; off < png.size(); off += chunk) {
      r.Clear();
      r.mutable_chunk()->set_part(v1::UPLOAD_PART_IMAGE);
      r.mutable_chunk()->set_offset(static_cast<int64_t>(off));
      r.mutable_chunk()->set_data(png.substr(off, chunk));
      if (!w->Write(r)) break;
    }
    w->WritesDone();
    return w->Finish();
  }

  std::filesystem::path dir_;
  NiceMock<MockSessionManager> mock_;
  std::unique_ptr<FloorplanRegistry> registry_;
  std::unique_ptr<core::ThreadPool> pool_;
  HandlerContext ctx_;
  std::unique_ptr<FloorplanAdminService> service_;
  std::unique_ptr<grpc::Server> server_;
  std::unique_ptr<v1::FloorplanAdmin::Stub> stub_;
};

TEST_F(FloorplanAdminHandlersTest, UploadGetListReportSizesAndSessions) {
  v1::UploadFloorplanResponse up;
  ASSERT_TRUE(Upload("room", RoomPng(), &up).ok());
  EXPECT_NEAR(up.floorplan().width_m(), 4.0, 1e-9);
  EXPECT_NEAR(up.floorplan().height_m(), 3.0, 1e-9);
  EXPECT_EQ(up.floorplan().format(), v1::FLOORPLAN_FORMAT_RAW_IMAGE);
  EXPECT_GT(up.floorplan().precompute().free_cells(), 0);
  EXPECT_CALL(mock_, CountSessionsUsing("room")).WillRepeatedly(Return(2));
  grpc::ClientContext c1, c2;
  v1::GetFloorplanRequest g;
  g.set_id("room");
  v1::FloorplanInfo info;
  ASSERT_TRUE(stub_->GetFloorplan(&c1, g, &info).ok());
  EXPECT_EQ(info.version(), up.floorplan().version());
  EXPECT_EQ(info.active_sessions(), 2);
  v1::ListFloorplansResponse list;
  ASSERT_TRUE(stub_->ListFloorplans(&c2, v1::ListFloorplansRequest(), &list).ok());
  ASSERT_EQ(list.floorplans_size(), 1);
}

// A raw drawing: a 12 m x 8 m, two-room building at 0.02 m/px on a 16 m x
// 12 m sheet with text and a grid line.
std::string DrawingPng() {
  cv::Mat s(600, 800, CV_8U, cv::Scalar(255));
  cv::rectangle(s, {100, 100}, {699, 499}, 0, cv::FILLED);
  cv::rectangle(s, {110, 110}, {689, 489}, 255, cv::FILLED);
  cv::rectangle(s, {397, 110}, {402, 489}, 150, cv::FILLED);
  cv::rectangle(s, {397, 280}, {402, 329}, 255, cv::FILLED);
  cv::putText(s, "OFFICE 1", {180, 300}, cv::FONT_HERSHEY_SIMPLEX, 0.6, 0, 1);
  cv::line(s, {0, 200}, {799, 200}, 60, 1);
  std::vector<uchar> buf;
  cv::imencode(".png", s, buf);
  return std::string(buf.begin(), buf.end());
}

TEST_F(FloorplanAdminHandlersTest, DrawingUploadIsExtractedCroppedAndReported) {
  v1::UploadMetadata m;
  m.set_id("sheet");
  m.set_format(v1::FLOORPLAN_FORMAT_DRAWING);
  m.set_resolution_m(0.02);
  m.mutable_origin()->set_x_m(10);
  v1::UploadFloorplanResponse up;
  grpc::Status st = Upload(m, DrawingPng(), &up);
  ASSERT_TRUE(st.ok()) << st.error_message();
  const v1::FloorplanInfo& f = up.floorplan();
  EXPECT_EQ(f.format(), v1::FLOORPLAN_FORMAT_DRAWING);
  // Cropped: 12 m of building + 2 x 0.5 m (+ a pixel or two of the grid
  // line's stub where it touches the outer wall).
  EXPECT_NEAR(f.width_m(), 13.0, 0.1);
  EXPECT_NEAR(f.height_m(), 9.0, 0.1);
  EXPECT_NEAR(f.world_from_map().x_m(), 10 + 2.0 - 0.5, 0.05);  // world frame kept
  EXPECT_EQ(f.drawing_import().sheet_width_px(), 800);
  EXPECT_NEAR(f.drawing_import().crop_width_px(), 650, 5);
  EXPECT_GT(f.drawing_import().removed_ink_fraction(), 0.0);
  EXPECT_NEAR(f.check().free_fraction(), 0.8, 0.1);
  // The same report after a restart (the import runs again on the stored sheet).
  ASSERT_NO_FATAL_FAILURE(RestartRegistry());
  auto entry = registry_->Get("sheet");
  ASSERT_TRUE(entry.ok());
  EXPECT_EQ((*entry)->version, f.version());
  EXPECT_EQ((*entry)->drawing_import.crop_width_px(), f.drawing_import().crop_width_px());
}

// A PDF drawing: rendered at the dpi its scale implies, then imported as a
// raster sheet; the report says which page and how.
TEST_F(FloorplanAdminHandlersTest, PdfDrawingUploadIsRenderedAtItsScale) {
  v1::UploadMetadata m;
  m.set_id("pdf");
  m.set_format(v1::FLOORPLAN_FORMAT_DRAWING);
  m.set_resolution_m(0.02);
  m.mutable_drawing()->set_pdf_scale(100);
  v1::UploadFloorplanResponse up;
  grpc::Status st = Upload(m, core::testing::MakeTestPdf({core::testing::TwoRoomPlanPage()}), &up);
  ASSERT_TRUE(st.ok()) << st.error_message();
  const v1::FloorplanInfo& f = up.floorplan();
  // The 8 x 6 m building plus the 0.5 m margins, at its place on the page.
  EXPECT_NEAR(f.width_m(), 9.0, 0.1);
  EXPECT_NEAR(f.height_m(), 7.0, 0.1);
  EXPECT_NEAR(f.world_from_map().x_m(), 3.5, 0.05);
  const v1::DrawingImportReport& d = f.drawing_import();
  EXPECT_EQ(d.pdf_page(), 1);
  EXPECT_EQ(d.pdf_pages(), 1);
  EXPECT_NEAR(d.pdf_dpi(), 127.0, 1e-9);
  EXPECT_NEAR(d.pdf_page_width_mm(), 210, 0.01);
  EXPECT_NEAR(d.sheet_width_px(), 1050, 1);
  // After a restart the stored PDF is rendered and imported again, the same.
  ASSERT_NO_FATAL_FAILURE(RestartRegistry());
  auto entry = registry_->Get("pdf");
  ASSERT_TRUE(entry.ok());
  EXPECT_EQ((*entry)->version, f.version());
  EXPECT_EQ((*entry)->drawing_import.pdf_dpi(), d.pdf_dpi());
  EXPECT_EQ((*entry)->drawing_import.crop_width_px(), d.crop_width_px());
  // Without the scale the PDF is not metric: refused, naming the option.
  m.set_id("pdf-noscale");
  m.clear_drawing();
  st = Upload(m, core::testing::MakeTestPdf({core::testing::TwoRoomPlanPage()}), &up);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(st.error_message().find("pdf_scale"), std::string::npos) << st.error_message();
  // A page past the end, likewise.
  m.mutable_drawing()->set_pdf_scale(100);
  m.mutable_drawing()->set_pdf_page(2);
  st = Upload(m, core::testing::MakeTestPdf({core::testing::TwoRoomPlanPage()}), &up);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(st.error_message().find("1 page"), std::string::npos) << st.error_message();
}

TEST_F(FloorplanAdminHandlersTest, UploadWarnsAndBadDrawingOptionsNameTheField) {
  v1::UploadFloorplanResponse up;
  ASSERT_TRUE(Upload("room", RoomPng(), &up).ok());
  bool few_openings = false;
  for (const auto& w : up.floorplan().check().warnings())
    few_openings |= w.code() == "few_openings";
  EXPECT_TRUE(few_openings);
  v1::UploadMetadata m;
  m.set_id("bad");
  m.set_format(v1::FLOORPLAN_FORMAT_DRAWING);
  m.set_resolution_m(0.02);
  m.mutable_drawing()->set_ink_threshold(999);
  v1::UploadFloorplanResponse out;
  grpc::Status st = Upload(m, DrawingPng(), &out);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(st.error_message().find("ink_threshold"), std::string::npos) << st.error_message();
  // A blank sheet has nothing to import.
  cv::Mat blank(100, 100, CV_8U, cv::Scalar(255));
  std::vector<uchar> buf;
  cv::imencode(".png", blank, buf);
  m.clear_drawing();
  st = Upload(m, std::string(buf.begin(), buf.end()), &out);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
}

TEST_F(FloorplanAdminHandlersTest, F3LocPngTakesAResolution) {
  v1::UploadMetadata m;
  m.set_id("f3");
  m.set_format(v1::FLOORPLAN_FORMAT_F3LOC_PNG);
  v1::UploadFloorplanResponse up;
  ASSERT_TRUE(Upload(m, RoomPng(), &up).ok());
  EXPECT_NEAR(up.floorplan().width_m(), 0.8, 1e-9);  // F3Loc's 0.01 m/px
  m.set_resolution_m(0.05);
  ASSERT_TRUE(Upload(m, RoomPng(), &up).ok());
  EXPECT_NEAR(up.floorplan().width_m(), 4.0, 1e-9);
  m.set_resolution_m(-1);
  EXPECT_EQ(Upload(m, RoomPng(), &up).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
}

TEST_F(FloorplanAdminHandlersTest, DeleteRefusedWhileInUseUnlessForced) {
  v1::UploadFloorplanResponse up;
  ASSERT_TRUE(Upload("room", RoomPng(), &up).ok());
  EXPECT_CALL(mock_, CountSessionsUsing("room")).WillRepeatedly(Return(1));
  EXPECT_CALL(mock_, CloseSessionsUsing("room")).WillOnce(Return(1));
  grpc::ClientContext c1, c2, c3;
  v1::DeleteFloorplanRequest d;
  d.set_id("room");
  v1::DeleteFloorplanResponse dr;
  EXPECT_EQ(stub_->DeleteFloorplan(&c1, d, &dr).error_code(),
            grpc::StatusCode::FAILED_PRECONDITION);
  d.set_force(true);
  ASSERT_TRUE(stub_->DeleteFloorplan(&c2, d, &dr).ok());
  EXPECT_EQ(dr.closed_sessions(), 1);
  v1::GetFloorplanRequest g;
  g.set_id("room");
  v1::FloorplanInfo info;
  EXPECT_EQ(stub_->GetFloorplan(&c3, g, &info).error_code(), grpc::StatusCode::NOT_FOUND);
}

// A PNG header of 10000 x 10000 pixels (inside max_floorplan_pixels) at
// 0.05 m/px, followed by bytes that do not decode: 25 M cells x 36 headings.
std::string HugeMapHeaderOnly() {
  std::string b("\x89PNG\r\n\x1a\n", 8);
  b += std::string("\x00\x00\x00\x0d", 4) + "IHDR";
  b += std::string("\x00\x00\x27\x10", 4) + std::string("\x00\x00\x27\x10", 4);  // 10000
  b += std::string("\x08\x00\x00\x00\x00", 5) + std::string(4, '\0');            // gray8, CRC
  b += std::string(2000, '\x55');
  return b;
}

// The precompute bomb is refused from the header, before decoding: the
// answer names the cost limit, not the undecodable body.
TEST_F(FloorplanAdminHandlersTest, PrecomputeCostIsRefusedBeforeDecoding) {
  v1::UploadFloorplanResponse resp;
  const grpc::Status s = Upload("huge", HugeMapHeaderOnly(), &resp, 1000);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED) << s.error_message();
  EXPECT_THAT(s.error_message(), ::testing::HasSubstr("limits.max_ray_table_cells"));
  EXPECT_THAT(s.error_message(), ::testing::HasSubstr("900000000 cell-headings"));
}

TEST_F(FloorplanAdminHandlersTest, UndecodableUploadIsInvalidAndLeavesNothing) {
  v1::UploadFloorplanResponse up;
  EXPECT_EQ(Upload("junk", std::string(300, 'x'), &up).error_code(),
            grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_EQ(registry_->size(), 0);
  EXPECT_TRUE(std::filesystem::is_empty(dir_ / "tmp"));
}

}  // namespace
}  // namespace floc::server
