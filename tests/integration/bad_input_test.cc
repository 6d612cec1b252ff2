// Every bad-input path returns its documented status code (see the .proto
// comments), and none of them disturbs the server or the session.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <limits>

#include "core/file_util.h"
#include "sdk/dataset_frames.h"
#include "tests/integration/test_env.h"

namespace floc::testing {
namespace {

using absl::StatusCode;
using sdk::FlocClient;
using ::testing::HasSubstr;

class BadInputTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    auto scene = LoadFirstScene(TestDataset());
    ASSERT_TRUE(scene.ok()) << scene.status();
    scene_ = new sim::F3LocScene(std::move(*scene));
  }
  void SetUp() override {
    v1::ServerOptions o = TestServerOptions(dir_.path());
    o.mutable_limits()->set_max_image_dimension(512);
    o.mutable_limits()->set_max_message_bytes(1 << 20);
    o.mutable_limits()->set_max_upload_bytes(4 << 20);
    o.mutable_limits()->set_max_rays(256);
    o.mutable_sessions()->set_max_sessions(3);
    server_ = StartServer(o);
    ASSERT_NE(server_, nullptr);
    client_ = std::make_unique<FlocClient>(server_->address(), std::chrono::seconds(30));
    ASSERT_TRUE(UploadScene(*client_, *scene_, "bldg").ok());
    auto s = client_->CreateSession(Req(v1::OBSERVATION_KIND_DEPTH));
    ASSERT_TRUE(s.ok()) << s.status();
    session_ = s->session_id();
  }
  v1::CreateSessionRequest Req(v1::ObservationKind kind) const {
    return SessionRequest("bldg", scene_->intrinsics, kind);
  }
  v1::Frame GoodFrame(size_t i = 0, v1::ObservationKind kind = v1::OBSERVATION_KIND_DEPTH) const {
    sdk::FrameBuildOptions opts;
    opts.kind = kind;
    auto f = sdk::BuildFrame(*scene_, i, opts);
    EXPECT_TRUE(f.ok()) << f.status();
    return *f;
  }
  // Opens a stream on 'session' and sends 'frame'; the status of its estimate.
  absl::Status Send(const std::string& session, const v1::Frame& frame) {
    auto stream = client_->OpenLocalize(session, std::chrono::seconds(30));
    if (!stream.ok()) return stream.status();
    absl::StatusOr<v1::Estimate> e = (*stream)->Step(frame);
    if (!e.ok()) return e.status();
    return (*stream)->Finish();
  }
  StatusCode SendCode(const v1::Frame& frame) { return Send(session_, frame).code(); }
  StatusCode UploadCode(const std::vector<v1::UploadFloorplanRequest>& messages) {
    grpc::ClientContext context;
    context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(30));
    v1::UploadFloorplanResponse response;
    auto stub = v1::FloorplanAdmin::NewStub(client_->channel());
    auto writer = stub->UploadFloorplan(&context, &response);
    for (const auto& m : messages) {
      if (!writer->Write(m)) break;
    }
    writer->WritesDone();
    return static_cast<StatusCode>(writer->Finish().error_code());
  }

  static sim::F3LocScene* scene_;
  TempDir dir_;
  std::unique_ptr<server::FlocServer> server_;
  std::unique_ptr<FlocClient> client_;
  std::string session_;
};
sim::F3LocScene* BadInputTest::scene_ = nullptr;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

v1::UploadFloorplanRequest Meta(int64_t image_bytes) {
  v1::UploadFloorplanRequest r;
  auto* m = r.mutable_metadata();
  m->set_id("up");
  m->set_format(v1::FLOORPLAN_FORMAT_RAW_IMAGE);
  m->set_resolution_m(0.05);
  m->set_image_bytes(image_bytes);
  return r;
}
v1::UploadFloorplanRequest Chunk(int64_t offset, const std::string& data) {
  v1::UploadFloorplanRequest r;
  r.mutable_chunk()->set_part(v1::UPLOAD_PART_IMAGE);
  r.mutable_chunk()->set_offset(offset);
  r.mutable_chunk()->set_data(data);
  return r;
}

TEST_F(BadInputTest, UnknownIds) {
  EXPECT_EQ(
      client_->CreateSession(SessionRequest("nope", scene_->intrinsics, v1::OBSERVATION_KIND_DEPTH))
          .status()
          .code(),
      StatusCode::kNotFound);
  EXPECT_EQ(client_->GetFloorplan("nope").status().code(), StatusCode::kNotFound);
  EXPECT_EQ(client_->DeleteFloorplan("nope", false).status().code(), StatusCode::kNotFound);
  EXPECT_EQ(client_->GetFloorplan("../etc").status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(client_->GetSession("s-unknown").status().code(), StatusCode::kNotFound);
  EXPECT_EQ(client_->CloseSession("s-unknown").status().code(), StatusCode::kNotFound);
  EXPECT_EQ(client_->GetPosterior("s-unknown").status().code(), StatusCode::kNotFound);
  EXPECT_EQ(client_->GetSession("").status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(Send("s-unknown", GoodFrame()).code(), StatusCode::kNotFound);
  auto req = Req(v1::OBSERVATION_KIND_DEPTH);
  req.set_floorplan_version(std::string(64, '0'));
  EXPECT_EQ(client_->CreateSession(req).status().code(), StatusCode::kNotFound);
}

TEST_F(BadInputTest, SessionIdMissingOrMismatched) {
  v1::Frame f = GoodFrame();
  EXPECT_EQ(Send("", f).code(), StatusCode::kInvalidArgument);
  f.set_session_id("s-other");
  EXPECT_EQ(SendCode(f), StatusCode::kInvalidArgument);
}

TEST_F(BadInputTest, BadImages) {
  v1::Frame f = GoodFrame();
  f.mutable_depth()->set_data("definitely not a png");
  EXPECT_EQ(SendCode(f), StatusCode::kInvalidArgument);
  // A valid PNG of the wrong size for the session's camera.
  auto map_png = core::ReadFile(scene_->path + "/map_ros.png");
  ASSERT_TRUE(map_png.ok());
  f.mutable_depth()->set_data(*map_png);
  EXPECT_EQ(SendCode(f), StatusCode::kInvalidArgument);
  // A PNG header that claims 20000 x 20000 pixels: refused before decoding.
  std::string huge = GoodFrame().depth().data().substr(0, 33);
  auto put32 = [&](size_t at, uint32_t v) {
    for (int k = 0; k < 4; ++k) huge[at + k] = static_cast<char>((v >> (24 - 8 * k)) & 0xff);
  };
  put32(16, 20000);
  put32(20, 20000);
  f.mutable_depth()->set_data(huge + std::string(64, '\0'));
  EXPECT_EQ(SendCode(f), StatusCode::kResourceExhausted);
  // Raw float32 with the wrong byte count, and too-large declared size.
  f.mutable_depth()->set_encoding(v1::DepthImage::ENCODING_RAW_FLOAT32);
  f.mutable_depth()->set_width(scene_->intrinsics.width);
  f.mutable_depth()->set_height(scene_->intrinsics.height);
  f.mutable_depth()->set_data(std::string(100, '\0'));
  EXPECT_EQ(SendCode(f), StatusCode::kInvalidArgument);
  f.mutable_depth()->set_width(100000);
  EXPECT_EQ(SendCode(f), StatusCode::kResourceExhausted);
  f.mutable_depth()->set_encoding(v1::DepthImage::ENCODING_UNSPECIFIED);
  EXPECT_EQ(SendCode(f), StatusCode::kInvalidArgument);
}

// RGB frames through the learned encoder: every bad frame keeps its status
// and the session stays usable for the next good frame.
TEST_F(BadInputTest, BadRgbFrames) {
  const std::string model = TestModelDir();
  if (!std::filesystem::exists(model + "/manifest.json")) GTEST_SKIP() << "no model at " << model;
  server_.reset();
  v1::ServerOptions o = TestServerOptions(dir_.path());
  o.mutable_limits()->set_max_image_dimension(512);
  o.set_model_dir(model);
  server_ = StartServer(o);
  ASSERT_NE(server_, nullptr);
  client_ = std::make_unique<FlocClient>(server_->address(), std::chrono::seconds(30));
  auto s = client_->CreateSession(Req(v1::OBSERVATION_KIND_RGB));
  ASSERT_TRUE(s.ok()) << s.status();
  const std::string rgb_session = s->session_id();
  auto stream = client_->OpenLocalize(rgb_session, std::chrono::seconds(60));
  ASSERT_TRUE(stream.ok());
  uint64_t seq = 1;
  auto step = [&](v1::Frame f) {
    f.set_sequence(seq++);
    return (*stream)->Step(f).status();
  };
  // A good frame first.
  ASSERT_TRUE(step(GoodFrame(0, v1::OBSERVATION_KIND_RGB)).ok());
  // Bad frames end the stream with their code; reopen after each.
  auto expect_code = [&](v1::Frame f, StatusCode code, const char* what) {
    EXPECT_EQ(step(std::move(f)).code(), code) << what;
    (void)(*stream)->Finish();
    stream = client_->OpenLocalize(rgb_session, std::chrono::seconds(60));
    ASSERT_TRUE(stream.ok());
  };
  v1::Frame f = GoodFrame(1, v1::OBSERVATION_KIND_RGB);
  f.mutable_rgb()->set_data("\xff\xd8\xff\xe0 not really a jpeg");
  expect_code(f, StatusCode::kInvalidArgument, "corrupt JPEG");
  // A truncated real PNG.
  f = GoodFrame(1, v1::OBSERVATION_KIND_RGB);
  f.mutable_rgb()->set_data(f.rgb().data().substr(0, f.rgb().data().size() / 2));
  expect_code(f, StatusCode::kInvalidArgument, "truncated PNG");
  // A valid image of the wrong size for the session's camera.
  auto map_png = core::ReadFile(scene_->path + "/map_ros.png");
  ASSERT_TRUE(map_png.ok());
  f = GoodFrame(1, v1::OBSERVATION_KIND_RGB);
  f.mutable_rgb()->set_data(*map_png);
  expect_code(f, StatusCode::kInvalidArgument, "wrong size");
  f = GoodFrame(1, v1::OBSERVATION_KIND_RGB);
  f.clear_gravity();
  expect_code(f, StatusCode::kInvalidArgument, "missing gravity");
  f = GoodFrame(1, v1::OBSERVATION_KIND_RGB);
  f.mutable_rgb()->clear_data();
  expect_code(f, StatusCode::kInvalidArgument, "empty image");
  // A depth frame in an RGB session.
  expect_code(GoodFrame(1, v1::OBSERVATION_KIND_DEPTH), StatusCode::kInvalidArgument,
              "depth frame in an RGB session");
  // The session still works.
  EXPECT_TRUE(step(GoodFrame(1, v1::OBSERVATION_KIND_RGB)).ok());
  (void)(*stream)->Finish();
}

TEST_F(BadInputTest, OversizeMessage) {
  v1::Frame f = GoodFrame();
  f.mutable_depth()->set_data(std::string(2 << 20, 'x'));
  EXPECT_EQ(SendCode(f), StatusCode::kResourceExhausted);
}

TEST_F(BadInputTest, BadGravity) {
  v1::Frame f = GoodFrame();
  f.mutable_gravity()->set_x(kNaN);
  EXPECT_EQ(SendCode(f), StatusCode::kInvalidArgument);
  f = GoodFrame();
  f.mutable_gravity()->set_y(3.0);  // not unit
  EXPECT_EQ(SendCode(f), StatusCode::kInvalidArgument);
  f = GoodFrame();
  f.mutable_gravity()->set_x(1.0);  // sideways: 90 degrees from +y
  f.mutable_gravity()->set_y(0.0);
  f.mutable_gravity()->set_z(0.0);
  EXPECT_EQ(SendCode(f), StatusCode::kInvalidArgument);
  f = GoodFrame();
  f.clear_gravity();  // required for depth
  EXPECT_EQ(SendCode(f), StatusCode::kInvalidArgument);
}

TEST_F(BadInputTest, BadPoses) {
  v1::Frame f = GoodFrame(1);
  f.mutable_relative_pose()->mutable_translation_m()->set_x(kNaN);
  EXPECT_EQ(SendCode(f), StatusCode::kInvalidArgument);
  f = GoodFrame(1);
  f.mutable_relative_pose()->mutable_rotation()->set_w(2.0);
  EXPECT_EQ(SendCode(f), StatusCode::kInvalidArgument);
  f = GoodFrame(1);
  f.mutable_relative_pose()->mutable_rotation()->set_z(kNaN);
  EXPECT_EQ(SendCode(f), StatusCode::kInvalidArgument);
  auto req = Req(v1::OBSERVATION_KIND_DEPTH);
  req.mutable_initial_pose()->mutable_pose()->set_x_m(kNaN);
  req.mutable_initial_pose()->set_sigma_xy_m(1);
  req.mutable_initial_pose()->set_sigma_yaw_rad(1);
  EXPECT_EQ(client_->CreateSession(req).status().code(), StatusCode::kInvalidArgument);
}

TEST_F(BadInputTest, SequenceKindAndRays) {
  ASSERT_TRUE(Send(session_, GoodFrame(0)).ok());
  EXPECT_EQ(SendCode(GoodFrame(0)), StatusCode::kInvalidArgument);  // sequence not increasing
  v1::Frame zero = GoodFrame(1);
  zero.set_sequence(0);
  EXPECT_EQ(SendCode(zero), StatusCode::kInvalidArgument);
  EXPECT_EQ(SendCode(GoodFrame(1, v1::OBSERVATION_KIND_RAYS)),
            StatusCode::kInvalidArgument);  // wrong kind
  v1::Frame none = GoodFrame(1);
  none.clear_depth();
  EXPECT_EQ(SendCode(none), StatusCode::kInvalidArgument);
  auto rays_session = client_->CreateSession(Req(v1::OBSERVATION_KIND_RAYS));
  ASSERT_TRUE(rays_session.ok());
  v1::Frame r = GoodFrame(0, v1::OBSERVATION_KIND_RAYS);
  r.mutable_rays()->add_bearings_rad(0.1);  // one bearing more than ranges
  EXPECT_EQ(Send(rays_session->session_id(), r).code(), StatusCode::kInvalidArgument);
  r = GoodFrame(0, v1::OBSERVATION_KIND_RAYS);
  r.mutable_rays()->set_ranges_m(0, kNaN);
  EXPECT_EQ(Send(rays_session->session_id(), r).code(), StatusCode::kInvalidArgument);
  r.clear_rays();
  for (int k = 0; k < 300; ++k) {
    r.mutable_rays()->add_bearings_rad(0.0);
    r.mutable_rays()->add_ranges_m(1.0);
  }
  EXPECT_EQ(Send(rays_session->session_id(), r).code(), StatusCode::kResourceExhausted);
  // After all that the session still works.
  EXPECT_TRUE(Send(session_, GoodFrame(1)).ok());
}

// One absurd sequence number must not end a session: 2^64 - 1 would make
// every later frame "not greater than the last".
TEST_F(BadInputTest, SequenceBoundsKeepTheSessionUsable) {
  ASSERT_TRUE(Send(session_, GoodFrame(0)).ok());  // sequence 1
  v1::Frame huge = GoodFrame(1);
  huge.set_sequence(std::numeric_limits<uint64_t>::max());
  absl::Status s = Send(session_, huge);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(s.message()), HasSubstr("maximum"));
  v1::Frame jump = GoodFrame(1);
  jump.set_sequence((uint64_t{1} << 48) + 2);
  s = Send(session_, jump);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(s.message()), HasSubstr("jumps"));
  v1::Frame next = GoodFrame(1);
  next.set_sequence(1000);  // a plausible gap is fine
  EXPECT_TRUE(Send(session_, next).ok());
}

TEST_F(BadInputTest, CreateSessionValidation) {
  EXPECT_EQ(client_->CreateSession(Req(v1::OBSERVATION_KIND_RGB)).status().code(),
            StatusCode::kFailedPrecondition);
  EXPECT_EQ(client_->CreateSession(Req(v1::OBSERVATION_KIND_UNSPECIFIED)).status().code(),
            StatusCode::kInvalidArgument);
  auto req = Req(v1::OBSERVATION_KIND_DEPTH);
  req.mutable_intrinsics()->set_fx(-1);
  EXPECT_EQ(client_->CreateSession(req).status().code(), StatusCode::kInvalidArgument);
  req = Req(v1::OBSERVATION_KIND_DEPTH);
  req.mutable_intrinsics()->set_fx(kNaN);
  EXPECT_EQ(client_->CreateSession(req).status().code(), StatusCode::kInvalidArgument);
  req = Req(v1::OBSERVATION_KIND_DEPTH);
  req.mutable_intrinsics()->set_width(100000);
  EXPECT_EQ(client_->CreateSession(req).status().code(), StatusCode::kResourceExhausted);
  req = Req(v1::OBSERVATION_KIND_DEPTH);
  req.mutable_filter()->set_likelihood_scale(-3);
  EXPECT_EQ(client_->CreateSession(req).status().code(), StatusCode::kInvalidArgument);
  req = Req(v1::OBSERVATION_KIND_DEPTH);
  req.clear_intrinsics();
  EXPECT_EQ(client_->CreateSession(req).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(client_->GetPosterior(session_, 5).status().code(), StatusCode::kInvalidArgument);
}

TEST_F(BadInputTest, SessionCapAndDeleteInUse) {
  ASSERT_TRUE(client_->CreateSession(Req(v1::OBSERVATION_KIND_DEPTH)).ok());
  ASSERT_TRUE(client_->CreateSession(Req(v1::OBSERVATION_KIND_DEPTH)).ok());
  EXPECT_EQ(client_->CreateSession(Req(v1::OBSERVATION_KIND_DEPTH)).status().code(),
            StatusCode::kResourceExhausted);
  EXPECT_EQ(client_->DeleteFloorplan("bldg", false).status().code(),
            StatusCode::kFailedPrecondition);
  auto forced = client_->DeleteFloorplan("bldg", true);
  ASSERT_TRUE(forced.ok()) << forced.status();
  EXPECT_EQ(forced->closed_sessions(), 3);
  EXPECT_EQ(client_->GetSession(session_).status().code(), StatusCode::kNotFound);
}

TEST_F(BadInputTest, BadUploads) {
  auto png = core::ReadFile(scene_->path + "/map_ros.png");
  ASSERT_TRUE(png.ok());
  const int64_t n = static_cast<int64_t>(png->size());
  const std::string a = png->substr(0, n / 2), b = png->substr(n / 2);
  EXPECT_EQ(UploadCode({Chunk(0, a)}), StatusCode::kInvalidArgument);  // no metadata
  EXPECT_EQ(UploadCode({Meta(n), Chunk(0, a), Meta(n)}), StatusCode::kInvalidArgument);  // twice
  EXPECT_EQ(UploadCode({Meta(n), Chunk(0, a), Chunk(0, b)}),
            StatusCode::kInvalidArgument);  // out of order
  EXPECT_EQ(UploadCode({Meta(n), Chunk(static_cast<int64_t>(a.size()), b), Chunk(0, a)}),
            StatusCode::kInvalidArgument);                                       // out of order
  EXPECT_EQ(UploadCode({Meta(n), Chunk(0, a)}), StatusCode::kInvalidArgument);   // truncated
  EXPECT_EQ(UploadCode({Meta(10), Chunk(0, a)}), StatusCode::kInvalidArgument);  // overruns
  EXPECT_EQ(UploadCode({Meta(1ll << 30)}), StatusCode::kResourceExhausted);      // too big
  EXPECT_EQ(UploadCode({Meta(8), Chunk(0, "garbage!")}),
            StatusCode::kInvalidArgument);                  // undecodable
  EXPECT_EQ(UploadCode({}), StatusCode::kInvalidArgument);  // empty
  auto bad_fmt = Meta(n);
  bad_fmt.mutable_metadata()->set_format(v1::FLOORPLAN_FORMAT_UNSPECIFIED);
  EXPECT_EQ(UploadCode({bad_fmt}), StatusCode::kInvalidArgument);
  auto bad_res = Meta(n);
  bad_res.mutable_metadata()->set_resolution_m(kNaN);
  EXPECT_EQ(UploadCode({bad_res}), StatusCode::kInvalidArgument);
  auto bad_id = Meta(n);
  bad_id.mutable_metadata()->set_id("Bad/Id");
  EXPECT_EQ(UploadCode({bad_id}), StatusCode::kInvalidArgument);
  auto yaml_part = Meta(n);
  EXPECT_EQ(UploadCode({yaml_part,
                        [&] {
                          auto c = Chunk(0, a);
                          c.mutable_chunk()->set_part(v1::UPLOAD_PART_ROS_YAML);
                          return c;
                        }()}),
            StatusCode::kInvalidArgument);
  // None of them left an entry, and a good raw upload still works.
  auto list = client_->ListFloorplans();
  ASSERT_TRUE(list.ok());
  EXPECT_EQ(list->floorplans_size(), 1);
  EXPECT_EQ(UploadCode({Meta(n), Chunk(0, a), Chunk(static_cast<int64_t>(a.size()), b)}),
            StatusCode::kOk);
}

}  // namespace
}  // namespace floc::testing
