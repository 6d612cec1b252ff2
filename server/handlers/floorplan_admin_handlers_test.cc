// The FloorplanAdmin handlers against a real registry in a temp dir and a
// mocked SessionManager (for the "in use" checks), through a gRPC server on
// 127.0.0.1:0.
#include <gmock/gmock.h>
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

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
    FloorplanRegistry::Options ro;
    ro.data_dir = dir_.string();
    auto reg = FloorplanRegistry::Open(ro, nullptr);
    ASSERT_TRUE(reg.ok()) << reg.status();
    registry_ = std::move(*reg);
    pool_ = std::make_unique<WorkerPool>(2, 8);
    ctx_.sessions = &mock_;
    ctx_.registry = registry_.get();
    ctx_.pool = pool_.get();
    ctx_.options = DefaultServerOptions();
    service_ = std::make_unique<FloorplanAdminService>(&ctx_);
    LoopbackServer started = StartLoopbackServer(service_.get());
    ASSERT_NE(started.server, nullptr);
    server_ = std::move(started.server);
    stub_ = v1::FloorplanAdmin::NewStub(started.channel);
  }
  void TearDown() override {
    server_->Shutdown(std::chrono::system_clock::now() + std::chrono::seconds(2));
    pool_->Shutdown();
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }
  grpc::Status Upload(const std::string& id, const std::string& png,
                      v1::UploadFloorplanResponse* out, size_t chunk = 100) {
    grpc::ClientContext c;
    auto w = stub_->UploadFloorplan(&c, out);
    v1::UploadFloorplanRequest r;
    auto* m = r.mutable_metadata();
    m->set_id(id);
    m->set_format(v1::FLOORPLAN_FORMAT_RAW_IMAGE);
    m->set_resolution_m(0.05);
    m->set_image_bytes(static_cast<int64_t>(png.size()));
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
  std::unique_ptr<WorkerPool> pool_;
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
