#include "eval/report.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <sstream>

namespace floc::eval {
namespace {

using ::testing::HasSubstr;

std::shared_ptr<const core::Floorplan> Box() {
  // 4 m x 3 m room at 0.05 m with a one-pixel wall all around.
  const int w = 80, h = 60;
  std::vector<core::Occupancy> cells(w * h, core::Occupancy::kFree);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      if (x == 0 || y == 0 || x == w - 1 || y == h - 1) {
        cells[y * w + x] = core::Occupancy::kOccupied;
      }
    }
  }
  absl::StatusOr<core::Floorplan> fp =
      core::Floorplan::FromOccupancy(w, h, 0.05, {}, std::move(cells));
  EXPECT_TRUE(fp.ok());
  return std::make_shared<const core::Floorplan>(std::move(*fp));
}

// A result with known figures: 4 single frames (2 refined within 0.1 m, 1
// argmax within 0.1 m) and 2 segments (one succeeding at every threshold).
ExperimentResult MakeResult() {
  ExperimentResult r;
  r.config.name = "synthetic";
  r.config.description = "cost 0.3 |e|";
  r.backend = "in-process";
  r.floorplans["box"] = Box();
  const double errs[4][2] = {{0.08, 0.02}, {0.3, 0.05}, {0.7, 0.6}, {3.0, 3.0}};
  for (int i = 0; i < 4; ++i) {
    SingleFrameRecord f;
    f.scene = i < 3 ? "rooms/box" : "halls/box";  // two scene groups
    f.frame = i;
    f.argmax_error = {errs[i][0], 0.01};
    f.refined_error = {errs[i][1], 0.01};
    f.likelihood_ms = 1.0 + i;
    r.single.frames.push_back(f);
  }
  for (int s = 0; s < 2; ++s) {
    SegmentRecord seg;
    seg.scene = "box";
    seg.start_frame = 100 * s;
    for (int k = 0; k < 100; ++k) {
      const double e = s == 0 ? (k < 20 ? 2.0 : 0.1) : 1.5;
      seg.truth.push_back({1.0 + 0.02 * k, 1.5, 0});
      seg.estimate.push_back({1.0 + 0.02 * k + e, 1.5, 0});
      seg.argmax.push_back(seg.estimate.back());
      seg.errors.push_back(e);
      seg.heading_errors.push_back(0.0);
      seg.argmax_errors.push_back(e);
      seg.statuses.push_back(k < 30 ? core::TrackStatus::kConverging
                                    : core::TrackStatus::kTracking);
      seg.timings.push_back({2.0, 1.0, 0.5, 0.25});
      seg.round_trip_ms.push_back(4.0);
    }
    r.sequence.segments.push_back(seg);
  }
  HeatmapSnapshot snap;
  snap.step = 1;
  snap.posterior = cv::Mat(30, 40, CV_32F, cv::Scalar(1.0f / 1200));
  snap.posterior.at<float>(15, 20) = 0.5f;
  snap.cell_size_m = 0.1;
  snap.truth_map = {2.0, 1.5, 0.3};
  snap.estimate_map = {2.05, 1.55, 0.3};
  r.sequence.heatmaps.push_back(snap);
  r.sequence.heatmap_scene = "box";
  return r;
}

TEST(ReportTest, SummaryHasKnownFigures) {
  const ExperimentSummary s = Summarize(MakeResult());
  ASSERT_TRUE(s.has_single);
  EXPECT_DOUBLE_EQ(s.argmax.sr_0_1m, 0.25);
  EXPECT_DOUBLE_EQ(s.refined.sr_0_1m, 0.5);
  EXPECT_DOUBLE_EQ(s.refined.sr_1m, 0.75);
  ASSERT_TRUE(s.has_sequences);
  EXPECT_EQ(s.sequence.num_segments, 2);
  EXPECT_DOUBLE_EQ(s.sequence.success_rate[0], 0.5);  // 1 m
  EXPECT_DOUBLE_EQ(s.sequence.success_rate[3], 0.5);  // 0.2 m
  EXPECT_NEAR(s.sequence.rmse_succ_m, 0.1, 1e-12);
  EXPECT_NEAR(s.sequence.rmse_all_m, 0.8, 1e-12);
  EXPECT_EQ(s.converge_1m.num_converged, 1);
  EXPECT_DOUBLE_EQ(s.converge_1m.median_frames, 21);
  EXPECT_DOUBLE_EQ(s.reported_tracking.median_frames, 31);
  // 140 tracking frames, 70 of them (segment 1) >= 1 m off.
  EXPECT_EQ(s.tracking_frames, 140);
  EXPECT_DOUBLE_EQ(s.false_tracking_rate, 0.5);
  EXPECT_DOUBLE_EQ(s.stage_likelihood.median_ms, 2.0);
  // Success vs frames at 1 m: frames 10 and 20 fail (errors 2.0), 30+ succeed for segment 0.
  ASSERT_GE(s.success_vs_frames.rate.size(), 3u);
  EXPECT_DOUBLE_EQ(s.success_vs_frames.rate[1][0], 0.0);
  EXPECT_DOUBLE_EQ(s.success_vs_frames.rate[2][0], 0.5);
}

TEST(ReportTest, MarkdownAndJsonCarryTheFigures) {
  const std::vector<ExperimentResult> results = {MakeResult()};
  const std::vector<ExperimentSummary> summaries = {Summarize(results[0])};
  ReportOptions o;
  o.command = "floc-eval --test";
  const std::string md = RenderMarkdown(summaries, o);
  EXPECT_THAT(md, HasSubstr("| synthetic | oracle | 36 |"));
  EXPECT_THAT(md, HasSubstr("| 25.0 | 50.0 |"));  // SR@0.1m argmax, refined
  EXPECT_THAT(md, HasSubstr("floc-eval --test"));
  EXPECT_THAT(md, HasSubstr("cost 0.3 \\|e\\|"));  // pipes escaped inside the table
  const nlohmann::json j = nlohmann::json::parse(RenderJson(results, summaries, o));
  const nlohmann::json& e = j["experiments"][0];
  EXPECT_DOUBLE_EQ(e["single_frame"]["refined"]["sr_0_1m"].get<double>(), 0.5);
  // Per group: frames 0-2 (refined errors 0.02, 0.05, 0.6 m) and frame 3 (3 m).
  const nlohmann::json& g = e["single_frame"]["refined_by_group"];
  ASSERT_EQ(g.size(), 2u);
  EXPECT_EQ(g["rooms"]["frames"].get<int>(), 3);
  EXPECT_NEAR(g["rooms"]["sr_0_1m"].get<double>(), 2.0 / 3.0, 1e-12);
  EXPECT_DOUBLE_EQ(g["rooms"]["sr_1m"].get<double>(), 1.0);
  EXPECT_EQ(g["halls"]["frames"].get<int>(), 1);
  EXPECT_DOUBLE_EQ(g["halls"]["sr_1m"].get<double>(), 0.0);
  EXPECT_DOUBLE_EQ(e["sequences"]["refined"]["success"]["0.2m"].get<double>(), 0.5);
  EXPECT_EQ(e["sequences"]["segments"].size(), 2u);
  EXPECT_EQ(e["sequences"]["segments"][0]["frames_to_converge_1m"].get<int>(), 21);
  EXPECT_TRUE(e["sequences"]["segments"][1]["frames_to_converge_1m"].is_null());
}

TEST(ReportTest, JsonNamesTheModelOfAnEncoderExperimentOnly) {
  ExperimentResult enc = MakeResult();
  enc.config.source = SourceKind::kEncoder;
  enc.config.encoder_dir = "models/some-model";
  enc.model_version = "some-model-0123456789ab";
  const std::vector<ExperimentResult> results = {MakeResult(), enc};
  const std::vector<ExperimentSummary> summaries = {Summarize(results[0]), Summarize(results[1])};
  const nlohmann::json j = nlohmann::json::parse(RenderJson(results, summaries, ReportOptions{}));
  const nlohmann::json& oracle = j["experiments"][0]["config"];
  EXPECT_FALSE(oracle.contains("encoder_dir"));
  EXPECT_FALSE(oracle.contains("model_version"));
  const nlohmann::json& c = j["experiments"][1]["config"];
  EXPECT_EQ(c["encoder_dir"].get<std::string>(), "models/some-model");
  EXPECT_EQ(c["model_version"].get<std::string>(), "some-model-0123456789ab");
}

TEST(ReportTest, WritesAllFiles) {
  const std::string dir = ::testing::TempDir() + "/floc_report_test";
  std::filesystem::remove_all(dir);
  ReportOptions o;
  o.out_dir = dir;
  absl::StatusOr<std::vector<std::string>> files = WriteReport({MakeResult()}, o);
  ASSERT_TRUE(files.ok()) << files.status();
  for (const char* name : {"results.md", "results.json", "recall_curves.png",
                           "success_vs_frames.png", "success_vs_frames_synthetic.png",
                           "trajectories_synthetic.png", "posterior_synthetic.png"}) {
    EXPECT_TRUE(std::filesystem::exists(dir + "/" + name)) << name;
  }
  const cv::Mat plot = cv::imread(dir + "/recall_curves.png");
  EXPECT_EQ(plot.cols, 900);
  EXPECT_EQ(plot.rows, 560);
}

TEST(ReportTest, LinePlotDrawsSeries) {
  const cv::Mat img = LinePlot("t", "x", "y", {{"a", {0, 1}, {0, 1}}}, 0, 1, 0, 1);
  ASSERT_EQ(img.type(), CV_8UC3);
  // The diagonal's midpoint is coloured (not white, not grey grid).
  const cv::Vec3b& mid = img.at<cv::Vec3b>(60 + (560 - 60 - 60) / 2, 70 + (900 - 70 - 230) / 2);
  EXPECT_NE(mid, cv::Vec3b(255, 255, 255));
}

}  // namespace
}  // namespace floc::eval
