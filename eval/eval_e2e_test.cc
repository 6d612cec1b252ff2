// End-to-end: a procedural building and a tour from the sim library, oracle
// rays, single-frame and sequence evaluation in process, and the report files.
// Bounded (a few seconds in Release on 2 cores).
//
// Thresholds come from what the method must achieve, not from observed
// values. Oracle rays are the upper bound of every observation model, so
// floc with oracle rays must do at least as well as the best published
// learned models (FLoc paper, Tables 2 and 3):
//  * sequences: SR@1m >= 89.2 % (F3Loc_s on Gibson(t)), i.e. every segment
//    when there are only a few; the same for rendered depth images, which
//    are a better observation than a network's depth estimate;
//  * single frame on independent poses: SR@1m >= 47.4 % and SR@0.1m >= 16.0 %
//    (the best learned Gibson(f) figures). Single frames stay ambiguous even
//    with perfect rays (procedural buildings repeat rooms), so no more is
//    required; and when the right place wins (error < 1 m) the median error
//    must be below the 0.1 m grid cell.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <random>

#include "core/raymap.h"
#include "eval/report.h"
#include "eval/runner.h"
#include "eval/synth_scene.h"
#include "sim/building.h"
#include "sim/camera.h"

namespace floc::eval {
namespace {

// Forward clearance from a world pose.
double Clearance(const core::Floorplan& fp, const core::Pose2& world, double dyaw) {
  const core::Pose2 m = fp.WorldToMap(world);
  return core::CastRay(fp, m.translation(), m.yaw + dyaw, 5.0);
}

bool IsFreeAt(const core::Floorplan& fp, const core::Pose2& world) {
  const core::Pose2 m = fp.WorldToMap(world);
  return fp.IsFree(static_cast<int>(std::floor(m.x / fp.resolution())),
                   static_cast<int>(std::floor(m.y / fp.resolution())));
}

// Independent poses with 0.3 m clearance, as single-frame datasets sample them.
std::vector<EvalFrame> RandomPoses(const core::Floorplan& fp, int n, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<EvalFrame> frames;
  for (int tries = 0; tries < 1000000 && static_cast<int>(frames.size()) < n; ++tries) {
    const core::Pose2 w =
        fp.MapToWorld({u(rng) * fp.width_m(), u(rng) * fp.height_m(), u(rng) * core::kTwoPi});
    bool ok = IsFreeAt(fp, w);
    for (int k = 0; ok && k < 8; ++k) ok = Clearance(fp, w, k * core::kPi / 4) > 0.3;
    if (!ok) continue;
    EvalFrame f;
    f.world_pose = w;
    f.intrinsics = sim::GibsonIntrinsics();
    frames.push_back(f);
  }
  return frames;
}

TEST(EvalE2eTest, OracleRaysLocalizeAProceduralBuilding) {
  // A Gibson(t)-style tour (through doors between rooms) in a procedural
  // apartment, generated in process with the sim library.
  constexpr int kSegments = 3;
  SynthSceneOptions so;
  so.seed = 9'000'001;
  so.style = sim::BuildingStyle::kApartment;
  so.building.min_size_m = 10;
  so.building.max_size_m = 14;
  so.trajectory.frames = kSegments * kSegmentLength;
  // Gibson's field of view at a quarter of its pixels keeps rendering cheap.
  so.intrinsics = core::PinholeIntrinsics::FromHorizontalFov(320, 240, 2 * std::atan(4.0 / 3.0));
  absl::StatusOr<std::unique_ptr<SceneInterface>> tour = GenerateSynthScene("tour", so);
  ASSERT_TRUE(tour.ok()) << tour.status();
  const std::shared_ptr<const core::Floorplan> floorplan = (*tour)->floorplan();
  InMemoryScene poses("poses", floorplan, RandomPoses(*floorplan, 120, 11));
  ASSERT_EQ(poses.num_frames(), 120);
  core::ThreadPool pool(1);

  ExperimentConfig seq_config;
  seq_config.name = "oracle-seq";
  seq_config.run_single_frame = false;
  absl::StatusOr<ExperimentResult> seq =
      RunExperiment(seq_config, {tour->get()}, nullptr, &pool, false);
  ASSERT_TRUE(seq.ok()) << seq.status();
  const ExperimentSummary s = Summarize(*seq);
  ASSERT_TRUE(s.has_sequences);
  EXPECT_EQ(s.sequence.num_segments, kSegments);
  const double required = std::ceil(0.892 * kSegments) / kSegments;
  EXPECT_GE(s.sequence.success_rate[0], required) << "SR@1m over " << kSegments << " segments";
  EXPECT_LE(s.sequence.rmse_succ_m, 0.3);  // inside the paper's 0.3 m success radius
  EXPECT_EQ(s.converge_1m.num_converged, s.sequence.num_succ_1m);
  EXPECT_FALSE(seq->sequence.heatmaps.empty());

  // Rendered depth images see the furniture the floorplan lacks; they are a
  // better observation than a network's depth estimate, so they too must
  // reach F3Loc's learned Gibson(t) SR@1m.
  ExperimentConfig depth_config;
  depth_config.name = "depth-seq";
  depth_config.source = SourceKind::kDepthImage;
  depth_config.run_single_frame = false;
  absl::StatusOr<ExperimentResult> depth =
      RunExperiment(depth_config, {tour->get()}, nullptr, &pool, false);
  ASSERT_TRUE(depth.ok()) << depth.status();
  const ExperimentSummary d = Summarize(*depth);
  ASSERT_TRUE(d.has_sequences);
  EXPECT_EQ(d.failed_observations, 0);
  EXPECT_GE(d.sequence.success_rate[0], required) << "depth SR@1m";

  ExperimentConfig single_config;
  single_config.name = "oracle-single";
  single_config.run_sequences = false;
  absl::StatusOr<ExperimentResult> single =
      RunExperiment(single_config, {&poses}, nullptr, &pool, false);
  ASSERT_TRUE(single.ok()) << single.status();
  const ExperimentSummary f = Summarize(*single);
  ASSERT_TRUE(f.has_single);
  EXPECT_EQ(f.refined.num_frames, 120);
  EXPECT_GE(f.refined.sr_1m, 0.474);
  EXPECT_GE(f.refined.sr_0_1m, 0.160);
  std::vector<double> right_mode;
  for (const SingleFrameRecord& r : single->single.frames) {
    if (r.refined_error.position_m < 1.0) right_mode.push_back(r.refined_error.position_m);
  }
  ASSERT_FALSE(right_mode.empty());
  std::nth_element(right_mode.begin(), right_mode.begin() + right_mode.size() / 2,
                   right_mode.end());
  EXPECT_LT(right_mode[right_mode.size() / 2], 0.1);
  std::printf(
      "e2e: oracle sequences SR@1m %.2f SR@0.2m %.2f RMSE(Succ) %.3f; depth sequences SR@1m "
      "%.2f SR@0.2m %.2f; oracle single SR@0.1m argmax %.2f refined %.2f, SR@1m %.2f\n",
      s.sequence.success_rate[0], s.sequence.success_rate[3], s.sequence.rmse_succ_m,
      d.sequence.success_rate[0], d.sequence.success_rate[3], f.argmax.sr_0_1m, f.refined.sr_0_1m,
      f.refined.sr_1m);

  const std::string dir = ::testing::TempDir() + "/floc_eval_e2e";
  std::filesystem::remove_all(dir);
  ReportOptions o;
  o.out_dir = dir;
  absl::StatusOr<std::vector<std::string>> files = WriteReport({*seq, *depth, *single}, o);
  ASSERT_TRUE(files.ok()) << files.status();
  EXPECT_TRUE(std::filesystem::exists(dir + "/posterior_oracle-seq.png"));
  EXPECT_TRUE(std::filesystem::exists(dir + "/trajectories_oracle-seq.png"));
}

// A 12-20 m office toured for two segments by a Gibson-FoV camera.
SynthSceneOptions TwoSegmentOfficeTour(uint64_t seed) {
  SynthSceneOptions so;
  so.seed = seed;
  so.style = sim::BuildingStyle::kOffice;
  so.building.min_size_m = 12;
  so.building.max_size_m = 20;
  so.trajectory.frames = 2 * kSegmentLength;
  so.intrinsics = core::PinholeIntrinsics::FromHorizontalFov(320, 240, 2 * std::atan(4.0 / 3.0));
  return so;
}

// Plan versus reality, end to end: the localizer gets the building's plan
// as an architect's raw drawing (text, grid and dimension lines, hatching,
// door swings, grey partitions, title block, sheet frame) imported with
// core::ImportDrawing, while the camera sees the real building. It must
// track as on the exact plan and never report "tracking" while > 1 m off.
// (Plans with walls missing or added: the next test, and floc-plan-bench.)
TEST(EvalE2eTest, APlanImportedFromARawDrawingTracksLikeTheExactPlan) {
  SynthSceneOptions so = TwoSegmentOfficeTour(9'000'011);
  so.plan_from_drawing = true;
  absl::StatusOr<std::unique_ptr<SceneInterface>> tour = GenerateSynthScene("drawing", so);
  ASSERT_TRUE(tour.ok()) << tour.status();
  // The plan really is the imported drawing: another grid, cropped.
  ASSERT_NE((*tour)->floorplan()->content_hash(), (*tour)->building_floorplan()->content_hash());
  EXPECT_DOUBLE_EQ((*tour)->floorplan()->resolution(), 0.02);
  core::ThreadPool pool(1);
  ExperimentConfig c;
  c.name = "drawing";
  c.run_single_frame = false;
  absl::StatusOr<ExperimentResult> r = RunExperiment(c, {tour->get()}, nullptr, &pool, false);
  ASSERT_TRUE(r.ok()) << r.status();
  const ExperimentSummary s = Summarize(*r);
  ASSERT_EQ(s.sequence.num_segments, 2);
  EXPECT_EQ(s.sequence.success_rate[0], 1.0);
  EXPECT_LE(s.sequence.rmse_all_m, 0.3);
  EXPECT_EQ(s.false_tracking_rate, 0.0);
}

// Plan versus reality with a plan that is wrong: walls missing and added,
// walls shifted, doors drawn closed (floc-plan-bench's "mixed" plan). With
// the plan-tolerant matching docs/plans.md recommends (truncated L1 at 1/m,
// 1 m cap, walls crossable with probability 0.3) the localizer may fail to
// converge, but it must not say "tracking" while more than 1 m off.
TEST(EvalE2eTest, APerturbedPlanSessionStaysHonestAboutItsStatus) {
  SynthSceneOptions so = TwoSegmentOfficeTour(9'000'013);
  so.plan = {.seed = so.seed,
             .remove_wall_fraction = 0.1,
             .add_wall_fraction = 0.05,
             .shift_m = 0.2,
             .close_door_fraction = 0.2};
  absl::StatusOr<std::unique_ptr<SceneInterface>> tour = GenerateSynthScene("mixed", so);
  ASSERT_TRUE(tour.ok()) << tour.status();
  ASSERT_NE((*tour)->floorplan()->content_hash(), (*tour)->building_floorplan()->content_hash());
  core::ThreadPool pool(1);
  ExperimentConfig c;
  c.name = "mixed";
  c.run_single_frame = false;
  c.localizer.likelihood.cost = core::RobustCost::kTruncatedL1;
  c.localizer.likelihood.scale = 1.0;
  c.localizer.likelihood.truncation_m = 1.0;
  c.localizer.filter.wall_crossing.crossing_probability = 0.3;
  absl::StatusOr<ExperimentResult> r = RunExperiment(c, {tour->get()}, nullptr, &pool, false);
  ASSERT_TRUE(r.ok()) << r.status();
  const ExperimentSummary s = Summarize(*r);
  ASSERT_EQ(s.sequence.num_segments, 2);
  EXPECT_EQ(s.false_tracking_rate, 0.0);
  int64_t tracking = 0;
  for (const SegmentRecord& seg : r->sequence.segments) {
    tracking += std::count(seg.statuses.begin(), seg.statuses.end(), core::TrackStatus::kTracking);
  }
  // Not vacuous: the session does reach "tracking" on the wrong plan.
  EXPECT_GT(tracking, 0);
}

}  // namespace
}  // namespace floc::eval
