// The Localization handlers against a mocked SessionManager, through a real
// gRPC server on 127.0.0.1:0 (so the reactors run as in production): request
// validation happens before the manager is called, manager errors map to
// their gRPC codes, and estimates carry what the session returned.
#include <gmock/gmock.h>
#include <grpcpp/grpcpp.h>
#include <grpcpp/impl/client_unary_call.h>
#include <gtest/gtest.h>

#include <atomic>
#include <condition_variable>
#include <mutex>
#include <optional>
#include <thread>

#include "floc/v1/localization.grpc.pb.h"
#include "server/options.h"
#include "server/services.h"
#include "server/testing/loopback_server.h"
#include "server/testing/mock_session_manager.h"

namespace floc::server {
namespace {

using ::testing::_;
using ::testing::Field;
using ::testing::Invoke;
using ::testing::Return;
using ::testing::StrictMock;

class LocalizationHandlersTest : public ::testing::Test {
 protected:
  void Start(int workers = 2, int queue = 8) {
    pool_ = std::make_unique<core::ThreadPool>(workers, queue);
    ctx_.sessions = &mock_;
    ctx_.pool = pool_.get();
    ctx_.options = DefaultServerOptions();
    service_ = std::make_unique<LocalizationService>(&ctx_);
    LoopbackServer started = StartLoopbackServer(service_.get());
    ASSERT_NE(started.server, nullptr);
    server_ = std::move(started.server);
    channel_ = started.channel;
    stub_ = v1::Localization::NewStub(started.channel);
  }
  void TearDown() override {
    if (server_) server_->Shutdown(std::chrono::system_clock::now() + std::chrono::seconds(2));
    if (pool_) pool_->Shutdown();
  }
  static v1::CreateSessionRequest GoodCreate() {
    v1::CreateSessionRequest r;
    r.set_floorplan_id("fp");
    r.set_observation_kind(v1::OBSERVATION_KIND_RAYS);
    auto* k = r.mutable_intrinsics();
    k->set_fx(100), k->set_fy(100), k->set_cx(80), k->set_cy(60), k->set_width(160),
        k->set_height(120);
    return r;
  }
  static v1::Frame RaysFrame(uint64_t seq, const std::string& session = "s-1") {
    v1::Frame f;
    f.set_session_id(session);
    f.set_sequence(seq);
    auto* r = f.mutable_rays();
    for (double b : {-0.5, 0.0, 0.5}) {
      r->add_bearings_rad(b);
      r->add_ranges_m(2.0);
    }
    return f;
  }
  grpc::Status Create(const v1::CreateSessionRequest& req, v1::SessionInfo* out) {
    grpc::ClientContext c;
    c.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
    return stub_->CreateSession(&c, req, out);
  }
  // Streams 'frames' lock-step; returns the final status and the estimates.
  grpc::Status Stream(const std::vector<v1::Frame>& frames, std::vector<v1::Estimate>* out,
                      const std::string& metadata_session = "") {
    grpc::ClientContext c;
    c.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
    if (!metadata_session.empty()) c.AddMetadata("x-floc-session", metadata_session);
    auto stream = stub_->Localize(&c);
    for (const auto& f : frames) {
      if (!stream->Write(f)) break;
      v1::Estimate e;
      if (!stream->Read(&e)) break;
      out->push_back(e);
    }
    stream->WritesDone();
    return stream->Finish();
  }

  StrictMock<MockSessionManager> mock_;
  std::unique_ptr<core::ThreadPool> pool_;
  HandlerContext ctx_;
  std::unique_ptr<LocalizationService> service_;
  std::unique_ptr<grpc::Server> server_;
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<v1::Localization::Stub> stub_;
};

TEST_F(LocalizationHandlersTest, CreateSessionConvertsAndReturnsInfo) {
  Start();
  SessionSnapshot snap;
  snap.session_id = "s-1";
  snap.floorplan_id = "fp";
  snap.floorplan_version = "abc";
  snap.kind = ObservationKind::kRays;
  EXPECT_CALL(mock_, CreateSession(Field(&SessionSpec::floorplan_id, "fp"))).WillOnce(Return(snap));
  v1::SessionInfo info;
  ASSERT_TRUE(Create(GoodCreate(), &info).ok());
  EXPECT_EQ(info.session_id(), "s-1");
  EXPECT_EQ(info.floorplan_version(), "abc");
  EXPECT_EQ(info.idle_timeout_s(), 600);
}

TEST_F(LocalizationHandlersTest, CreateSessionRejectsBadRequestsBeforeTheManager) {
  Start();  // StrictMock: any manager call fails the test
  v1::SessionInfo info;
  auto r = GoodCreate();
  r.mutable_intrinsics()->set_fx(0);
  EXPECT_EQ(Create(r, &info).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  r = GoodCreate();
  r.set_floorplan_id("");
  EXPECT_EQ(Create(r, &info).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  r = GoodCreate();
  r.set_observation_kind(v1::OBSERVATION_KIND_UNSPECIFIED);
  EXPECT_EQ(Create(r, &info).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  r = GoodCreate();
  r.mutable_initial_pose()->set_sigma_xy_m(-1);
  EXPECT_EQ(Create(r, &info).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
}

TEST_F(LocalizationHandlersTest, ManagerErrorsKeepTheirCodes) {
  Start();
  EXPECT_CALL(mock_, CreateSession(_))
      .WillOnce(Return(absl::NotFoundError("floorplan 'fp' not found")))
      .WillOnce(Return(absl::ResourceExhaustedError("cap")))
      .WillOnce(Return(absl::FailedPreconditionError("no model")));
  v1::SessionInfo info;
  grpc::Status s = Create(GoodCreate(), &info);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::NOT_FOUND);
  EXPECT_EQ(s.error_message(), "floorplan 'fp' not found");
  EXPECT_EQ(Create(GoodCreate(), &info).error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  EXPECT_EQ(Create(GoodCreate(), &info).error_code(), grpc::StatusCode::FAILED_PRECONDITION);
}

TEST_F(LocalizationHandlersTest, LocalizeStreamsEstimatesInOrder) {
  Start();
  EXPECT_CALL(mock_, ProcessFrame("s-1", _))
      .Times(3)
      .WillRepeatedly(
          Invoke([](const std::string&, const FrameInput& in) -> absl::StatusOr<FrameResult> {
            FrameResult r;
            r.sequence = in.sequence;
            r.result.estimate.pose = {1.0 * in.sequence, 2.0, 0.5};
            r.result.estimate.status = core::TrackStatus::kTracking;
            r.floorplan_version = "v";
            r.model_version = "rays-v1";
            const auto* rays = std::get_if<core::Rays>(&in.observation);
            EXPECT_TRUE(rays != nullptr && rays->size() == 3u);
            return r;
          }));
  std::vector<v1::Estimate> out;
  grpc::Status s = Stream({RaysFrame(1), RaysFrame(2), RaysFrame(3)}, &out);
  ASSERT_TRUE(s.ok()) << s.error_message();
  ASSERT_EQ(out.size(), 3u);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(out[i].sequence(), i + 1u);
    EXPECT_DOUBLE_EQ(out[i].pose().x_m(), i + 1.0);
    EXPECT_EQ(out[i].status(), v1::TRACK_STATUS_TRACKING);
    EXPECT_EQ(out[i].model_version(), "rays-v1");
  }
}

TEST_F(LocalizationHandlersTest, PipelinedFramesAreAnsweredInOrder) {
  Start();
  EXPECT_CALL(mock_, ProcessFrame("s-1", _))
      .Times(6)
      .WillRepeatedly(
          Invoke([](const std::string&, const FrameInput& in) -> absl::StatusOr<FrameResult> {
            std::this_thread::sleep_for(std::chrono::milliseconds(5));
            FrameResult r;
            r.sequence = in.sequence;
            return r;
          }));
  grpc::ClientContext c;
  c.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
  auto stream = stub_->Localize(&c);
  for (uint64_t i = 1; i <= 6; ++i) ASSERT_TRUE(stream->Write(RaysFrame(i)));
  stream->WritesDone();
  v1::Estimate e;
  uint64_t expected = 1;
  while (stream->Read(&e)) EXPECT_EQ(e.sequence(), expected++);
  EXPECT_EQ(expected, 7u);
  EXPECT_TRUE(stream->Finish().ok());
}

TEST_F(LocalizationHandlersTest, LocalizeTakesTheSessionFromMetadata) {
  Start();
  EXPECT_CALL(mock_, ProcessFrame("s-md", _)).WillOnce(Return(FrameResult{}));
  std::vector<v1::Estimate> out;
  ASSERT_TRUE(Stream({RaysFrame(1, "")}, &out, "s-md").ok());
  out.clear();
  // A frame naming another session than the metadata is refused.
  EXPECT_EQ(Stream({RaysFrame(1, "s-other")}, &out, "s-md").error_code(),
            grpc::StatusCode::INVALID_ARGUMENT);
}

TEST_F(LocalizationHandlersTest, LocalizeRejectsInvalidFramesBeforeTheManager) {
  Start();
  std::vector<v1::Estimate> out;
  v1::Frame f = RaysFrame(1);
  f.mutable_gravity()->set_y(std::nan(""));
  EXPECT_EQ(Stream({f}, &out).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  f = RaysFrame(1);
  f.mutable_relative_pose()->mutable_rotation()->set_w(1.0);
  f.mutable_relative_pose()->mutable_translation_m()->set_z(std::nan(""));
  EXPECT_EQ(Stream({f}, &out).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  f = RaysFrame(1, "");
  EXPECT_EQ(Stream({f}, &out).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  f = RaysFrame(1);
  f.clear_rays();
  EXPECT_EQ(Stream({f}, &out).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_TRUE(out.empty());
}

TEST_F(LocalizationHandlersTest, LocalizeEndsWithTheManagersError) {
  Start();
  EXPECT_CALL(mock_, ProcessFrame(_, _))
      .WillOnce(Return(FrameResult{}))
      .WillOnce(Return(absl::NotFoundError("session 's-1' not found")));
  std::vector<v1::Estimate> out;
  grpc::Status s = Stream({RaysFrame(1), RaysFrame(2), RaysFrame(3)}, &out);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::NOT_FOUND);
  EXPECT_EQ(out.size(), 1u);
}

// Overload costs a frame, not the stream: with the only worker busy a frame
// is answered DROPPED_BUSY at once, the stream stays open, and the dropped
// frame's motion reaches the session composed into the next frame's.
TEST_F(LocalizationHandlersTest, SaturatedPoolDropsTheFrameAndKeepsTheStream) {
  Start(/*workers=*/1, /*queue=*/0);
  std::mutex mu;
  std::condition_variable cv;
  bool release = false, started = false;
  ASSERT_TRUE(pool_->TrySchedule([&] {
    std::unique_lock<std::mutex> l(mu);
    started = true;
    cv.notify_all();
    cv.wait(l, [&] { return release; });
  }));
  {
    std::unique_lock<std::mutex> l(mu);
    cv.wait(l, [&] { return started; });
  }
  auto with_motion = [](v1::Frame f, double forward_m) {
    f.mutable_gravity()->set_y(1.0);
    f.mutable_relative_pose()->mutable_translation_m()->set_z(forward_m);
    f.mutable_relative_pose()->mutable_rotation()->set_w(1.0);
    return f;
  };
  grpc::ClientContext c;
  c.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
  auto stream = stub_->Localize(&c);
  ASSERT_TRUE(stream->Write(with_motion(RaysFrame(1), 0.5)));
  v1::Estimate dropped;
  ASSERT_TRUE(stream->Read(&dropped));
  EXPECT_EQ(dropped.sequence(), 1u);
  EXPECT_EQ(dropped.disposition(), v1::FRAME_DISPOSITION_DROPPED_BUSY);
  EXPECT_THAT(dropped.disposition_detail(), ::testing::HasSubstr("busy"));
  // Unary calls have no stream to keep: they still answer RESOURCE_EXHAUSTED.
  v1::SessionInfo info;
  EXPECT_EQ(Create(GoodCreate(), &info).error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  {
    std::lock_guard<std::mutex> l(mu);
    release = true;
  }
  cv.notify_all();
  while (pool_->running() > 0 || pool_->queued() > 0) std::this_thread::yield();

  std::optional<Eigen::Isometry3d> seen;
  EXPECT_CALL(mock_, ProcessFrame("s-1", Field(&FrameInput::sequence, 2u)))
      .WillOnce(Invoke([&](const std::string&, const FrameInput& in) {
        seen = in.relative_pose;
        FrameResult r;
        r.sequence = in.sequence;
        return r;
      }));
  ASSERT_TRUE(stream->Write(with_motion(RaysFrame(2), 0.25)));
  v1::Estimate processed;
  ASSERT_TRUE(stream->Read(&processed));
  EXPECT_EQ(processed.sequence(), 2u);
  EXPECT_EQ(processed.disposition(), v1::FRAME_DISPOSITION_PROCESSED);
  stream->WritesDone();
  EXPECT_TRUE(stream->Finish().ok());
  ASSERT_TRUE(seen.has_value());
  EXPECT_NEAR(seen->translation().z(), 0.75, 1e-12);  // 0.5 dropped + 0.25 own
}

// Bytes that are no protobuf, sent where a message is expected.
grpc::ByteBuffer Garbage() {
  // Field 1 with wire type 7 (undefined), then a truncated varint.
  static const char kBytes[] = "\x0f\xff\xff\xff";
  grpc::Slice slice(kBytes, sizeof(kBytes) - 1);
  return grpc::ByteBuffer(&slice, 1);
}

// A malformed message is INVALID_ARGUMENT with a message on every RPC, never
// UNIMPLEMENTED or a silent OK (StrictMock: no manager call happens).
TEST_F(LocalizationHandlersTest, GarbageBytesAreInvalidArgumentOnEveryRpc) {
  Start();
  for (const char* method :
       {"/floc.v1.Localization/CreateSession", "/floc.v1.Localization/GetSession",
        "/floc.v1.Localization/CloseSession", "/floc.v1.Localization/GetPosterior"}) {
    grpc::ClientContext c;
    c.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
    grpc::ByteBuffer response;
    const grpc::Status s = grpc::internal::BlockingUnaryCall<grpc::ByteBuffer, grpc::ByteBuffer>(
        channel_.get(),
        grpc::internal::RpcMethod(method, grpc::internal::RpcMethod::NORMAL_RPC, channel_), &c,
        Garbage(), &response);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << method;
    EXPECT_THAT(s.error_message(), ::testing::HasSubstr("not a valid protobuf")) << method;
  }
  grpc::ClientContext c;
  c.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
  std::unique_ptr<grpc::ClientReaderWriter<grpc::ByteBuffer, grpc::ByteBuffer>> stream(
      grpc::internal::ClientReaderWriterFactory<grpc::ByteBuffer, grpc::ByteBuffer>::Create(
          channel_.get(),
          grpc::internal::RpcMethod("/floc.v1.Localization/Localize",
                                    grpc::internal::RpcMethod::BIDI_STREAMING, channel_),
          &c));
  ASSERT_TRUE(stream->Write(Garbage()));
  grpc::ByteBuffer estimate;
  EXPECT_FALSE(stream->Read(&estimate));
  const grpc::Status s = stream->Finish();
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(s.error_message(), ::testing::HasSubstr("message 1 of the stream is not a valid"));
}

TEST_F(LocalizationHandlersTest, SessionRpcs) {
  Start();
  SessionSnapshot snap;
  snap.session_id = "s-1";
  snap.frames = 7;
  EXPECT_CALL(mock_, GetSession("s-1")).WillOnce(Return(snap));
  EXPECT_CALL(mock_, CloseSession("s-1")).WillOnce(Return(snap));
  EXPECT_CALL(mock_, CloseSession("s-2")).WillOnce(Return(absl::NotFoundError("nope")));
  EXPECT_CALL(mock_, RenderPosterior("s-1", 64))
      .WillOnce(Return(PosteriorImage{"png", 4, 3, 0.1, {}}));
  grpc::ClientContext c1, c2, c3, c4, c5;
  v1::GetSessionRequest g;
  g.set_session_id("s-1");
  v1::SessionInfo info;
  ASSERT_TRUE(stub_->GetSession(&c1, g, &info).ok());
  EXPECT_EQ(info.frames(), 7u);
  v1::CloseSessionRequest cl;
  cl.set_session_id("s-1");
  v1::CloseSessionResponse cr;
  ASSERT_TRUE(stub_->CloseSession(&c2, cl, &cr).ok());
  EXPECT_EQ(cr.frames(), 7u);
  cl.set_session_id("s-2");
  EXPECT_EQ(stub_->CloseSession(&c3, cl, &cr).error_code(), grpc::StatusCode::NOT_FOUND);
  v1::GetPosteriorRequest p;
  p.set_session_id("s-1");
  p.set_max_side_px(64);
  v1::GetPosteriorResponse pr;
  ASSERT_TRUE(stub_->GetPosterior(&c4, p, &pr).ok());
  EXPECT_EQ(pr.png(), "png");
  EXPECT_EQ(pr.width_px(), 4u);
  p.set_max_side_px(5);  // out of range: refused before the manager
  EXPECT_EQ(stub_->GetPosterior(&c5, p, &pr).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
}

}  // namespace
}  // namespace floc::server
