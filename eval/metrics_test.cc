#include "eval/metrics.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace floc::eval {
namespace {

using ::testing::ElementsAre;
using ::testing::Optional;

constexpr double kTol = 1e-12;

TEST(HeadingErrorTest, WrapsAroundTheCircle) {
  EXPECT_NEAR(HeadingError(359 * kDeg, 1 * kDeg), 2 * kDeg, 1e-9);
  EXPECT_NEAR(HeadingError(1 * kDeg, 359 * kDeg), 2 * kDeg, 1e-9);
  EXPECT_NEAR(HeadingError(-179 * kDeg, 179 * kDeg), 2 * kDeg, 1e-9);
  EXPECT_NEAR(HeadingError(0, core::kPi), core::kPi, 1e-9);
  EXPECT_NEAR(HeadingError(0, -core::kPi), core::kPi, 1e-9);
  EXPECT_NEAR(HeadingError(10 * core::kTwoPi + 0.25, 0.0), 0.25, 1e-9);
  EXPECT_NEAR(HeadingError(0.3, 0.3), 0.0, kTol);
}

TEST(PoseErrorTest, EuclideanPositionAndWrappedHeading) {
  const PoseError e = ComputePoseError({3.0, 4.0, 350 * kDeg}, {0.0, 0.0, 20 * kDeg});
  EXPECT_NEAR(e.position_m, 5.0, kTol);
  EXPECT_NEAR(e.heading_rad, 30 * kDeg, 1e-9);
}

TEST(RecallTest, ThresholdsAreStrict) {
  // One error exactly at each threshold: none of them count at that threshold.
  const std::vector<PoseError> errors = {{0.1, 0}, {0.5, 0}, {1.0, 0}, {0.05, 0}};
  EXPECT_NEAR(Recall(errors, 0.1), 0.25, kTol);
  EXPECT_NEAR(Recall(errors, 0.5), 0.50, kTol);
  EXPECT_NEAR(Recall(errors, 1.0), 0.75, kTol);
  EXPECT_NEAR(Recall(errors, 1.0 + 1e-9), 1.0, kTol);
}

TEST(RecallTest, EmptyAndNonFinite) {
  EXPECT_EQ(Recall({}, 1.0), 0.0);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_NEAR(Recall({{nan, 0}, {inf, 0}, {0.2, nan}, {0.2, 0}}, 1.0, 30 * kDeg), 0.25, kTol);
}

TEST(SingleFrameRecallTest, KnownAnswer) {
  // 8 frames, designed so every figure differs.
  const std::vector<PoseError> errors = {
      {0.05, 1 * kDeg},    // all four
      {0.09, 179 * kDeg},  // position thresholds, fails 30 deg
      {0.3, 29 * kDeg},    // 0.5, 1, 1/30
      {0.3, 30 * kDeg},    // 0.5, 1 (30 deg exactly is a miss)
      {0.7, 2 * kDeg},     // 1, 1/30
      {0.99, 0},           // 1, 1/30
      {1.5, 0},            // none
      {20.0, 0},           // none
  };
  const SingleFrameRecall r = ComputeSingleFrameRecall(errors);
  EXPECT_EQ(r.num_frames, 8);
  EXPECT_NEAR(r.sr_0_1m, 2.0 / 8, kTol);
  EXPECT_NEAR(r.sr_0_5m, 4.0 / 8, kTol);
  EXPECT_NEAR(r.sr_1m, 6.0 / 8, kTol);
  EXPECT_NEAR(r.sr_1m_30deg, 4.0 / 8, kTol);
  EXPECT_NEAR(r.median_position_m, 0.5 * (0.3 + 0.7), kTol);
}

TEST(SingleFrameRecallTest, HeadingWrapAroundCountsAsSmallError) {
  // Estimates at 355 deg for truth at 5 deg are 10 deg off, not 350.
  std::vector<PoseError> errors;
  for (int i = 0; i < 4; ++i) {
    errors.push_back(ComputePoseError({0.2, 0, 355 * kDeg}, {0, 0, 5 * kDeg}));
  }
  errors.push_back(ComputePoseError({0.2, 0, 185 * kDeg}, {0, 0, 5 * kDeg}));
  EXPECT_NEAR(ComputeSingleFrameRecall(errors).sr_1m_30deg, 0.8, kTol);
}

TEST(RecallCurveTest, MonotoneWithKnownSteps) {
  const std::vector<PoseError> errors = {{0.1, 0}, {0.2, 0}, {0.3, 1.0}, {0.4, 0}};
  const RecallCurve c = ComputeRecallCurve(errors, {0.1, 0.2, 0.25, 0.5});
  EXPECT_THAT(c.recall, ElementsAre(0.0, 0.25, 0.5, 1.0));
  const RecallCurve h = ComputeRecallCurve(errors, {0.5}, 30 * kDeg);
  EXPECT_THAT(h.recall, ElementsAre(0.75));
  EXPECT_THAT(LinearThresholds(1.0, 4), ElementsAre(0.25, 0.5, 0.75, 1.0));
  EXPECT_TRUE(LinearThresholds(1.0, 0).empty());
}

// A 100-frame segment: large errors, then 'good' for the last 'tail' frames.
std::vector<double> Segment(double bad, double good, int tail, int n = kSegmentLength) {
  std::vector<double> e(n, bad);
  for (int i = n - tail; i < n; ++i) e[i] = good;
  return e;
}

TEST(SegmentSuccessTest, AllOfTheLastTenMustBeBelow) {
  EXPECT_TRUE(SegmentSucceeds(Segment(5.0, 0.1, 10), 0.2));
  // Only 9 good frames at the end: the 10th-from-last is bad -> fail.
  EXPECT_FALSE(SegmentSucceeds(Segment(5.0, 0.1, 9), 0.2));
  // One bad frame in the tail (the very last) -> fail.
  std::vector<double> last_bad = Segment(5.0, 0.1, 10);
  last_bad.back() = 0.25;
  EXPECT_FALSE(SegmentSucceeds(last_bad, 0.2));
  EXPECT_TRUE(SegmentSucceeds(last_bad, 0.3));
  // Tie at the threshold is a failure.
  EXPECT_FALSE(SegmentSucceeds(Segment(5.0, 0.2, 10), 0.2));
  // A NaN error (no estimate) fails.
  std::vector<double> with_nan = Segment(5.0, 0.1, 10);
  with_nan[95] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(SegmentSucceeds(with_nan, 1.0));
  // Short segments use all their frames.
  EXPECT_TRUE(SegmentSucceeds({0.1, 0.1, 0.1}, 0.2));
  EXPECT_FALSE(SegmentSucceeds({}, 1.0));
}

TEST(SegmentSuccessTest, FramesUsedLooksAtThePrefix) {
  // Good from frame 30 to 59, bad after.
  std::vector<double> e(100, 3.0);
  for (int i = 30; i < 60; ++i) e[i] = 0.1;
  EXPECT_FALSE(SegmentSucceeds(e, 0.5, 30));  // frames 20..29 bad
  EXPECT_FALSE(SegmentSucceeds(e, 0.5, 39));  // frame 29 in the tail
  EXPECT_TRUE(SegmentSucceeds(e, 0.5, 40));   // frames 30..39
  EXPECT_TRUE(SegmentSucceeds(e, 0.5, 60));
  EXPECT_FALSE(SegmentSucceeds(e, 0.5, 61));
  EXPECT_FALSE(SegmentSucceeds(e, 0.5));
  EXPECT_FALSE(SegmentSucceeds(e, 0.5, 0));
}

TEST(SegmentRmseTest, UsesOnlyTheLastTen) {
  std::vector<double> e(100, 100.0);
  for (int i = 90; i < 100; ++i) e[i] = (i % 2 == 0) ? 0.3 : 0.4;
  EXPECT_NEAR(SegmentTailRmse(e), std::sqrt((0.09 + 0.16) / 2), kTol);
  EXPECT_NEAR(SegmentTailRmse({3.0, 4.0}), std::sqrt(12.5), kTol);
  EXPECT_EQ(SegmentTailRmse({}), 0.0);
}

TEST(SequenceMetricsTest, KnownAnswer) {
  // Four segments with tail errors chosen per threshold:
  //  A: tail 0.1 -> succeeds at 1, 0.5, 0.3, 0.2; RMSE 0.1
  //  B: tail 0.4 -> succeeds at 1, 0.5;             RMSE 0.4
  //  C: tail 0.9 with one 0.3 -> succeeds at 1 only; RMSE sqrt((9*0.81+0.09)/10)
  //  D: tail 2.0 -> fails everywhere;               RMSE 2.0
  std::vector<double> c = Segment(7.0, 0.9, 10);
  c[97] = 0.3;
  const std::vector<std::vector<double>> segments = {Segment(7.0, 0.1, 10), Segment(7.0, 0.4, 10),
                                                     c, Segment(7.0, 2.0, 10)};
  const SequenceMetrics m = ComputeSequenceMetrics(segments);
  EXPECT_EQ(m.num_segments, 4);
  EXPECT_THAT(m.thresholds, ElementsAre(1.0, 0.5, 0.3, 0.2));
  EXPECT_THAT(m.success_rate, ElementsAre(0.75, 0.5, 0.25, 0.25));
  EXPECT_EQ(m.num_succ_1m, 3);
  const double rmse_c = std::sqrt((9 * 0.81 + 0.09) / 10);
  EXPECT_NEAR(m.rmse_succ_m, (0.1 + 0.4 + rmse_c) / 3, 1e-12);
  EXPECT_NEAR(m.rmse_all_m, (0.1 + 0.4 + rmse_c + 2.0) / 4, 1e-12);
}

TEST(SequenceMetricsTest, EmptyAndNoSuccess) {
  const SequenceMetrics empty = ComputeSequenceMetrics({});
  EXPECT_EQ(empty.num_segments, 0);
  EXPECT_THAT(empty.success_rate, ElementsAre(0, 0, 0, 0));
  const SequenceMetrics none = ComputeSequenceMetrics({Segment(5, 3, 10)});
  EXPECT_EQ(none.num_succ_1m, 0);
  EXPECT_EQ(none.rmse_succ_m, 0.0);
  EXPECT_NEAR(none.rmse_all_m, 3.0, kTol);
}

TEST(SuccessVsFramesTest, GrowsAsSegmentsConverge) {
  // Segment i converges (error 0.1) from frame 20 * i on.
  std::vector<std::vector<double>> segments;
  for (int i = 0; i < 5; ++i) {
    std::vector<double> e(100, 4.0);
    for (int f = 20 * i; f < 100; ++f) e[f] = 0.1;
    segments.push_back(e);
  }
  const SuccessVsFrames s = ComputeSuccessVsFrames(segments, {10, 30, 50, 100, 1000}, {1.0, 0.05});
  ASSERT_EQ(s.rate.size(), 5u);
  EXPECT_THAT(s.rate[0], ElementsAre(0.2, 0.0));  // only segment 0
  EXPECT_THAT(s.rate[1], ElementsAre(0.4, 0.0));  // 0 and 1 (tail 20..29)
  EXPECT_THAT(s.rate[2], ElementsAre(0.6, 0.0));
  EXPECT_THAT(s.rate[3], ElementsAre(1.0, 0.0));
  EXPECT_THAT(s.rate[4], ElementsAre(1.0, 0.0));  // clamps to the segment length
}

TEST(ConvergenceTest, FramesToConvergence) {
  EXPECT_THAT(FramesToConvergence({5, 5, 0.2, 0.1, 0.1}, 0.5), Optional(3));
  // A relapse resets convergence.
  EXPECT_THAT(FramesToConvergence({0.1, 5, 0.2, 0.1}, 0.5), Optional(3));
  EXPECT_THAT(FramesToConvergence({0.1, 0.1}, 0.5), Optional(1));
  EXPECT_EQ(FramesToConvergence({0.1, 0.6}, 0.5), std::nullopt);
  EXPECT_EQ(FramesToConvergence({0.1, 0.5}, 0.5), std::nullopt);  // tie
  EXPECT_EQ(FramesToConvergence({}, 0.5), std::nullopt);
}

TEST(ConvergenceTest, ReportedTrackingAndSummary) {
  using core::TrackStatus;
  EXPECT_THAT(FramesToReportedTracking({TrackStatus::kConverging, TrackStatus::kAmbiguous,
                                        TrackStatus::kTracking, TrackStatus::kLost}),
              Optional(3));
  EXPECT_EQ(FramesToReportedTracking({TrackStatus::kConverging}), std::nullopt);
  const ConvergenceSummary s = SummarizeConvergence({3, std::nullopt, 5, 10});
  EXPECT_EQ(s.num_segments, 4);
  EXPECT_EQ(s.num_converged, 3);
  EXPECT_NEAR(s.mean_frames, 6.0, kTol);
  EXPECT_NEAR(s.median_frames, 5.0, kTol);
  EXPECT_EQ(SummarizeConvergence({std::nullopt}).mean_frames, 0.0);
}

TEST(LatencyTest, NearestRankPercentiles) {
  std::vector<double> ms;
  for (int i = 10; i >= 1; --i) ms.push_back(i);  // unsorted on purpose
  const LatencySummary s = SummarizeLatency(ms);
  EXPECT_EQ(s.count, 10);
  EXPECT_NEAR(s.mean_ms, 5.5, kTol);
  EXPECT_NEAR(s.median_ms, 5.5, kTol);
  EXPECT_NEAR(s.p90_ms, 9.0, kTol);
  EXPECT_NEAR(s.max_ms, 10.0, kTol);
  EXPECT_EQ(SummarizeLatency({}).count, 0);
  EXPECT_NEAR(SummarizeLatency({7.0}).p90_ms, 7.0, kTol);
}

core::LikelihoodVolume MakeVolume(int w, int h, int o, float fill) {
  core::LikelihoodVolume v;
  v.width = w;
  v.height = h;
  v.num_headings = o;
  v.log_likelihood.assign(static_cast<size_t>(w) * h * o, fill);
  return v;
}

TEST(F3LocArgmaxTest, SingleMaximum) {
  core::LikelihoodVolume v = MakeVolume(4, 3, 6, -10.f);
  v.log_likelihood[5 * 12 + 2 * 4 + 1] = -1.f;  // heading 5, cy 2, cx 1
  const VolumeArgmax a = F3LocArgmax(v);
  EXPECT_EQ(a.cx, 1);
  EXPECT_EQ(a.cy, 2);
  EXPECT_EQ(a.heading, 5);
  EXPECT_EQ(a.log_likelihood, -1.f);
}

TEST(F3LocArgmaxTest, TiesTakeFirstRowMajorCellThenFirstHeading) {
  core::LikelihoodVolume v = MakeVolume(4, 3, 6, -10.f);
  const int64_t cells = 12;
  // Equal maxima at (cx 3, cy 0, o 4), (cx 0, cy 1, o 0) and (cx 3, cy 0, o 2):
  // row-major the first cell is (cx 3, cy 0) [index 3 < 4]; its first maximal
  // heading is 2, even though another cell has a maximum at heading 0.
  v.log_likelihood[4 * cells + 0 * 4 + 3] = -2.f;
  v.log_likelihood[0 * cells + 1 * 4 + 0] = -2.f;
  v.log_likelihood[2 * cells + 0 * 4 + 3] = -2.f;
  const VolumeArgmax a = F3LocArgmax(v);
  EXPECT_EQ(a.cx, 3);
  EXPECT_EQ(a.cy, 0);
  EXPECT_EQ(a.heading, 2);
}

TEST(F3LocArgmaxTest, AllMinusInfinityOrEmptyHasNoArgmax) {
  EXPECT_EQ(F3LocArgmax(MakeVolume(2, 2, 4, -std::numeric_limits<float>::infinity())).cx, -1);
  EXPECT_EQ(F3LocArgmax(core::LikelihoodVolume{}).cx, -1);
}

}  // namespace
}  // namespace floc::eval
