// End-to-end tests against a real flocd: upload -> session -> stream ->
// converge, persistence across restarts, crash safety of uploads, versions,
// concurrent sessions, health and idle expiry.
#include <gmock/gmock.h>
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"
#include "core/file_util.h"
#include "core/floorplan.h"
#include "core/model_manifest.h"
#include "core/raymap.h"
#include "core/testing/model_dirs.h"
#include "sdk/dataset_frames.h"
#include "server/auth.h"
#include "server/floorplan_registry.h"
#include "tests/integration/cluster_env.h"
#include "tests/integration/test_env.h"

namespace floc::testing {
namespace {

namespace fs = std::filesystem;
using sdk::FlocClient;
constexpr double kConvergedErrorM = 0.5;
// A depth or rays session's last error on the test scene: measured 0.0106 m
// (depth) and 0.0112 m (rays), in every test that streams it, so 0.1 m is a
// regression, not noise.
constexpr double kFinalErrorM = 0.1;
// The RGB session test's bounds. The shipped floc-mono-3d-u24k measured (its
// manifest's calibrated matching, what RGB sessions run): converged at frame
// 14 of 90, then mean error 0.14 m, worst 0.35 m, no tracking frame > 1 m off
// (floc-mono-3d-32k before it: frame 15, 0.13 m, 0.38 m; floc-mono-3d-24k:
// frame 16, 0.14 m, 0.35 m; floc-mono-3d-16k:
// frame 14, 0.14 m, 0.38 m; floc-mono-3d-8k: frame 16, 0.17 m, 0.46 m;
// floc-mono-v1: frame 14, 0.22 m, 0.58 m).
// The bounds leave room for noise only, so a worse model or a broken
// preprocessing path trips them.
constexpr int kRgbConvergeBy = 30;
constexpr double kRgbMeanErrorM = 0.4;
constexpr double kRgbWorstErrorM = 1.0;
constexpr auto kTimeout = std::chrono::seconds(30);

struct StreamOutcome {
  absl::Status status;
  std::vector<v1::Estimate> estimates;
  std::vector<double> errors;
};

StreamOutcome StreamScene(FlocClient& client, const std::string& session,
                          const sim::F3LocScene& scene, v1::ObservationKind kind, size_t begin = 0,
                          size_t end = SIZE_MAX) {
  StreamOutcome out;
  auto stream = client.OpenLocalize(session, std::chrono::seconds(120));
  if (!stream.ok()) {
    out.status = stream.status();
    return out;
  }
  sdk::FrameBuildOptions opts;
  opts.kind = kind;
  end = std::min(end, scene.frames.size());
  for (size_t i = begin; i < end; ++i) {
    absl::StatusOr<v1::Frame> frame = sdk::BuildFrame(scene, i, opts);
    if (!frame.ok()) {
      out.status = frame.status();
      return out;
    }
    absl::StatusOr<v1::Estimate> e = (*stream)->Step(*frame);
    if (!e.ok()) {
      out.status = e.status();
      return out;
    }
    out.errors.push_back(std::hypot(e->pose().x_m() - scene.frames[i].pose.x,
                                    e->pose().y_m() - scene.frames[i].pose.y));
    out.estimates.push_back(*e);
  }
  out.status = (*stream)->Finish();
  return out;
}

// The first frame reported as tracking within kConvergedErrorM of the truth; -1 if none.
int ConvergedAt(const StreamOutcome& r) {
  for (size_t i = 0; i < r.estimates.size(); ++i) {
    if (r.estimates[i].status() == v1::TRACK_STATUS_TRACKING && r.errors[i] < kConvergedErrorM) {
      return static_cast<int>(i);
    }
  }
  return -1;
}

class ServiceTest : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = TestDataset();
    ASSERT_FALSE(root_.empty()) << "floc-synth failed";
    auto scene = LoadFirstScene(root_);
    ASSERT_TRUE(scene.ok()) << scene.status();
    scene_ = std::move(*scene);
    Restart();
  }
  void Restart() { RestartWithModel(""); }
  // Restarts the server on the same data dir with 'model_dir' ("" = none).
  void RestartWithModel(const std::string& model_dir) {
    server_.reset();
    v1::ServerOptions o = TestServerOptions(data_.path() + "/data");
    if (!model_dir.empty()) o.set_model_dir(model_dir);
    server_ = StartServer(o);
    ASSERT_NE(server_, nullptr);
    client_ = std::make_unique<FlocClient>(server_->address(), kTimeout);
  }

  // The small building the RGB session tests stream (floc-synth seed 7, 90
  // hand-held 320x240 frames, 90 deg FoV), uploaded as "bldg" to a server
  // restarted with 'model_dir'.
  absl::StatusOr<sim::F3LocScene> UploadRgbScene(const std::string& model_dir) {
    DatasetSpec spec;
    spec.frames = 90;
    spec.width = 320;
    spec.height = 240;
    spec.hfov_deg = 90;
    const std::string root = TestDataset(spec);
    if (root.empty()) return absl::InternalError("floc-synth produced no dataset");
    absl::StatusOr<sim::F3LocScene> scene = LoadFirstScene(root);
    if (!scene.ok()) return scene.status();
    RestartWithModel(model_dir);
    if (server_ == nullptr) return absl::InternalError("the server did not restart");
    absl::StatusOr<v1::UploadFloorplanResponse> up = UploadScene(*client_, *scene, "bldg");
    if (!up.ok()) return up.status();
    return scene;
  }

  TempDir data_;
  std::string root_;
  sim::F3LocScene scene_;
  std::unique_ptr<server::FlocServer> server_;
  std::unique_ptr<FlocClient> client_;
};

TEST_F(ServiceTest, RgbSessionsRunTheLearnedEncoder) {
  const std::string model = TestModelDir();
  if (!core::testing::HasModelManifest(model)) {
    GTEST_SKIP() << "no model at " << model << " (set FLOC_MODEL_DIR)";
  }
  absl::StatusOr<core::ModelManifest> manifest = core::ReadModelManifest(model);
  ASSERT_TRUE(manifest.ok()) << manifest.status();
  RestartWithModel(model);
  ASSERT_TRUE(UploadScene(*client_, scene_, "bldg").ok());
  auto session =
      client_->CreateSession(SessionRequest("bldg", scene_.intrinsics, v1::OBSERVATION_KIND_RGB));
  ASSERT_TRUE(session.ok()) << session.status();
  // The weights may be untrained: check the plumbing, not convergence.
  StreamOutcome r =
      StreamScene(*client_, session->session_id(), scene_, v1::OBSERVATION_KIND_RGB, 0, 4);
  ASSERT_TRUE(r.status.ok()) << r.status;
  ASSERT_EQ(r.estimates.size(), 4u);
  EXPECT_EQ(r.estimates.back().model_version(), manifest->version);
  EXPECT_GT(r.estimates.back().timings().rays_ms(), 0.0);
  EXPECT_EQ(r.estimates.back().observation_model(), v1::OBSERVATION_MODEL_MONO);
  EXPECT_EQ(session->observation_model(), v1::OBSERVATION_MODEL_MONO);
  // A mono-only model refuses the multi-frame models, naming what it runs.
  v1::CreateSessionRequest multi =
      SessionRequest("bldg", scene_.intrinsics, v1::OBSERVATION_KIND_RGB);
  multi.set_observation_model(v1::OBSERVATION_MODEL_FUSED);
  auto refused = client_->CreateSession(multi);
  EXPECT_EQ(refused.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(refused.status().message()), ::testing::HasSubstr("runs: mono"));
}

// A phone's stream: hand-held RGB frames with gravity and VIO relative poses
// through the shipped learned encoder, on a small synthetic building the model
// never saw (floc-synth seed 7; training uses seeds 1000 and up). The session
// must converge and stay on the true pose.
TEST_F(ServiceTest, RgbSessionConvergesOnASmallBuilding) {
  const std::string model = TestModelDir();
  if (!core::testing::HasModelManifest(model)) {
    GTEST_SKIP() << "no model at " << model << " (set FLOC_MODEL_DIR)";
  }
  absl::StatusOr<sim::F3LocScene> scene = UploadRgbScene(model);
  ASSERT_TRUE(scene.ok()) << scene.status();
  auto session =
      client_->CreateSession(SessionRequest("bldg", scene->intrinsics, v1::OBSERVATION_KIND_RGB));
  ASSERT_TRUE(session.ok()) << session.status();
  StreamOutcome r = StreamScene(*client_, session->session_id(), *scene, v1::OBSERVATION_KIND_RGB);
  ASSERT_TRUE(r.status.ok()) << r.status;
  ASSERT_EQ(r.estimates.size(), scene->frames.size());
  const int converged_at = ConvergedAt(r);
  ASSERT_GE(converged_at, 0) << "never converged";
  double sum = 0, worst = 0;
  int n = 0, wrong_tracking = 0;
  for (size_t i = converged_at; i < r.errors.size(); ++i) {
    sum += r.errors[i];
    worst = std::max(worst, r.errors[i]);
    ++n;
    if (r.estimates[i].status() == v1::TRACK_STATUS_TRACKING && r.errors[i] > 1.0) ++wrong_tracking;
  }
  std::printf(
      "rgb session: converged at frame %d, then mean error %.3f m, worst %.3f m, "
      "%d tracking frames > 1 m off\n",
      converged_at, sum / n, worst, wrong_tracking);
  EXPECT_LT(converged_at, kRgbConvergeBy);
  EXPECT_LT(sum / n, kRgbMeanErrorM);
  EXPECT_LT(worst, kRgbWorstErrorM);
  EXPECT_EQ(wrong_tracking, 0);
  EXPECT_EQ(r.estimates.back().model_version(), session->model_version());
}

// The multi-frame model in a real flocd: the session keeps a window of 3
// earlier frames (mono until it fills, then fused), converges on the small
// building, restarts the window on a sequence gap, and the window's memory
// goes when the session closes.
TEST_F(ServiceTest, FusedRgbSessionKeepsAWindowConvergesAndDropsItOnClose) {
  const std::string model = TestFusedModelDir();
  if (!core::testing::HasModelManifest(model)) {
    GTEST_SKIP() << "no fused model at " << model << " (set FLOC_FUSED_MODEL_DIR)";
  }
  absl::StatusOr<sim::F3LocScene> scene = UploadRgbScene(model);
  ASSERT_TRUE(scene.ok()) << scene.status();
  ASSERT_NE(server_->encoder(), nullptr);
  const int64_t live_before = server_->encoder()->live_sessions();
  auto session =
      client_->CreateSession(SessionRequest("bldg", scene->intrinsics, v1::OBSERVATION_KIND_RGB));
  ASSERT_TRUE(session.ok()) << session.status();
  EXPECT_EQ(session->observation_model(), v1::OBSERVATION_MODEL_FUSED);  // the model's default
  EXPECT_EQ(session->window_frames(), 0u);
  EXPECT_EQ(server_->encoder()->live_sessions(), live_before + 1);
  StreamOutcome r = StreamScene(*client_, session->session_id(), *scene, v1::OBSERVATION_KIND_RGB);
  ASSERT_TRUE(r.status.ok()) << r.status;
  ASSERT_EQ(r.estimates.size(), scene->frames.size());
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(r.estimates[i].observation_model(), v1::OBSERVATION_MODEL_MONO) << i;
    EXPECT_THAT(r.estimates[i].observation_fallback(), ::testing::HasSubstr("window filling"));
  }
  int fused = 0;
  for (const v1::Estimate& e : r.estimates)
    fused += e.observation_model() == v1::OBSERVATION_MODEL_FUSED;
  EXPECT_EQ(fused, static_cast<int>(r.estimates.size()) - 3);
  const int converged_at = ConvergedAt(r);
  ASSERT_GE(converged_at, 0) << "never converged";
  double sum = 0;
  int n = 0;
  for (size_t i = converged_at; i < r.errors.size(); ++i, ++n) sum += r.errors[i];
  std::printf("fused rgb session: converged at frame %d, then mean error %.3f m\n", converged_at,
              sum / n);
  EXPECT_LT(converged_at, kRgbConvergeBy);
  EXPECT_LT(sum / n, kRgbMeanErrorM);

  absl::StatusOr<v1::SessionInfo> info = client_->GetSession(session->session_id());
  ASSERT_TRUE(info.ok()) << info.status();
  EXPECT_EQ(info->window_frames(), 3u);
  EXPECT_GT(info->encoder_state_bytes(), 0u);
  std::printf("fused rgb session: window of %u frames holds %llu bytes\n", info->window_frames(),
              static_cast<unsigned long long>(info->encoder_state_bytes()));

  // A consecutive-numbering client skips frames: the window restarts.
  auto stream = client_->OpenLocalize(session->session_id(), std::chrono::seconds(60));
  ASSERT_TRUE(stream.ok()) << stream.status();
  sdk::FrameBuildOptions opts;
  opts.kind = v1::OBSERVATION_KIND_RGB;
  absl::StatusOr<v1::Frame> frame = sdk::BuildFrame(*scene, 10, opts);
  ASSERT_TRUE(frame.ok()) << frame.status();
  frame->set_sequence(r.estimates.back().sequence() + 5);
  absl::StatusOr<v1::Estimate> e = (*stream)->Step(*frame);
  ASSERT_TRUE(e.ok()) << e.status();
  EXPECT_EQ(e->observation_model(), v1::OBSERVATION_MODEL_MONO);
  EXPECT_THAT(e->observation_fallback(), ::testing::HasSubstr("window filling: 0 of 3"));
  EXPECT_TRUE((*stream)->Finish().ok());

  ASSERT_TRUE(client_->CloseSession(session->session_id()).ok());
  EXPECT_EQ(server_->encoder()->live_sessions(), live_before);
  // Idle expiry drops the window too.
  auto idle =
      client_->CreateSession(SessionRequest("bldg", scene->intrinsics, v1::OBSERVATION_KIND_RGB));
  ASSERT_TRUE(idle.ok()) << idle.status();
  EXPECT_EQ(server_->encoder()->live_sessions(), live_before + 1);
  EXPECT_EQ(server_->sessions()->ExpireIdle(absl::Now() + absl::Hours(24)), 1);
  EXPECT_EQ(server_->encoder()->live_sessions(), live_before);
  // MONO on the same model keeps no window; an unknown model value is refused.
  v1::CreateSessionRequest mono =
      SessionRequest("bldg", scene->intrinsics, v1::OBSERVATION_KIND_RGB);
  mono.set_observation_model(v1::OBSERVATION_MODEL_MONO);
  auto ms = client_->CreateSession(mono);
  ASSERT_TRUE(ms.ok()) << ms.status();
  EXPECT_EQ(server_->encoder()->live_sessions(), live_before);
  mono.set_observation_model(static_cast<v1::ObservationModel>(77));
  EXPECT_EQ(client_->CreateSession(mono).status().code(), absl::StatusCode::kInvalidArgument);
}

TEST_F(ServiceTest, ModelDirIsAStartupErrorUnlessItLoads) {
  server_.reset();
  v1::ServerOptions o = TestServerOptions(data_.path() + "/data");
  o.set_model_dir("/nonexistent/floc-model");
  absl::StatusOr<std::unique_ptr<server::FlocServer>> s = server::FlocServer::Start(o);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.status().code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(std::string(s.status().message()), ::testing::HasSubstr("/nonexistent/floc-model"));
  // "none": no model, RGB sessions refused.
  o.set_model_dir("none");
  server_ = StartServer(o);
  ASSERT_NE(server_, nullptr);
  client_ = std::make_unique<FlocClient>(server_->address(), kTimeout);
  ASSERT_TRUE(UploadScene(*client_, scene_, "bldg").ok());
  EXPECT_EQ(
      client_->CreateSession(SessionRequest("bldg", scene_.intrinsics, v1::OBSERVATION_KIND_RGB))
          .status()
          .code(),
      absl::StatusCode::kFailedPrecondition);
}

TEST_F(ServiceTest, UploadSessionStreamConvergesWithDepth) {
  auto up = UploadScene(*client_, scene_, "bldg");
  ASSERT_TRUE(up.ok()) << up.status();
  EXPECT_EQ(up->floorplan().version().size(), 64u);
  EXPECT_GT(up->floorplan().precompute().free_cells(), 0);
  EXPECT_GT(up->floorplan().width_m(), 10.0);
  auto session =
      client_->CreateSession(SessionRequest("bldg", scene_.intrinsics, v1::OBSERVATION_KIND_DEPTH));
  ASSERT_TRUE(session.ok()) << session.status();
  StreamOutcome r =
      StreamScene(*client_, session->session_id(), scene_, v1::OBSERVATION_KIND_DEPTH);
  ASSERT_TRUE(r.status.ok()) << r.status;
  ASSERT_EQ(r.estimates.size(), scene_.frames.size());
  const v1::Estimate& last = r.estimates.back();
  EXPECT_EQ(last.status(), v1::TRACK_STATUS_TRACKING);
  // Measured (rendered depth, 0.1 m cells, 36 headings): final error 0.011 m,
  // argmax 0.082 m and 0.055 rad from the refined pose, fit residual 0.003 m.
  // The bounds sit where a real regression trips them.
  EXPECT_LT(r.errors.back(), kFinalErrorM);
  // The raw argmax is within 1.5 cells and one heading bin of the refined
  // pose, and the tracked pose explains the rays.
  ASSERT_TRUE(last.has_argmax_pose());
  EXPECT_LT(std::hypot(last.argmax_pose().x_m() - last.pose().x_m(),
                       last.argmax_pose().y_m() - last.pose().y_m()),
            0.15);
  EXPECT_LE(std::abs(core::WrapAngle(last.argmax_pose().yaw_rad() - last.pose().yaw_rad())),
            2 * core::kPi / 36);
  EXPECT_GT(last.fit_residual_m(), 0.0);
  EXPECT_LE(last.fit_residual_m(), 0.05);
  EXPECT_EQ(last.sequence(), scene_.frames.size());
  EXPECT_EQ(last.floorplan_version(), up->floorplan().version());
  EXPECT_EQ(last.model_version(), "depth-geometric-v1");
  EXPECT_GT(last.timings().likelihood_ms(), 0.0);
  EXPECT_FALSE(last.modes().empty());

  auto info = client_->GetSession(session->session_id());
  ASSERT_TRUE(info.ok());
  EXPECT_EQ(info->frames(), scene_.frames.size());
  // Tracking: the filter holds a window around the pose, not the grid (a
  // dense belief is twice the table's bytes: floats against uint16).
  EXPECT_TRUE(info->belief_windowed());
  EXPECT_GT(info->belief_bytes(), 0u);
  EXPECT_LT(info->belief_bytes(), up->floorplan().precompute().table_bytes() / 4);
  auto posterior = client_->GetPosterior(session->session_id(), 256);
  ASSERT_TRUE(posterior.ok()) << posterior.status();
  EXPECT_EQ(posterior->png().substr(1, 3), "PNG");
  EXPECT_LE(std::max(posterior->width_px(), posterior->height_px()), 256u);
  auto closed = client_->CloseSession(session->session_id());
  ASSERT_TRUE(closed.ok());
  EXPECT_EQ(closed->frames(), scene_.frames.size());
  EXPECT_EQ(client_->GetSession(session->session_id()).status().code(),
            absl::StatusCode::kNotFound);
}

TEST_F(ServiceTest, RayObservationsConverge) {
  ASSERT_TRUE(UploadScene(*client_, scene_, "bldg").ok());
  auto session =
      client_->CreateSession(SessionRequest("bldg", scene_.intrinsics, v1::OBSERVATION_KIND_RAYS));
  ASSERT_TRUE(session.ok()) << session.status();
  StreamOutcome r = StreamScene(*client_, session->session_id(), scene_, v1::OBSERVATION_KIND_RAYS);
  ASSERT_TRUE(r.status.ok()) << r.status;
  EXPECT_EQ(r.estimates.back().status(), v1::TRACK_STATUS_TRACKING);
  EXPECT_LT(r.errors.back(), kFinalErrorM);
  EXPECT_EQ(r.estimates.back().model_version(), "rays-v1");
}

// A floorplan uploaded as approximate (the building may differ from it):
// its sessions run the plan-tolerant preset, say so, stay honest, and the
// flag survives a restart; re-uploading the same content without it turns it
// off for new sessions.
TEST_F(ServiceTest, AnApproximateFloorplansSessionsArePlanTolerant) {
  absl::StatusOr<std::string> yaml = core::ReadFile(scene_.path + "/map_ros.yaml");
  absl::StatusOr<std::string> png = core::ReadFile(scene_.path + "/map_ros.png");
  ASSERT_TRUE(yaml.ok() && png.ok());
  v1::UploadMetadata meta;
  meta.set_id("approx");
  meta.set_format(v1::FLOORPLAN_FORMAT_ROS_YAML);
  meta.set_approximate(true);
  auto up = client_->UploadFloorplan(meta, *png, *yaml, 64 << 10);
  ASSERT_TRUE(up.ok()) << up.status();
  EXPECT_TRUE(up->floorplan().approximate());
  const v1::CreateSessionRequest req =
      SessionRequest("approx", scene_.intrinsics, v1::OBSERVATION_KIND_RAYS);
  auto session = client_->CreateSession(req);
  ASSERT_TRUE(session.ok()) << session.status();
  EXPECT_TRUE(session->plan_tolerant());
  StreamOutcome r = StreamScene(*client_, session->session_id(), scene_, v1::OBSERVATION_KIND_RAYS);
  ASSERT_TRUE(r.status.ok()) << r.status;
  for (size_t i = 0; i < r.estimates.size(); ++i) {
    if (r.estimates[i].status() == v1::TRACK_STATUS_TRACKING) {
      EXPECT_LT(r.errors[i], 1.0) << "frame " << i << " says tracking";
    }
  }
  EXPECT_LT(r.errors.back(), 1.0);

  Restart();
  auto got = client_->GetFloorplan("approx");
  ASSERT_TRUE(got.ok()) << got.status();
  EXPECT_TRUE(got->approximate());
  meta.set_approximate(false);
  auto again = client_->UploadFloorplan(meta, *png, *yaml, 64 << 10);
  ASSERT_TRUE(again.ok()) << again.status();
  EXPECT_TRUE(again->unchanged());
  EXPECT_FALSE(again->floorplan().approximate());
  // The approximate plan's table carries its pass-through layer, as large.
  EXPECT_EQ(up->floorplan().precompute().table_bytes(),
            2 * again->floorplan().precompute().table_bytes());
  auto exact = client_->CreateSession(req);
  ASSERT_TRUE(exact.ok()) << exact.status();
  EXPECT_FALSE(exact->plan_tolerant());
}

// sessions.max_belief_bytes reaches every session's filter: under a 64 KiB
// budget a session without a hint searches on blocks (far less than the
// dense belief), then tracks in a window and converges as usual.
TEST_F(ServiceTest, BeliefBudgetPutsTheWholeMapSearchOnBlocks) {
  server_.reset();
  v1::ServerOptions o = TestServerOptions(data_.path() + "/data");
  o.mutable_sessions()->set_max_belief_bytes(65536);
  server_ = StartServer(o);
  ASSERT_NE(server_, nullptr);
  client_ = std::make_unique<FlocClient>(server_->address(), kTimeout);
  auto up = UploadScene(*client_, scene_, "bldg");
  ASSERT_TRUE(up.ok()) << up.status();
  const v1::PrecomputeInfo& pre = up->floorplan().precompute();
  const uint64_t dense =
      static_cast<uint64_t>(pre.grid_cells()) * pre.ray_table().num_headings() * sizeof(float);
  ASSERT_GT(dense, 4u * 65536) << "the scene is too small to need blocks";
  auto session =
      client_->CreateSession(SessionRequest("bldg", scene_.intrinsics, v1::OBSERVATION_KIND_RAYS));
  ASSERT_TRUE(session.ok()) << session.status();
  auto info = client_->GetSession(session->session_id());
  ASSERT_TRUE(info.ok()) << info.status();
  EXPECT_FALSE(info->belief_windowed());
  EXPECT_GT(info->belief_bytes(), 0u);
  EXPECT_LE(info->belief_bytes(), 2u * 65536);  // the blocks' belief plus their masks
  StreamOutcome r = StreamScene(*client_, session->session_id(), scene_, v1::OBSERVATION_KIND_RAYS);
  ASSERT_TRUE(r.status.ok()) << r.status;
  EXPECT_EQ(r.estimates.back().status(), v1::TRACK_STATUS_TRACKING);
  EXPECT_LT(r.errors.back(), kFinalErrorM);
}

// N sessions on one floorplan share its ray table (one copy, whatever N):
// each holds a reference to the registry's table and its own belief, which
// while tracking from a hint is a window, far smaller than the table. The
// process's memory therefore grows by the per-session state only
// (SessionInfo.belief_bytes + encoder_state_bytes; `floc_service_bench
// --memory_sessions N` measures the resident set).
TEST_F(ServiceTest, SessionsOnOneFloorplanShareItsRayTable) {
  auto up = UploadScene(*client_, scene_, "bldg");
  ASSERT_TRUE(up.ok()) << up.status();
  auto entry = server_->registry()->Get("bldg");
  ASSERT_TRUE(entry.ok()) << entry.status();
  const std::shared_ptr<const core::RayTable> table = (*entry)->table;
  const long holders_before = table.use_count();
  const uint64_t table_bytes = up->floorplan().precompute().table_bytes();
  v1::CreateSessionRequest req =
      SessionRequest("bldg", scene_.intrinsics, v1::OBSERVATION_KIND_RAYS);
  const core::Pose2& start = scene_.frames.front().pose;
  req.mutable_initial_pose()->mutable_pose()->set_x_m(start.x);
  req.mutable_initial_pose()->mutable_pose()->set_y_m(start.y);
  req.mutable_initial_pose()->mutable_pose()->set_yaw_rad(start.yaw);
  req.mutable_initial_pose()->set_sigma_xy_m(0.5);
  req.mutable_initial_pose()->set_sigma_yaw_rad(0.2);
  constexpr int kSessions = 6;
  std::vector<std::string> ids;
  long per_session = 0;
  for (int i = 0; i < kSessions; ++i) {
    auto s = client_->CreateSession(req);
    ASSERT_TRUE(s.ok()) << s.status();
    ids.push_back(s->session_id());
    if (i == 0) per_session = table.use_count() - holders_before;
    auto info = client_->GetSession(s->session_id());
    ASSERT_TRUE(info.ok()) << info.status();
    EXPECT_TRUE(info->belief_windowed());
    EXPECT_LT(info->belief_bytes() + info->encoder_state_bytes(), table_bytes / 4);
  }
  ASSERT_GE(per_session, 1);  // a session holds the table, not a copy
  EXPECT_EQ(table.use_count(), holders_before + kSessions * per_session);
  for (const std::string& id : ids) EXPECT_TRUE(client_->CloseSession(id).ok());
  EXPECT_EQ(table.use_count(), holders_before);
}

// A plan uploaded with its resolution stated 20 % small (the building is
// 1.25 x what the plan says): a calibration session's walk recovers the
// scale and suggests the right resolution; frames without relative_pose are
// refused there.
TEST_F(ServiceTest, ScaleCalibrationSessionRecoversAWrongResolution) {
  absl::StatusOr<std::string> yaml = core::ReadFile(scene_.path + "/map_ros.yaml");
  absl::StatusOr<std::string> png = core::ReadFile(scene_.path + "/map_ros.png");
  ASSERT_TRUE(yaml.ok() && png.ok());
  absl::StatusOr<double> res = core::RosMapResolution(*yaml);
  ASSERT_TRUE(res.ok());
  std::string wrong;
  for (absl::string_view line : absl::StrSplit(*yaml, '\n')) {
    absl::StrAppend(&wrong,
                    absl::StartsWith(line, "resolution:") ? absl::StrCat("resolution: ", *res * 0.8)
                                                          : std::string(line),
                    "\n");
  }
  v1::UploadMetadata meta;
  meta.set_id("scaled");
  meta.set_format(v1::FLOORPLAN_FORMAT_ROS_YAML);
  auto up = client_->UploadFloorplan(meta, *png, wrong, 64 << 10);
  ASSERT_TRUE(up.ok()) << up.status();
  v1::CreateSessionRequest req =
      SessionRequest("scaled", scene_.intrinsics, v1::OBSERVATION_KIND_RAYS);
  req.mutable_scale_calibration()->set_enabled(true);
  auto session = client_->CreateSession(req);
  ASSERT_TRUE(session.ok()) << session.status();
  StreamOutcome r = StreamScene(*client_, session->session_id(), scene_, v1::OBSERVATION_KIND_RAYS);
  ASSERT_TRUE(r.status.ok()) << r.status;
  auto info = client_->GetSession(session->session_id());
  ASSERT_TRUE(info.ok());
  ASSERT_TRUE(info->has_scale_calibration());
  const v1::ScaleCalibrationStatus& c = info->scale_calibration();
  EXPECT_EQ(c.frames(), scene_.frames.size());
  EXPECT_NEAR(c.scale(), 1.25, 1.25 * 0.05) << "after " << c.travelled_m() << " m";
  EXPECT_NEAR(c.suggested_resolution_m(), *res, *res * 0.05);
  EXPECT_LE(c.interval_low(), c.scale());
  EXPECT_GE(c.interval_high(), c.scale());

  // Odometry is required after the first frame.
  auto s2 = client_->CreateSession(req);
  ASSERT_TRUE(s2.ok());
  auto stream = client_->OpenLocalize(s2->session_id(), std::chrono::seconds(30));
  ASSERT_TRUE(stream.ok());
  sdk::FrameBuildOptions no_odo;
  no_odo.kind = v1::OBSERVATION_KIND_RAYS;
  no_odo.use_odometry = false;
  ASSERT_TRUE((*stream)->Step(*sdk::BuildFrame(scene_, 0, no_odo)).ok());
  absl::StatusOr<v1::Estimate> second = (*stream)->Step(*sdk::BuildFrame(scene_, 1, no_odo));
  EXPECT_FALSE(second.ok());
  // Bad calibration ranges are refused up front.
  req.mutable_scale_calibration()->set_min_scale(2.0);
  EXPECT_EQ(client_->CreateSession(req).status().code(), absl::StatusCode::kInvalidArgument);
  req.mutable_scale_calibration()->set_min_scale(0);
  req.mutable_scale_calibration()->set_max_ray_range_m(100);
  EXPECT_EQ(client_->CreateSession(req).status().code(), absl::StatusCode::kInvalidArgument);
}

TEST_F(ServiceTest, FloorplanSurvivesRestartWithCachedTable) {
  auto up = UploadScene(*client_, scene_, "bldg");
  ASSERT_TRUE(up.ok()) << up.status();
  EXPECT_FALSE(up->floorplan().precompute().loaded_from_cache());
  Restart();
  auto got = client_->GetFloorplan("bldg");
  ASSERT_TRUE(got.ok()) << got.status();
  EXPECT_EQ(got->version(), up->floorplan().version());
  EXPECT_EQ(got->display_name(), "test building");
  EXPECT_TRUE(got->precompute().loaded_from_cache());
  auto list = client_->ListFloorplans();
  ASSERT_TRUE(list.ok());
  ASSERT_EQ(list->floorplans_size(), 1);
  // Same content again: same version, reported unchanged.
  auto again = UploadScene(*client_, scene_, "bldg");
  ASSERT_TRUE(again.ok());
  EXPECT_TRUE(again->unchanged());
  EXPECT_EQ(again->floorplan().version(), up->floorplan().version());
  // Deleted stays deleted across a restart.
  ASSERT_TRUE(client_->DeleteFloorplan("bldg", false).ok());
  Restart();
  EXPECT_EQ(client_->GetFloorplan("bldg").status().code(), absl::StatusCode::kNotFound);
}

TEST_F(ServiceTest, NewVersionDoesNotBreakRunningSession) {
  auto v1up = UploadScene(*client_, scene_, "bldg");
  ASSERT_TRUE(v1up.ok());
  auto old_session =
      client_->CreateSession(SessionRequest("bldg", scene_.intrinsics, v1::OBSERVATION_KIND_DEPTH));
  ASSERT_TRUE(old_session.ok());
  StreamOutcome first =
      StreamScene(*client_, old_session->session_id(), scene_, v1::OBSERVATION_KIND_DEPTH, 0, 5);
  ASSERT_TRUE(first.status.ok()) << first.status;
  // Another building under the same id.
  DatasetSpec other;
  other.seed = 99;
  auto other_scene = LoadFirstScene(TestDataset(other));
  ASSERT_TRUE(other_scene.ok());
  auto v2up = UploadScene(*client_, *other_scene, "bldg");
  ASSERT_TRUE(v2up.ok()) << v2up.status();
  ASSERT_NE(v2up->floorplan().version(), v1up->floorplan().version());
  StreamOutcome rest =
      StreamScene(*client_, old_session->session_id(), scene_, v1::OBSERVATION_KIND_DEPTH, 5);
  ASSERT_TRUE(rest.status.ok()) << rest.status;
  EXPECT_EQ(rest.estimates.back().floorplan_version(), v1up->floorplan().version());
  EXPECT_LT(rest.errors.back(), kFinalErrorM);
  auto new_session =
      client_->CreateSession(SessionRequest("bldg", scene_.intrinsics, v1::OBSERVATION_KIND_DEPTH));
  ASSERT_TRUE(new_session.ok());
  EXPECT_EQ(new_session->floorplan_version(), v2up->floorplan().version());
}

// Writes metadata and one chunk of an upload, leaving the stream open.
struct PartialUpload {
  grpc::ClientContext context;
  v1::UploadFloorplanResponse response;
  std::unique_ptr<v1::FloorplanAdmin::Stub> stub;
  std::unique_ptr<grpc::ClientWriter<v1::UploadFloorplanRequest>> writer;

  bool Start(const std::shared_ptr<grpc::Channel>& channel, const std::string& png) {
    stub = v1::FloorplanAdmin::NewStub(channel);
    context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(30));
    writer = stub->UploadFloorplan(&context, &response);
    v1::UploadFloorplanRequest req;
    auto* m = req.mutable_metadata();
    m->set_id("partial");
    m->set_format(v1::FLOORPLAN_FORMAT_RAW_IMAGE);
    m->set_resolution_m(0.05);
    m->set_image_bytes(static_cast<int64_t>(png.size()));
    if (!writer->Write(req)) return false;
    req.Clear();
    req.mutable_chunk()->set_part(v1::UPLOAD_PART_IMAGE);
    req.mutable_chunk()->set_offset(0);
    req.mutable_chunk()->set_data(png.substr(0, png.size() / 2));
    return writer->Write(req);
  }
};

int CountEntries(const fs::path& dir) {
  std::error_code ec;
  int n = 0;
  for (auto it = fs::directory_iterator(dir, ec); !ec && it != fs::directory_iterator(); ++it) ++n;
  return n;
}

TEST_F(ServiceTest, CancelledUploadLeavesNoEntry) {
  auto png = core::ReadFile(scene_.path + "/map_ros.png");
  ASSERT_TRUE(png.ok());
  {
    PartialUpload upload;
    ASSERT_TRUE(upload.Start(client_->channel(), *png));
    // Wait until the server has seen the chunk (its temp dir exists).
    for (int i = 0; i < 200 && CountEntries(data_.path() + "/data/tmp") == 0; ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    EXPECT_EQ(CountEntries(data_.path() + "/data/tmp"), 1);
    upload.context.TryCancel();
    EXPECT_EQ(upload.writer->Finish().error_code(), grpc::StatusCode::CANCELLED);
  }
  for (int i = 0; i < 200 && CountEntries(data_.path() + "/data/tmp") != 0; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  EXPECT_EQ(CountEntries(data_.path() + "/data/tmp"), 0);
  EXPECT_EQ(client_->GetFloorplan("partial").status().code(), absl::StatusCode::kNotFound);
}

TEST_F(ServiceTest, ServerKilledMidUploadLeavesNoEntryAfterRestart) {
  server_.reset();  // the data dir now belongs to a flocd process
  const std::string data_dir = data_.path() + "/data";
  const std::string port_file = data_.path() + "/port";
  std::string port;
  const pid_t pid = StartFlocdProcess(data_dir, port_file, &port);
  ASSERT_GE(pid, 0);
  ASSERT_FALSE(port.empty()) << "flocd did not start";
  FlocClient remote(absl::StrCat("127.0.0.1:", port), kTimeout);
  ASSERT_TRUE(UploadScene(remote, scene_, "kept").ok());
  auto png = core::ReadFile(scene_.path + "/map_ros.png");
  ASSERT_TRUE(png.ok());
  {
    PartialUpload upload;
    ASSERT_TRUE(upload.Start(remote.channel(), *png));
    for (int i = 0; i < 200 && CountEntries(data_dir + "/tmp") == 0; ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    ASSERT_EQ(CountEntries(data_dir + "/tmp"), 1);
    kill(pid, SIGKILL);
    int wstatus = 0;
    waitpid(pid, &wstatus, 0);
    upload.context.TryCancel();
    (void)upload.writer->Finish();
  }
  EXPECT_EQ(CountEntries(data_dir + "/tmp"), 1);  // the killed upload's leftovers
  Restart();
  EXPECT_EQ(CountEntries(data_dir + "/tmp"), 0);
  EXPECT_EQ(client_->GetFloorplan("partial").status().code(), absl::StatusCode::kNotFound);
  EXPECT_TRUE(client_->GetFloorplan("kept").ok());
  auto list = client_->ListFloorplans();
  ASSERT_TRUE(list.ok());
  EXPECT_EQ(list->floorplans_size(), 1);
}

TEST_F(ServiceTest, SigtermDrainsTheStreamAndExitsCleanly) {
  server_.reset();
  const std::string data_dir = data_.path() + "/data";
  const std::string port_file = data_.path() + "/port";
  std::string port;
  const pid_t pid = StartFlocdProcess(data_dir, port_file, &port);
  ASSERT_GE(pid, 0);
  ASSERT_FALSE(port.empty()) << "flocd did not start";
  FlocClient remote(absl::StrCat("127.0.0.1:", port), kTimeout);
  ASSERT_TRUE(UploadScene(remote, scene_, "bldg").ok());
  auto session =
      remote.CreateSession(SessionRequest("bldg", scene_.intrinsics, v1::OBSERVATION_KIND_DEPTH));
  ASSERT_TRUE(session.ok());
  auto stream = remote.OpenLocalize(session->session_id(), std::chrono::seconds(30));
  ASSERT_TRUE(stream.ok());
  sdk::FrameBuildOptions opts;
  auto first = sdk::BuildFrame(scene_, 0, opts);
  auto frame = sdk::BuildFrame(scene_, 1, opts);
  ASSERT_TRUE(first.ok() && frame.ok());
  ASSERT_TRUE((*stream)->Step(*first).ok());  // the stream is established
  ASSERT_TRUE((*stream)->Send(*frame).ok());
  kill(pid, SIGTERM);
  // A frame the server had read when the drain began is answered; one still
  // in transit is not (the drain reads no more frames). Either way the stream
  // then ends with the drain's status, which says how to resume.
  auto estimate = (*stream)->Receive();
  absl::Status end = estimate.ok() ? (*stream)->Receive().status() : estimate.status();
  EXPECT_EQ(end.code(), absl::StatusCode::kUnavailable) << end;
  EXPECT_THAT(std::string(end.message()), ::testing::HasSubstr("draining"));
  int wstatus = 0;
  ASSERT_EQ(waitpid(pid, &wstatus, 0), pid);
  EXPECT_TRUE(WIFEXITED(wstatus));
  EXPECT_EQ(WEXITSTATUS(wstatus), 0);
  stream->reset();
  // Nothing half-written: the registry reloads cleanly.
  Restart();
  EXPECT_TRUE(client_->GetFloorplan("bldg").ok());
}

// SIGHUP re-reads the token file: the process keeps serving, a revoked
// token is refused and a new one accepted, and a broken file keeps the
// tokens in force.
TEST_F(ServiceTest, SighupReloadsTheTokenFile) {
  server_.reset();
  const std::string data_dir = data_.path() + "/data";
  const std::string port_file = data_.path() + "/port";
  const std::string token_file = data_.path() + "/tokens";
  ASSERT_TRUE(
      core::WriteFileAtomic(token_file, server::TokenHash("old-secret") + " ops read\n").ok());
  std::string port;
  const pid_t pid = StartFlocdProcess(data_dir, port_file, &port, {"--token_file", token_file});
  ASSERT_GE(pid, 0);
  ASSERT_FALSE(port.empty()) << "flocd did not start";
  const std::string address = absl::StrCat("127.0.0.1:", port);
  auto list_as = [&](const std::string& token) {
    FlocClient c(address, kTimeout);
    c.set_token(token);
    return c.ListFloorplans().status().code();
  };
  ASSERT_EQ(list_as("old-secret"), absl::StatusCode::kOk);
  ASSERT_EQ(list_as("new-secret"), absl::StatusCode::kUnauthenticated);
  ASSERT_TRUE(
      core::WriteFileAtomic(token_file, server::TokenHash("new-secret") + " ops read\n").ok());
  kill(pid, SIGHUP);
  // The reload runs on flocd's signal thread: wait for it (bounded).
  for (int i = 0; i < 500 && list_as("new-secret") != absl::StatusCode::kOk; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  EXPECT_EQ(list_as("new-secret"), absl::StatusCode::kOk);
  EXPECT_EQ(list_as("old-secret"), absl::StatusCode::kUnauthenticated);
  // A file that does not load: the tokens stay as they were.
  ASSERT_TRUE(core::WriteFileAtomic(token_file, "not a token line\n").ok());
  kill(pid, SIGHUP);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  EXPECT_EQ(list_as("new-secret"), absl::StatusCode::kOk);
  EXPECT_EQ(waitpid(pid, nullptr, WNOHANG), 0) << "flocd exited on SIGHUP";
  kill(pid, SIGTERM);
  int wstatus = 0;
  ASSERT_EQ(waitpid(pid, &wstatus, 0), pid);
  EXPECT_TRUE(WIFEXITED(wstatus));
  EXPECT_EQ(WEXITSTATUS(wstatus), 0);
}

TEST_F(ServiceTest, InterruptedFirstVersionIsDroppedOnStart) {
  // A crash after the version directory was published but before CURRENT
  // was written leaves an id directory without CURRENT.
  const fs::path orphan = fs::path(data_.path()) / "data/floorplans/orphan" / std::string(64, 'a');
  fs::create_directories(orphan);
  ASSERT_TRUE(core::WriteFileAtomic((orphan / "image.bin").string(), "junk").ok());
  Restart();
  EXPECT_FALSE(fs::exists(fs::path(data_.path()) / "data/floorplans/orphan"));
  EXPECT_EQ(client_->GetFloorplan("orphan").status().code(), absl::StatusCode::kNotFound);
}

TEST_F(ServiceTest, ConcurrentSessions) {
  ASSERT_TRUE(UploadScene(*client_, scene_, "bldg").ok());
  constexpr int kSessions = 4;
  std::vector<StreamOutcome> results(kSessions);
  std::vector<std::thread> threads;
  for (int s = 0; s < kSessions; ++s) {
    threads.emplace_back([&, s] {
      auto session = client_->CreateSession(
          SessionRequest("bldg", scene_.intrinsics,
                         s % 2 == 0 ? v1::OBSERVATION_KIND_DEPTH : v1::OBSERVATION_KIND_RAYS));
      if (!session.ok()) {
        results[s].status = session.status();
        return;
      }
      results[s] = StreamScene(*client_, session->session_id(), scene_,
                               s % 2 == 0 ? v1::OBSERVATION_KIND_DEPTH : v1::OBSERVATION_KIND_RAYS);
    });
  }
  for (auto& t : threads) t.join();
  for (int s = 0; s < kSessions; ++s) {
    ASSERT_TRUE(results[s].status.ok()) << "session " << s << ": " << results[s].status;
    EXPECT_LT(results[s].errors.back(), kFinalErrorM) << "session " << s;
  }
  // The same dataset gives the same answer whichever thread ran it.
  EXPECT_DOUBLE_EQ(results[0].estimates.back().pose().x_m(),
                   results[2].estimates.back().pose().x_m());
}

TEST_F(ServiceTest, HealthAndIdleExpiry) {
  auto serving = client_->CheckHealth();
  ASSERT_TRUE(serving.ok()) << serving.status();
  EXPECT_TRUE(*serving);
  auto serving_loc = client_->CheckHealth("floc.v1.Localization");
  ASSERT_TRUE(serving_loc.ok());
  EXPECT_TRUE(*serving_loc);
  ASSERT_TRUE(UploadScene(*client_, scene_, "bldg").ok());
  auto session =
      client_->CreateSession(SessionRequest("bldg", scene_.intrinsics, v1::OBSERVATION_KIND_DEPTH));
  ASSERT_TRUE(session.ok());
  EXPECT_EQ(server_->sessions()->ExpireIdle(absl::Now()), 0);
  EXPECT_EQ(server_->sessions()->ExpireIdle(absl::Now() + absl::Hours(1)), 1);
  EXPECT_EQ(client_->GetSession(session->session_id()).status().code(),
            absl::StatusCode::kNotFound);
}

// During the drain the port stays open: health answers NOT_SERVING, an open
// stream ends UNAVAILABLE saying how to resume, new sessions are refused.
TEST_F(ServiceTest, ShutdownDrainsWithThePortOpen) {
  ASSERT_TRUE(UploadScene(*client_, scene_, "bldg").ok());
  auto session =
      client_->CreateSession(SessionRequest("bldg", scene_.intrinsics, v1::OBSERVATION_KIND_DEPTH));
  ASSERT_TRUE(session.ok());
  auto stream = client_->OpenLocalize(session->session_id(), std::chrono::seconds(30));
  ASSERT_TRUE(stream.ok());
  sdk::FrameBuildOptions opts;
  auto first = sdk::BuildFrame(scene_, 0, opts);
  ASSERT_TRUE(first.ok());
  auto estimate = (*stream)->Step(*first);
  ASSERT_TRUE(estimate.ok()) << estimate.status();
  std::thread shutdown([this] { server_->Shutdown(absl::Seconds(3)); });
  // The open, idle stream is ended by the drain itself, without another frame.
  absl::Status end = (*stream)->Receive().status();
  EXPECT_EQ(end.code(), absl::StatusCode::kUnavailable) << end;
  EXPECT_THAT(std::string(end.message()), ::testing::HasSubstr("CreateSession with resume_token"));
  auto serving = client_->CheckHealth();
  ASSERT_TRUE(serving.ok()) << serving.status();  // the port is still open
  EXPECT_FALSE(*serving);
  auto serving_loc = client_->CheckHealth("floc.v1.Localization");
  ASSERT_TRUE(serving_loc.ok()) << serving_loc.status();
  EXPECT_FALSE(*serving_loc);
  auto refused =
      client_->CreateSession(SessionRequest("bldg", scene_.intrinsics, v1::OBSERVATION_KIND_DEPTH));
  EXPECT_EQ(refused.status().code(), absl::StatusCode::kUnavailable) << refused.status();
  auto late_stream = client_->OpenLocalize(session->session_id(), std::chrono::seconds(5));
  ASSERT_TRUE(late_stream.ok());
  auto late = (*late_stream)->Step(*first);
  EXPECT_EQ(late.status().code(), absl::StatusCode::kUnavailable) << late.status();
  shutdown.join();
}

// grpc.reflection.v1alpha list_services over a raw stream: the status.
grpc::Status ListServicesByReflection(const std::string& address) {
  auto channel = grpc::CreateChannel(address, grpc::InsecureChannelCredentials());
  grpc::ClientContext c;
  c.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
  std::unique_ptr<grpc::ClientReaderWriter<grpc::ByteBuffer, grpc::ByteBuffer>> stream(
      grpc::internal::ClientReaderWriterFactory<grpc::ByteBuffer, grpc::ByteBuffer>::Create(
          channel.get(),
          grpc::internal::RpcMethod("/grpc.reflection.v1alpha.ServerReflection/"
                                    "ServerReflectionInfo",
                                    grpc::internal::RpcMethod::BIDI_STREAMING, channel),
          &c));
  static const char kListServices[] = "\x3a\x00";  // field 7 (list_services) = ""
  grpc::Slice slice(kListServices, 2);
  grpc::ByteBuffer request(&slice, 1);
  stream->Write(request);
  stream->WritesDone();
  grpc::ByteBuffer response;
  while (stream->Read(&response)) {
  }
  return stream->Finish();
}

TEST_F(ServiceTest, ReflectionCanBeTurnedOff) {
  EXPECT_TRUE(ListServicesByReflection(server_->address()).ok());  // on by default
  server_.reset();
  v1::ServerOptions o = TestServerOptions(data_.path() + "/data");
  o.set_reflection(false);
  server_ = StartServer(o);
  ASSERT_NE(server_, nullptr);
  EXPECT_EQ(ListServicesByReflection(server_->address()).error_code(),
            grpc::StatusCode::UNIMPLEMENTED);
}

TEST_F(ServiceTest, ShutdownReportsNotServingAndRefusesNewCalls) {
  std::string address = server_->address();
  server_->Shutdown(absl::Seconds(1));
  FlocClient late(address, std::chrono::seconds(2));
  EXPECT_FALSE(late.ListFloorplans().ok());
}

}  // namespace
}  // namespace floc::testing
