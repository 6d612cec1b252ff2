#include "eval/runner.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>

#include "core/file_util.h"
#include "core/raymap.h"
#include "core/testing/manifest_json.h"
#include "core/testing/temp_dir.h"
#include "eval/config.h"

namespace floc::eval {
namespace {

constexpr double kTol = 1e-9;

// A 6 m x 4 m room at 0.05 m with one-pixel walls.
std::shared_ptr<const core::Floorplan> Room() {
  const int w = 120, h = 80;
  std::vector<core::Occupancy> cells(w * h, core::Occupancy::kFree);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      if (x == 0 || y == 0 || x == w - 1 || y == h - 1)
        cells[y * w + x] = core::Occupancy::kOccupied;
    }
  }
  absl::StatusOr<core::Floorplan> fp =
      core::Floorplan::FromOccupancy(w, h, 0.05, {-3.0, -2.0, 0.0}, std::move(cells));
  EXPECT_TRUE(fp.ok()) << fp.status();
  return std::make_shared<const core::Floorplan>(std::move(*fp));
}

core::PinholeIntrinsics Camera() {
  return core::PinholeIntrinsics::FromHorizontalFov(640, 480, 106.26 * kDeg);
}

std::vector<EvalFrame> Line(int n) {
  std::vector<EvalFrame> frames;
  for (int i = 0; i < n; ++i) {
    EvalFrame f;
    f.world_pose = {-2.0 + 0.01 * i, 0.5, 0.1 * i};
    f.intrinsics = Camera();
    frames.push_back(f);
  }
  return frames;
}

// Records what the runner sends; its estimate is the truth it was told plus
// a fixed offset, so errors are known.
class FakeSession final : public BackendSessionInterface {
 public:
  explicit FakeSession(std::vector<std::optional<core::Pose2>>* motions, int* resets)
      : motions_(motions), resets_(resets) {}
  absl::Status Reset() override {
    ++*resets_;
    return absl::OkStatus();
  }
  absl::StatusOr<StepOutput> Step(const std::optional<core::Pose2>& motion,
                                  const core::Rays& rays) override {
    motions_->push_back(motion);
    StepOutput out;
    // The oracle's first ray encodes nothing useful here; report a fixed pose.
    out.estimate.pose = {0.0, 0.0, 0.0};
    out.estimate.argmax_pose = {0.0, 0.0, 0.0};
    out.estimate.status = rays.size() > 0 ? core::TrackStatus::kTracking : core::TrackStatus::kLost;
    out.timings.likelihood_ms = 1.0;
    return out;
  }

 private:
  std::vector<std::optional<core::Pose2>>* motions_;
  int* resets_;
};

class FakeBackend final : public LocalizationBackendInterface {
 public:
  std::string name() const override { return "fake"; }
  absl::StatusOr<std::unique_ptr<BackendSessionInterface>> CreateSession(
      std::shared_ptr<const core::Floorplan>) override {
    ++sessions;
    return std::unique_ptr<BackendSessionInterface>(new FakeSession(&motions, &resets));
  }
  std::vector<std::optional<core::Pose2>> motions;
  int resets = 0, sessions = 0;
};

// Fails on every third frame (InvalidArgument: no usable ray).
class FlakySource final : public RaySourceInterface {
 public:
  std::string name() const override { return "flaky"; }
  absl::StatusOr<core::Rays> RaysFor(const SceneInterface&, const EvalFrame& frame) override {
    if (calls_++ % 3 == 2) return absl::InvalidArgumentError("no valid ray");
    core::Rays r;
    r.bearings = {0.0};
    r.ranges = {1.0 + 0 * frame.world_pose.x};
    return r;
  }

 private:
  int calls_ = 0;
};

TEST(RunnerTest, SegmentsResetAndGetGroundTruthOdometry) {
  InMemoryScene scene("line", Room(), Line(250));
  SequenceOptions opt;
  EXPECT_EQ(CountSegments(scene, opt), 2);  // 250 frames -> two full 100-frame segments
  opt.segment_stride = 50;
  EXPECT_EQ(CountSegments(scene, opt), 4);  // starts 0, 50, 100, 150
  opt.max_segments_per_scene = 3;
  EXPECT_EQ(CountSegments(scene, opt), 3);

  FakeBackend backend;
  absl::StatusOr<std::unique_ptr<OracleRaySource>> oracle = OracleRaySource::Create({});
  ASSERT_TRUE(oracle.ok());
  SequenceOptions plain;
  SequenceResult result;
  ASSERT_TRUE(RunSequences(backend, scene, **oracle, plain, nullptr, &result).ok());
  ASSERT_EQ(result.segments.size(), 2u);
  EXPECT_EQ(backend.sessions, 1);
  EXPECT_EQ(backend.resets, 2);
  ASSERT_EQ(backend.motions.size(), 200u);
  EXPECT_FALSE(backend.motions[0].has_value());    // first frame of segment 0
  EXPECT_FALSE(backend.motions[100].has_value());  // first frame of segment 1
  ASSERT_TRUE(backend.motions[1].has_value());
  const core::Pose2 expected = core::RelativePose(scene.Pose(0), scene.Pose(1));
  EXPECT_NEAR(backend.motions[1]->x, expected.x, kTol);
  EXPECT_NEAR(backend.motions[1]->y, expected.y, kTol);
  EXPECT_NEAR(backend.motions[1]->yaw, expected.yaw, kTol);
  // Errors are against the truth of each frame: the fake always answers (0, 0).
  EXPECT_EQ(result.segments[1].start_frame, 100);
  EXPECT_NEAR(result.segments[1].errors[0], std::hypot(scene.Pose(100).x, scene.Pose(100).y), kTol);
  EXPECT_TRUE(result.heatmaps.empty());  // the fake exposes no posterior
}

TEST(RunnerTest, FailedObservationsAccumulateOdometry) {
  InMemoryScene scene("line", Room(), Line(100));
  FakeBackend backend;
  FlakySource source;
  SequenceResult result;
  ASSERT_TRUE(RunSequences(backend, scene, source, {}, nullptr, &result).ok());
  ASSERT_EQ(result.segments.size(), 1u);
  EXPECT_EQ(result.failed_observations, 33);  // frames 2, 5, ..., 98
  ASSERT_EQ(backend.motions.size(), 67u);
  // Step 2 (frame 3) carries the motion from frame 1 to frame 3 (frame 2 failed).
  ASSERT_TRUE(backend.motions[2].has_value());
  const core::Pose2 expected = core::RelativePose(scene.Pose(1), scene.Pose(3));
  EXPECT_NEAR(backend.motions[2]->x, expected.x, kTol);
  EXPECT_NEAR(backend.motions[2]->yaw, expected.yaw, kTol);
  // The failed frame is recorded (as the odometry-propagated estimate) with a finite error.
  EXPECT_EQ(result.segments[0].errors.size(), 100u);
  EXPECT_TRUE(std::isfinite(result.segments[0].errors[2]));
}

TEST(RunnerTest, OracleSourceMatchesRayCasts) {
  auto fp = Room();
  InMemoryScene scene("room", fp, Line(1));
  OracleOptions o;
  o.bearings.bearings = {0.0, 0.5, -0.5};
  absl::StatusOr<std::unique_ptr<OracleRaySource>> src = OracleRaySource::Create(o);
  ASSERT_TRUE(src.ok());
  absl::StatusOr<EvalFrame> frame = scene.Frame(0, {});
  ASSERT_TRUE(frame.ok());
  absl::StatusOr<core::Rays> rays = (*src)->RaysFor(scene, *frame);
  ASSERT_TRUE(rays.ok());
  ASSERT_EQ(rays->size(), 3u);
  // Truth at world (-2, 0.5), yaw 0: the east wall's inner face is at world x = 2.95.
  EXPECT_NEAR(rays->ranges[0], 4.95, 0.051);
  const core::Pose2 m = fp->WorldToMap(frame->world_pose);
  EXPECT_NEAR(rays->ranges[1], core::CastRay(*fp, m.translation(), 0.5, 10.0), kTol);
  // Default bearings: the camera's 10-degree fan (11 rays for a 106-degree camera).
  absl::StatusOr<std::unique_ptr<OracleRaySource>> fan = OracleRaySource::Create({});
  ASSERT_TRUE(fan.ok());
  EXPECT_EQ((*fan)->RaysFor(scene, *frame)->size(), 11u);
  OracleOptions bad;
  bad.max_range_m = 0;
  EXPECT_FALSE(OracleRaySource::Create(bad).ok());
}

TEST(RunnerTest, MissingInputsAreSetupErrors) {
  // A depth source on frames without depth images must fail loudly, not
  // report 0 % recall.
  InMemoryScene scene("room", Room(), Line(120));
  absl::StatusOr<std::unique_ptr<DepthImageRaySource>> depth = DepthImageRaySource::Create({});
  ASSERT_TRUE(depth.ok());
  FakeBackend backend;
  SequenceResult seq;
  EXPECT_EQ(RunSequences(backend, scene, **depth, {}, nullptr, &seq).code(),
            absl::StatusCode::kFailedPrecondition);
  ExperimentConfig c;
  c.name = "depth";
  c.source = SourceKind::kDepthImage;
  EXPECT_EQ(RunExperiment(c, {&scene}, nullptr, nullptr, false).status().code(),
            absl::StatusCode::kFailedPrecondition);
}

TEST(RunnerTest, SourcesReportMissingInputs) {
  InMemoryScene scene("room", Room(), Line(1));
  const EvalFrame frame = *scene.Frame(0, {});
  absl::StatusOr<std::unique_ptr<DepthImageRaySource>> depth = DepthImageRaySource::Create({});
  ASSERT_TRUE(depth.ok());
  EXPECT_EQ((*depth)->RaysFor(scene, frame).status().code(), absl::StatusCode::kFailedPrecondition);
  absl::StatusOr<std::unique_ptr<ColumnDepthRaySource>> cols = ColumnDepthRaySource::Create({});
  ASSERT_TRUE(cols.ok());
  EXPECT_EQ((*cols)->RaysFor(scene, frame).status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_EQ(scene.Frame(5, {}).status().code(), absl::StatusCode::kOutOfRange);
}

TEST(RunnerTest, SingleFrameInProcessFindsTheRoomPose) {
  // In a plain rectangle with oracle rays the pose is ambiguous only by the
  // room's 180-degree symmetry, so position recall at 1 m is at least half,
  // and the argmax/refined records are filled for every frame.
  auto fp = Room();
  std::vector<EvalFrame> frames;
  for (int i = 0; i < 8; ++i) {
    EvalFrame f;
    f.world_pose = {-1.5 + 0.4 * i, -0.8 + 0.2 * i, 0.3 + 0.7 * i};
    f.intrinsics = Camera();
    frames.push_back(f);
  }
  InMemoryScene scene("room", fp, frames);
  ExperimentConfig c;
  c.name = "room";
  c.run_sequences = false;
  absl::StatusOr<ExperimentResult> r = RunExperiment(c, {&scene}, nullptr, nullptr, false);
  ASSERT_TRUE(r.ok()) << r.status();
  ASSERT_EQ(r->single.frames.size(), 8u);
  int within = 0;
  for (const SingleFrameRecord& f : r->single.frames) {
    EXPECT_TRUE(std::isfinite(f.argmax_error.position_m));
    if (f.refined_error.position_m < 1.0) ++within;
  }
  EXPECT_GE(within, 4);
}

// model_matching: the manifest's calibration fills what the experiment left
// unset; explicit keys win; a missing manifest is an error, not a silent default.
TEST(RunnerTest, ModelMatchingAppliesTheManifestUnlessExplicit) {
  core::testing::ScopedTempDir dir("floc_eval_matching");
  nlohmann::json m = core::testing::MonoManifestJson(std::string(64, 'a'));
  m["output"]["columns"] = 40;
  m["matching"] = {{"cost", "l1"}, {"scale", 3.0}, {"ray_spacing_deg", 5.0}};
  ASSERT_TRUE(core::WriteFileAtomic(dir.file("manifest.json"), m.dump()).ok());
  ExperimentConfig c;
  const std::string base =
      R"({"name":"m","source":"encoder","model_matching":true,"encoder_dir":")" +
      dir.path().string() + "\"";
  ASSERT_TRUE(ApplyExperimentJson(base + "}", &c).ok());
  absl::StatusOr<ExperimentConfig> got = WithModelMatching(c);
  ASSERT_TRUE(got.ok()) << got.status();
  EXPECT_EQ(got->localizer.likelihood.cost, core::RobustCost::kL1);
  EXPECT_EQ(got->localizer.likelihood.scale, 3.0);
  EXPECT_NEAR(got->column_bearings.spacing_rad, 5.0 * core::kPi / 180.0, 1e-12);

  ExperimentConfig e;
  ASSERT_TRUE(ApplyExperimentJson(base + R"(,"scale":9,"cost":"asymmetric"})", &e).ok());
  got = WithModelMatching(e);
  ASSERT_TRUE(got.ok()) << got.status();
  EXPECT_EQ(got->localizer.likelihood.cost, core::RobustCost::kAsymmetric);
  EXPECT_EQ(got->localizer.likelihood.scale, 9.0);

  ExperimentConfig off;
  ASSERT_TRUE(
      ApplyExperimentJson(
          R"({"name":"m","source":"encoder","encoder_dir":")" + dir.path().string() + "\"}", &off)
          .ok());
  EXPECT_EQ(WithModelMatching(off)->localizer.likelihood.scale, off.localizer.likelihood.scale);

  ExperimentConfig missing;
  ASSERT_TRUE(
      ApplyExperimentJson(
          R"({"name":"m","source":"encoder","model_matching":true,"encoder_dir":"/nonexistent/x"})",
          &missing)
          .ok());
  EXPECT_EQ(WithModelMatching(missing).status().code(), absl::StatusCode::kNotFound);
}

}  // namespace
}  // namespace floc::eval
