// The plane sweep against brute force: world points of the reference's
// (column, depth) cells projected into each source camera, and the variance
// cost recomputed view by view.
#include "core/plane_sweep.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "core/testing/matchers.h"

namespace floc::core {
namespace {

using ::floc::core::testing::StatusIs;

// Camera coordinates (x right, z forward) of a world point seen from 'pose'.
std::pair<double, double> InCamera(const Pose2& pose, const Eigen::Vector2d& p) {
  const Eigen::Vector2d b = pose.Inverse().Apply(p);
  return {-b.y(), b.x()};
}

std::vector<double> Depths() {
  std::vector<double> d;
  for (int i = 0; i < 32; ++i) d.push_back(0.3 * std::pow(1.12, i));
  return d;
}

TEST(PlaneSweepTest, CoordinatesLandWhereTheWorldPointProjects) {
  const double fx = 200, cx = 161;
  const int width = 320, W = 160;
  const std::vector<float> xn = ColumnXn(fx, cx, width, W);
  const std::vector<double> depths = Depths();
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  int checked = 0;
  for (int trial = 0; trial < 20; ++trial) {
    const Pose2 ref{3 * u(rng), 3 * u(rng), 3 * u(rng)};
    const Pose2 src{ref.x + 0.6 * u(rng), ref.y + 0.6 * u(rng), ref.yaw + 0.4 * u(rng)};
    std::vector<float> pos, valid;
    SweepCoordinates(xn, RelativePose(ref, src), depths, &pos, &valid);
    for (size_t di = 0; di < depths.size(); ++di) {
      for (int k = 0; k < W; k += 7) {
        const double d = depths[di];
        // Reference camera point (x = d x_n, z = d) -> body (z, -x) -> world.
        const Eigen::Vector2d world = ref.Apply({d, -d * xn[k]});
        const auto [x, z] = InCamera(src, world);
        const double col = z > 0 ? (fx * x / z + cx) * W / width - 0.5 : -1;
        const bool expect = z > 0.01 && col >= 0 && col <= W - 1;
        const size_t at = di * W + k;
        // Cells within a hair of the border may go either way in float.
        if (std::abs(col) < 1e-3 || std::abs(col - (W - 1)) < 1e-3) continue;
        ASSERT_EQ(valid[at] == 1.0f, expect) << "trial " << trial << " d " << d << " k " << k;
        if (expect) {
          EXPECT_NEAR(pos[at], col, 2e-3);
          ++checked;
        }
      }
    }
  }
  EXPECT_GT(checked, 1000);
}

TEST(PlaneSweepTest, CostIsTheVarianceOverTheViewsThatSeeTheCell) {
  const int C = 3, W = 40;
  const std::vector<float> xn = ColumnXn(60, 40, 80, W);
  const std::vector<double> depths = Depths();
  std::mt19937 rng(11);
  std::normal_distribution<float> n(0, 1);
  std::vector<float> ref(C * W);
  std::vector<std::vector<float>> src(3, std::vector<float>(C * W));
  for (float& v : ref) v = n(rng);
  for (auto& s : src)
    for (float& v : s) v = n(rng);
  const std::vector<Pose2> poses = {{-0.4, 0.1, 0.15}, {-0.25, -0.05, -0.1}, {-0.1, 0.02, 0.05}};
  std::vector<std::span<const float>> spans(src.begin(), src.end());
  std::vector<float> cost;
  ASSERT_TRUE(PlaneSweepCost(ref, spans, poses, C, xn, depths, &cost).ok());
  const size_t plane = depths.size() * W;
  ASSERT_EQ(cost.size(), (C + 1) * plane);
  int partial = 0;
  for (size_t di = 0; di < depths.size(); ++di) {
    for (int k = 0; k < W; ++k) {
      std::vector<std::vector<double>> views = {{}};
      for (int c = 0; c < C; ++c) views[0].push_back(ref[c * W + k]);
      for (int s = 0; s < 3; ++s) {
        std::vector<float> pos, valid;
        SweepCoordinates(xn, poses[s], depths, &pos, &valid);
        if (valid[di * W + k] == 0) continue;
        const double p = pos[di * W + k];
        const int lo = static_cast<int>(std::floor(p)), hi = std::min(lo + 1, W - 1);
        const double t = p - lo;
        std::vector<double> f;
        for (int c = 0; c < C; ++c)
          f.push_back(src[s][c * W + lo] * (1 - t) + src[s][c * W + hi] * t);
        views.push_back(f);
      }
      if (views.size() < 4) ++partial;
      for (int c = 0; c < C; ++c) {
        double mean = 0, sq = 0;
        for (const auto& v : views) mean += v[c], sq += v[c] * v[c];
        mean /= views.size();
        const double var = std::max(0.0, sq / views.size() - mean * mean);
        EXPECT_NEAR(cost[c * plane + di * W + k], var, 1e-4) << "c " << c << " d " << di;
      }
      EXPECT_FLOAT_EQ(cost[C * plane + di * W + k], (views.size() - 1) / 3.0f);
    }
  }
  EXPECT_GT(partial, 0);  // some cells fall outside some sources: the mask is exercised
}

TEST(PlaneSweepTest, RejectsInconsistentInputs) {
  const std::vector<float> xn = ColumnXn(60, 40, 80, 8);
  const std::vector<double> depths = Depths();
  std::vector<float> ref(2 * 8), src(2 * 8), bad(5);
  std::vector<float> cost;
  const std::vector<Pose2> pose = {{-0.1, 0, 0}};
  std::vector<std::span<const float>> ok = {src}, wrong = {bad};
  EXPECT_THAT(PlaneSweepCost(ref, wrong, pose, 2, xn, depths, &cost),
              StatusIs(absl::StatusCode::kInvalidArgument));
  EXPECT_THAT(PlaneSweepCost(ref, ok, {}, 2, xn, depths, &cost),
              StatusIs(absl::StatusCode::kInvalidArgument));
  const std::vector<Pose2> nan = {{std::nan(""), 0, 0}};
  EXPECT_THAT(PlaneSweepCost(ref, ok, nan, 2, xn, depths, &cost),
              StatusIs(absl::StatusCode::kInvalidArgument));
  EXPECT_TRUE(PlaneSweepCost(ref, ok, pose, 2, xn, depths, &cost).ok());
}

TEST(PlaneSweepTest, ResizeColumnsInterpolatesBetweenCentres) {
  std::vector<float> p(2 * 40);
  for (int d = 0; d < 2; ++d)
    for (int k = 0; k < 40; ++k) p[d * 40 + k] = static_cast<float>(k + 100 * d);
  const std::vector<float> r = ResizeColumns(p, 2, 40, 160);
  EXPECT_FLOAT_EQ(r[0], 0.0f);
  EXPECT_FLOAT_EQ(r[159], 39.0f);
  EXPECT_NEAR(r[81], (81 + 0.5) / 4 - 0.5, 1e-5);
  EXPECT_NEAR(r[160 + 81], 100 + (81 + 0.5) / 4 - 0.5, 1e-4);
}

}  // namespace
}  // namespace floc::core
