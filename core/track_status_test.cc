#include "core/track_status.h"

#include <gtest/gtest.h>

namespace floc::core {
namespace {

constexpr double kGood = -0.5, kBad = -10.0;  // log evidence either side of -6

PosteriorShape Concentrated(double x = 1.0) { return {{x, 2.0, 0.0}, 0.2, 0.95, 1}; }
PosteriorShape Spread() { return {{5.0, 5.0, 0.0}, 3.0, 0.3, 1}; }

TrackStatusMachine Tracking() {
  TrackStatusMachine m({});
  m.OnUpdate(kGood);
  EXPECT_EQ(m.Decide(Concentrated()).status, TrackStatus::kTracking);
  return m;
}

TEST(TrackStatusTest, ConcentrationDecidesAndArmsTheLostRule) {
  TrackStatusMachine m({});
  EXPECT_EQ(m.status(), TrackStatus::kConverging);
  EXPECT_FALSE(m.armed());
  EXPECT_EQ(m.Decide(Spread()).status, TrackStatus::kConverging);
  EXPECT_EQ(m.Decide({{0, 0, 0}, 3.0, 0.45, 2}).status, TrackStatus::kAmbiguous);
  EXPECT_EQ(m.Decide(Concentrated()).status, TrackStatus::kTracking);
  EXPECT_TRUE(m.armed());
  EXPECT_EQ(m.status(), TrackStatus::kTracking);
}

TEST(TrackStatusTest, BadUpdatesCountOnlyWhileArmed) {
  TrackStatusMachine m({});
  for (int i = 0; i < 20; ++i) {
    EXPECT_FALSE(m.OnUpdate(kBad));  // converging: the rule is not armed
    m.Decide(Spread());
  }
  EXPECT_FALSE(m.in_bad_streak());
}

TEST(TrackStatusTest, LostFramesBadUpdatesLoseTheTrackOnceThenStartAfresh) {
  TrackStatusMachine m = Tracking();
  for (int i = 0; i < 4; ++i) {
    EXPECT_FALSE(m.OnUpdate(kBad)) << i;
    EXPECT_TRUE(m.in_bad_streak());
    EXPECT_EQ(m.Decide(Concentrated()).status, TrackStatus::kTracking);
  }
  EXPECT_TRUE(m.OnUpdate(kBad));  // the 5th in a row
  m.Reset();                      // the filter relocalizes ...
  m.MarkLost();                   // ... because the track was lost
  EXPECT_EQ(m.Decide(Spread()).status, TrackStatus::kLost);
  EXPECT_EQ(m.status(), TrackStatus::kLost);
  EXPECT_FALSE(m.armed());
  // Reported once; then the belief decides again.
  EXPECT_EQ(m.Decide(Spread()).status, TrackStatus::kConverging);
}

TEST(TrackStatusTest, AGoodUpdateEndsTheStreak) {
  TrackStatusMachine m = Tracking();
  for (int round = 0; round < 3; ++round) {
    for (int i = 0; i < 4; ++i) EXPECT_FALSE(m.OnUpdate(kBad));
    EXPECT_FALSE(m.OnUpdate(kGood));
    m.Decide(Concentrated());
  }
  EXPECT_EQ(m.status(), TrackStatus::kTracking);
}

TEST(TrackStatusTest, AJumpAfterBadUpdatesIsReportedLost) {
  TrackStatusMachine m = Tracking();
  EXPECT_FALSE(m.OnUpdate(kBad));
  const TrackStatusMachine::Decision d = m.Decide(Concentrated(4.0));  // 3 m away
  EXPECT_TRUE(d.jumped);
  EXPECT_EQ(d.status, TrackStatus::kLost);
  // The same move without a bad update is ordinary tracking.
  TrackStatusMachine n = Tracking();
  n.OnUpdate(kGood);
  EXPECT_FALSE(n.Decide(Concentrated(4.0)).jumped);
}

TEST(TrackStatusTest, APoorFitDowngradesTheReportButKeepsTheRuleArmed) {
  TrackStatusMachine m = Tracking();
  EXPECT_EQ(m.ReportFit(0.1, 0.3), TrackStatus::kTracking);
  EXPECT_EQ(m.ReportFit(0.5, 0.3), TrackStatus::kConverging);
  EXPECT_EQ(m.status(), TrackStatus::kConverging);
  EXPECT_TRUE(m.armed());
  EXPECT_EQ(m.ReportFit(0.5, 0.0), TrackStatus::kConverging);  // 0 disables, never upgrades
  // A kidnap under a poor fit is still caught.
  for (int i = 0; i < 4; ++i) {
    EXPECT_FALSE(m.OnUpdate(kBad));
    m.Decide(Concentrated());
    m.ReportFit(0.5, 0.3);
  }
  EXPECT_TRUE(m.OnUpdate(kBad));
}

TEST(TrackStatusTest, ResetForgetsTheStreakAndThePose) {
  TrackStatusMachine m = Tracking();
  m.OnUpdate(kBad);
  m.Reset();
  EXPECT_FALSE(m.in_bad_streak());
  EXPECT_EQ(m.status(), TrackStatus::kConverging);
  EXPECT_FALSE(m.Decide(Concentrated(9.0)).jumped);
}

TEST(TrackStatusTest, Names) {
  EXPECT_STREQ(TrackStatusName(TrackStatus::kConverging), "converging");
  EXPECT_STREQ(TrackStatusName(TrackStatus::kAmbiguous), "ambiguous");
  EXPECT_STREQ(TrackStatusName(TrackStatus::kTracking), "tracking");
  EXPECT_STREQ(TrackStatusName(TrackStatus::kLost), "lost");
}

}  // namespace
}  // namespace floc::core
