// The windowed histogram filter against the dense one: same frames, same
// estimates; and a kidnapped camera still relocalizes. Map frame = world
// frame; metres, radians CCW from +x.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <random>

#include "core/filter.h"
#include "core/likelihood.h"
#include "core/parallel.h"
#include "core/testing/matchers.h"
#include "core/testing/test_maps.h"

namespace floc::core {
namespace {

using ::floc::core::testing::IsOk;
using ::floc::core::testing::PoseNear;

class FilterWindowTest : public ::testing::Test {
 protected:
  void SetUp() override {
    map_ = std::make_unique<Floorplan>(testing::MakeRandomBoxes(30.0, 0.05, 45, 7));
    table_ = std::make_unique<RayTable>(*RayTable::Build(*map_, {}, &pool_));
  }

  // The free pose nearest (x, y) on a 0.1 m grid with 0.7 m clearance.
  Pose2 ClearPoseNear(double x, double y, double yaw) const {
    for (double r = 0; r < 10; r += 0.1) {
      for (double a = 0; a < 2 * kPi; a += 0.1) {
        const Eigen::Vector2d p{x + r * std::cos(a), y + r * std::sin(a)};
        bool clear = true;
        for (int k = 0; k < 16 && clear; ++k) clear = CastRay(*map_, p, k * kPi / 8, 1.0) > 0.7;
        if (clear) return {p.x(), p.y(), yaw};
      }
    }
    return {x, y, yaw};
  }

  // A walk through free space: 0.15 m steps, turning away from walls.
  std::vector<Pose2> Walk(Pose2 p, int steps, uint32_t seed) const {
    p = ClearPoseNear(p.x, p.y, p.yaw);
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> turn(-0.25, 0.25);
    std::vector<Pose2> out{p};
    for (int i = 1; i < steps; ++i) {
      for (int tries = 0; tries < 50; ++tries) {
        if (CastRay(*map_, p.translation(), p.yaw, 2.0) > 0.6) break;
        p.yaw = WrapAngle(p.yaw + 0.6);
      }
      p.yaw = WrapAngle(p.yaw + turn(rng));
      p = p * Pose2{0.15, 0.0, 0.0};
      out.push_back(p);
    }
    return out;
  }

  // 40 rays over 100 degrees with 5 cm noise and a few short outliers.
  Rays Observe(const Pose2& p, std::mt19937* rng) const {
    std::normal_distribution<double> noise(0.0, 0.05);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    Rays r;
    r.bearings = EquiangularBearings(40, 100.0 * kPi / 180.0 / 39);
    for (double b : r.bearings) {
      double d = CastRay(*map_, p.translation(), p.yaw + b, 10.0) + noise(*rng);
      if (u(*rng) < 0.05) d *= 0.5;  // furniture in front of the wall
      r.ranges.push_back(std::max(0.05, d));
    }
    return r;
  }

  void ExpectWindowedMatchesDense(const LikelihoodOptions& lik);
  // A filter on blocks (OnBlocks) and a dense one over the same 100 frames
  // from a uniform start: the blocks hand over to a window, and from then on
  // the two agree.
  void ExpectBlocksHandOverToTheDenseBelief(const LikelihoodOptions& lik);
  // The frames a dense filter and 'f' (tracking at the walk's end) take to
  // relocalize after the same kidnap: a walk from (6.1, 5.3), then a teleport
  // to a walk of 'there_frames' from (23.2, 22.4). -1: never.
  std::pair<int, int> KidnapFrames(HistogramFilter* f, int there_frames = 41);

  ThreadPool pool_{1};
  std::unique_ptr<Floorplan> map_;
  std::unique_ptr<RayTable> table_;
};

FilterOptions Dense() {
  FilterOptions o;
  o.window.enabled = false;
  return o;
}

// Runs a windowed and a dense filter over the same 120 noisy frames with
// 'lik' and compares their estimates frame by frame.
void FilterWindowTest::ExpectWindowedMatchesDense(const LikelihoodOptions& lik) {
  auto windowed = HistogramFilter::Create(*table_, {}, &pool_);
  auto dense = HistogramFilter::Create(*table_, Dense(), &pool_);
  ASSERT_THAT(windowed, IsOk());
  ASSERT_THAT(dense, IsOk());
  const std::vector<Pose2> walk = Walk({6.1, 5.3, 0.3}, 120, 3);
  std::mt19937 rng(11);
  int windowed_frames = 0, tracking = 0;
  for (size_t i = 0; i < walk.size(); ++i) {
    if (i > 0) {
      const Pose2 odom = walk[i - 1].Inverse() * walk[i];
      ASSERT_THAT((*windowed)->Predict(odom), IsOk());
      ASSERT_THAT((*dense)->Predict(odom), IsOk());
    }
    const Rays rays = Observe(walk[i], &rng);
    ASSERT_THAT((*windowed)->UpdateWithRays(rays, lik), IsOk());
    ASSERT_THAT((*dense)->UpdateWithRays(rays, lik), IsOk());
    const PoseEstimate w = (*windowed)->Estimate();
    const PoseEstimate d = (*dense)->Estimate();
    ASSERT_THAT(w.pose, PoseNear(d.pose, 0.02, 0.01)) << "frame " << i;
    ASSERT_EQ(w.status, d.status) << "frame " << i;
    ASSERT_NEAR(w.horizontal_radius_68_m, d.horizontal_radius_68_m, 0.02) << "frame " << i;
    ASSERT_NEAR(w.heading_accuracy_68_rad, d.heading_accuracy_68_rad, 0.01) << "frame " << i;
    ASSERT_EQ(w.modes.size(), d.modes.size()) << "frame " << i;
    ASSERT_NEAR(w.modes.front().mass, d.modes.front().mass, 0.01) << "frame " << i;
    for (int a = 0; a < 2; ++a) {
      for (int b = 0; b < 2; ++b) {
        ASSERT_NEAR(w.covariance(a, b), d.covariance(a, b),
                    1e-3 + 0.05 * std::abs(d.covariance(a, b)))
            << "frame " << i;
      }
    }
    windowed_frames += (*windowed)->windowed();
    tracking += d.status == TrackStatus::kTracking;
  }
  // The comparison means something only if the window was used.
  EXPECT_GT(tracking, 60);
  EXPECT_GT(windowed_frames, 60);
  EXPECT_GT((*windowed)->reexaminations(), 5);
  EXPECT_LT((*windowed)->memory_bytes(), (*dense)->memory_bytes() / 4);
  // The whole belief, background included, still sums to 1.
  double sum = 0;
  for (float p : (*windowed)->DenseBelief()) sum += p;
  EXPECT_NEAR(sum, 1.0, 1e-4);
}

TEST_F(FilterWindowTest, WindowedAndDenseFiltersAgreeOverASequence) {
  ExpectWindowedMatchesDense({});  // the default, bounded asymmetric cost
}

// Plain L1 is unbounded: the dense filter goes through a volume, the window
// matches relative to its own best (RGB sessions use L1).
TEST_F(FilterWindowTest, WindowedAndDenseFiltersAgreeWithAnUnboundedCost) {
  LikelihoodOptions l1;
  l1.cost = RobustCost::kL1;
  ExpectWindowedMatchesDense(l1);
}

// RGB sessions' likelihood: L1 at 1.5 / m (the shipped model's calibration)
// is soft, so every place keeps a few times the floor's mass, which in all
// is far more than dropped_mass. The background multiple sheds those tails,
// so the window forms, and still agrees with the dense filter.
TEST_F(FilterWindowTest, WindowedAndDenseFiltersAgreeWithASoftLikelihood) {
  LikelihoodOptions soft;
  soft.cost = RobustCost::kL1;
  soft.scale = 1.5;
  ExpectWindowedMatchesDense(soft);
}

// Frames until a filter that was tracking at walk's end reports the loss and
// tracks the new place within 0.3 m (-1: never within 40 frames).
int FramesToRelocalize(HistogramFilter* f, const std::vector<Pose2>& walk,
                       const std::vector<Pose2>& there, std::mt19937* rng,
                       const std::function<Rays(const Pose2&, std::mt19937*)>& observe) {
  for (size_t i = 0; i < walk.size(); ++i) {
    if (i > 0) {
      EXPECT_THAT(f->Predict(walk[i - 1].Inverse() * walk[i]), IsOk());
    }
    EXPECT_THAT(f->UpdateWithRays(observe(walk[i], rng), {}), IsOk());
    (void)f->Estimate();
  }
  EXPECT_EQ(f->Estimate().status, TrackStatus::kTracking);
  bool lost = false;
  for (size_t k = 1; k < there.size(); ++k) {
    EXPECT_THAT(f->Predict(there[k - 1].Inverse() * there[k]), IsOk());
    EXPECT_THAT(f->UpdateWithRays(observe(there[k], rng), {}), IsOk());
    const PoseEstimate e = f->Estimate();
    lost |= e.status == TrackStatus::kLost || e.relocalized;
    if (lost && e.status == TrackStatus::kTracking &&
        (e.pose.translation() - there[k].translation()).norm() < 0.3) {
      return static_cast<int>(k);
    }
  }
  return -1;
}

std::pair<int, int> FilterWindowTest::KidnapFrames(HistogramFilter* f, int there_frames) {
  // Teleport across the map while the odometry reports the new walk's steps.
  const std::vector<Pose2> walk = Walk({6.1, 5.3, 0.3}, 60, 5);
  const std::vector<Pose2> there = Walk({23.2, 22.4, -2.0}, there_frames, 9);
  auto observe = [&](const Pose2& p, std::mt19937* rng) { return Observe(p, rng); };
  auto dense = HistogramFilter::Create(*table_, Dense(), &pool_);
  EXPECT_THAT(dense, IsOk());
  if (!dense.ok()) return {-1, -1};
  std::mt19937 rng_a(13), rng_b(13);
  const int dense_frames = FramesToRelocalize(dense->get(), walk, there, &rng_a, observe);
  return {dense_frames, FramesToRelocalize(f, walk, there, &rng_b, observe)};
}

TEST_F(FilterWindowTest, KidnappedWindowedFilterRelocalizesWithin30Frames) {
  auto windowed = HistogramFilter::Create(*table_, {}, &pool_);
  ASSERT_THAT(windowed, IsOk());
  const auto [dense_frames, windowed_frames] = KidnapFrames(windowed->get());
  EXPECT_GT(dense_frames, 0);
  EXPECT_GT(windowed_frames, 0) << "dense took " << dense_frames;
  EXPECT_LE(windowed_frames, 30) << "dense took " << dense_frames;
  // At worst one re-examination period later than without a window.
  EXPECT_LE(windowed_frames, dense_frames + FilterOptions{}.window.reexamine_every);
  EXPECT_GT((*windowed)->reexaminations(), 0);
}

// A capped re-examination (a big map's bounded per-frame cost) widens the
// row stride; a kidnap is still found, at worst one (longer) period later.
TEST_F(FilterWindowTest, ACappedReexaminationWidensTheStrideAndStillFindsAKidnap) {
  const int64_t cells = int64_t{table_->width()} * table_->height();
  auto standard = HistogramFilter::Create(*table_, {}, &pool_);
  ASSERT_THAT(standard, IsOk());
  FilterOptions capped;
  capped.window.reexamine_max_cells = 1024;
  const int64_t expected = std::max<int64_t>(16, (cells + 1023) / 1024);
  ASSERT_GT(expected, 16) << "the test table is too small to widen the stride";
  auto wide = HistogramFilter::Create(*table_, capped, &pool_);
  ASSERT_THAT(wide, IsOk());
  EXPECT_EQ((*wide)->reexamine_stride(), std::min<int64_t>(expected, table_->height()));
  if (cells <= 65536) {
    EXPECT_EQ((*standard)->reexamine_stride(), 16);
  }

  const auto [dense_frames, wide_frames] = KidnapFrames(wide->get(), 81);
  ASSERT_GT(dense_frames, 0);
  EXPECT_GT(wide_frames, 0) << "dense took " << dense_frames;
  EXPECT_LE(wide_frames, dense_frames + (*wide)->reexamine_stride());
}

TEST_F(FilterWindowTest, APoseHintStartsWindowed) {
  auto f = HistogramFilter::Create(*table_, {}, &pool_);
  ASSERT_THAT(f, IsOk());
  EXPECT_FALSE((*f)->windowed());
  (*f)->ResetToPose({6.1, 5.3, 0.3}, 0.5, 0.2);
  EXPECT_TRUE((*f)->windowed());
  double sum = 0;
  for (float p : (*f)->DenseBelief()) sum += p;
  EXPECT_NEAR(sum, 1.0, 1e-4);
  const PoseEstimate e = (*f)->Estimate();
  EXPECT_THAT(e.pose, PoseNear(Pose2{6.1, 5.3, 0.3}, 0.1, 0.05));
  // Turning windowing off keeps the dense behaviour.
  auto d = HistogramFilter::Create(*table_, Dense(), &pool_);
  ASSERT_THAT(d, IsOk());
  (*d)->ResetToPose({6.1, 5.3, 0.3}, 0.5, 0.2);
  EXPECT_FALSE((*d)->windowed());
  EXPECT_THAT((*d)->Estimate().pose, PoseNear(e.pose, 1e-3, 1e-3));
}

TEST_F(FilterWindowTest, RejectsBadWindowOptions) {
  FilterOptions o;
  o.window.max_area_fraction = 0;
  EXPECT_FALSE(HistogramFilter::Create(*table_, o).ok());
  o = {};
  o.window.reexamine_every = 0;
  EXPECT_FALSE(HistogramFilter::Create(*table_, o).ok());
  o = {};
  o.window.escape_mass = 1;
  EXPECT_FALSE(HistogramFilter::Create(*table_, o).ok());
  o = {};
  o.window.dropped_mass = 0.5;
  EXPECT_FALSE(HistogramFilter::Create(*table_, o).ok());
  o = {};
  o.window.background_multiple = 0.5;
  EXPECT_FALSE(HistogramFilter::Create(*table_, o).ok());
  o.window.background_multiple = 0;
  EXPECT_TRUE(HistogramFilter::Create(*table_, o).ok());
  o = {};
  o.window.reexamine_max_cells = 100;
  EXPECT_FALSE(HistogramFilter::Create(*table_, o).ok());
  o = {};
  o.window.max_belief_bytes = 1000;
  EXPECT_FALSE(HistogramFilter::Create(*table_, o).ok());
}

// The box-restricted update and the read-only summary against the volume.
TEST_F(FilterWindowTest, BoxMatchingAndSummaryAgreeWithTheVolume) {
  std::mt19937 rng(17);
  const Rays rays = Observe({8.0, 9.0, 1.0}, &rng);
  LikelihoodVolume vol;
  ASSERT_THAT(ComputeLikelihood(*table_, rays, {}, &vol, &pool_), IsOk());
  const CellBox box{37, 52, 61, 40};
  const int64_t n = table_->num_cells(), bn = box.cells();
  std::vector<float> belief(static_cast<size_t>(bn) * table_->num_headings(), 1.0f);
  auto stats = MultiplyByLikelihood(*table_, rays, {}, box, belief.data(), &pool_);
  ASSERT_THAT(stats, IsOk());
  double inside_max = -1e30, outside_sum = 0;
  for (int o = 0; o < table_->num_headings(); ++o) {
    for (int64_t c = 0; c < n; ++c) {
      const float l = vol.log_likelihood[o * n + c];
      const int x = static_cast<int>(c % table_->width()),
                y = static_cast<int>(c / table_->width());
      if (box.Contains(x, y)) {
        const float b = belief[o * bn + (y - box.y0) * box.width + (x - box.x0)];
        // Relative: exp() must be exact to float precision, not to a power of two.
        const double expected = std::isfinite(l) ? std::exp(l - stats->log_bound) : 0.0;
        ASSERT_NEAR(b, expected, 1e-4 * expected + 1e-30)
            << "o " << o << " x " << x << " y " << y << " l " << l;
        if (std::isfinite(l)) inside_max = std::max<double>(inside_max, l);
      } else if (std::isfinite(l)) {
        outside_sum += std::exp(l - stats->log_bound);
      }
    }
  }
  EXPECT_NEAR(stats->max_log_likelihood, inside_max, 1e-4);
  auto summary = SummarizeLikelihood(*table_, rays, {}, table_->grid(), box, &pool_);
  ASSERT_THAT(summary, IsOk());
  EXPECT_NEAR(summary->max_log_likelihood, vol.max_log_likelihood, 1e-4);
  EXPECT_NEAR(summary->outside_sum, outside_sum, 1e-3 * outside_sum);
  EXPECT_FALSE(MultiplyByLikelihood(*table_, rays, {}, CellBox{-1, 0, 5, 5}, belief.data()).ok());

  // The volume update: from a uniform belief, ratios follow exp(log L).
  auto f = HistogramFilter::Create(*table_, Dense(), &pool_);
  ASSERT_THAT(f, IsOk());
  ASSERT_THAT((*f)->Update(vol), IsOk());
  const std::vector<float> post = (*f)->DenseBelief();
  const int64_t a = vol.argmax;
  for (int64_t c = a - 3; c <= a + 3; ++c) {
    if (!std::isfinite(vol.log_likelihood[c]) || c == a) continue;
    EXPECT_NEAR(post[c] / post[a], std::exp(vol.log_likelihood[c] - vol.log_likelihood[a]),
                1e-3 * std::exp(vol.log_likelihood[c] - vol.log_likelihood[a]));
  }
}

// A belief budget that puts the 30 m map (300 x 300 cells, 13 MB dense) on
// 3 x 3 blocks (1.44 MB) for whole-map searches, as 48 MiB does a 200 m floor.
FilterOptions OnBlocks() {
  FilterOptions o;
  o.window.max_belief_bytes = 2 << 20;
  return o;
}

TEST_F(FilterWindowTest, PooledMatchingScoresEachBlockByItsBestCell) {
  std::mt19937 rng(19);
  const Rays rays = Observe({8.0, 9.0, 1.0}, &rng);
  LikelihoodVolume vol;
  ASSERT_THAT(ComputeLikelihood(*table_, rays, {}, &vol, &pool_), IsOk());
  const int f = 4, w = table_->width(), h = table_->height(), num_o = table_->num_headings();
  const int bw = (w + f - 1) / f, bh = (h + f - 1) / f;  // 75 x 75: the last blocks are whole
  const int64_t n = table_->num_cells(), bn = int64_t{bw} * bh;
  std::vector<float> belief(static_cast<size_t>(bn) * num_o, 0.5f);
  auto stats = MultiplyByPooledLikelihood(*table_, f, rays, {}, belief.data(), &pool_);
  ASSERT_THAT(stats, IsOk());
  int empty_blocks = 0;
  for (int o = 0; o < num_o; ++o) {
    for (int by = 0; by < bh; ++by) {
      for (int bx = 0; bx < bw; ++bx) {
        double best = 0;
        for (int y = by * f; y < std::min(h, by * f + f); ++y) {
          for (int x = bx * f; x < std::min(w, bx * f + f); ++x) {
            const float l = vol.log_likelihood[o * n + int64_t{y} * w + x];
            if (std::isfinite(l)) best = std::max(best, std::exp(l - stats->log_bound));
          }
        }
        empty_blocks += best == 0;
        const float got = belief[o * bn + int64_t{by} * bw + bx];
        ASSERT_NEAR(got, 0.5 * best, 1e-4 * best + 1e-30)
            << "o " << o << " block " << bx << "," << by;
      }
    }
  }
  EXPECT_GT(empty_blocks, 0);  // walls and outside: blocks without a free cell stay 0
  EXPECT_NEAR(stats->max_log_likelihood, vol.max_log_likelihood, 1e-4);
  EXPECT_NEAR(stats->mass_before, 0.5 * bn * num_o, 1e-3 * bn);
  EXPECT_FALSE(MultiplyByPooledLikelihood(*table_, 0, rays, {}, belief.data()).ok());
  // Rays that kF3Loc matching refuses leave the belief as it was.
  LikelihoodOptions f3loc;
  f3loc.mode = MatchMode::kF3Loc;
  const std::vector<float> before = belief;
  EXPECT_FALSE(MultiplyByPooledLikelihood(*table_, f, rays, f3loc, belief.data()).ok());
  EXPECT_EQ(belief, before);
}

void FilterWindowTest::ExpectBlocksHandOverToTheDenseBelief(const LikelihoodOptions& lik) {
  auto blocks = HistogramFilter::Create(*table_, OnBlocks(), &pool_);
  auto dense = HistogramFilter::Create(*table_, Dense(), &pool_);
  ASSERT_THAT(blocks, IsOk());
  ASSERT_THAT(dense, IsOk());
  HistogramFilter& b = **blocks;
  EXPECT_EQ(b.block_factor(), 3);
  EXPECT_TRUE(b.blocks());
  EXPECT_FALSE(b.windowed());
  EXPECT_LE(b.memory_bytes(), size_t{2} << 20);
  EXPECT_GT((*dense)->memory_bytes(), size_t{12} << 20);
  double sum = 0;
  for (float p : b.DenseBelief()) sum += p;
  EXPECT_NEAR(sum, 1.0, 1e-4);

  const std::vector<Pose2> walk = Walk({6.1, 5.3, 0.3}, 100, 3);
  std::mt19937 rng(11);
  int handover = -1, dense_tracking = -1;
  size_t peak = 0;
  for (size_t i = 0; i < walk.size(); ++i) {
    if (i > 0) {
      const Pose2 odom = walk[i - 1].Inverse() * walk[i];
      ASSERT_THAT(b.Predict(odom), IsOk());
      ASSERT_THAT((*dense)->Predict(odom), IsOk());
    }
    const Rays rays = Observe(walk[i], &rng);
    ASSERT_THAT(b.UpdateWithRays(rays, lik), IsOk());
    ASSERT_THAT((*dense)->UpdateWithRays(rays, lik), IsOk());
    const PoseEstimate eb = b.Estimate();
    const PoseEstimate ed = (*dense)->Estimate();
    peak = std::max(peak, b.memory_bytes());
    if (handover < 0 && !b.blocks()) {
      handover = static_cast<int>(i);
      // The hand-over kept the true pose in the window.
      const CellBox wb = b.window();
      const int cx = static_cast<int>(walk[i].x / table_->cell_size());
      const int cy = static_cast<int>(walk[i].y / table_->cell_size());
      EXPECT_TRUE(wb.Contains(cx, cy)) << "frame " << i;
      EXPECT_TRUE(b.windowed());
    }
    if (dense_tracking < 0 && ed.status == TrackStatus::kTracking) {
      dense_tracking = static_cast<int>(i);
    }
    if (i >= 10) {
      EXPECT_LT((eb.pose.translation() - walk[i].translation()).norm(), 0.5) << "frame " << i;
    }
    if (i >= 50) {
      // Long after the hand-over, the same belief as the dense filter's.
      ASSERT_THAT(eb.pose, PoseNear(ed.pose, 0.02, 0.01)) << "frame " << i;
      ASSERT_EQ(eb.status, ed.status) << "frame " << i;
      ASSERT_NEAR(eb.horizontal_radius_68_m, ed.horizontal_radius_68_m, 0.02) << "frame " << i;
    }
  }
  ASSERT_GE(dense_tracking, 0);
  EXPECT_GE(handover, 0) << "never left the blocks";
  EXPECT_LT(handover, 30);
  // Blocks, then a window: never the 13 MB dense belief (the hand-over holds
  // the blocks and the new window for a moment).
  EXPECT_LE(peak, size_t{4} << 20);
}

TEST_F(FilterWindowTest, ALargeMapIsSearchedOnBlocksAndHandedToAWindow) {
  ExpectBlocksHandOverToTheDenseBelief({});
}

// A soft calibrated likelihood (a learned model's 1.5/m): the blocks still
// hand over to a window within 30 frames.
TEST_F(FilterWindowTest, BlocksHandOverWithASoftLikelihood) {
  LikelihoodOptions soft;
  soft.cost = RobustCost::kL1;
  soft.scale = 1.5;
  ExpectBlocksHandOverToTheDenseBelief(soft);
}

// Plain L1 is unbounded: the blocks are matched relative to the map's best.
TEST_F(FilterWindowTest, BlocksWorkWithAnUnboundedCost) {
  LikelihoodOptions l1;
  l1.cost = RobustCost::kL1;
  ExpectBlocksHandOverToTheDenseBelief(l1);
}

TEST_F(FilterWindowTest, OnBlocksAPoseHintStartsWindowedAndAVagueOneOnBlocks) {
  auto f = HistogramFilter::Create(*table_, OnBlocks(), &pool_);
  ASSERT_THAT(f, IsOk());
  (*f)->ResetToPose({6.1, 5.3, 0.3}, 0.5, 0.2);
  EXPECT_TRUE((*f)->windowed());
  EXPECT_THAT((*f)->Estimate().pose, PoseNear(Pose2{6.1, 5.3, 0.3}, 0.1, 0.05));
  (*f)->ResetToPose({15.0, 15.0, 0.3}, 20.0, 0.2);  // the whole map
  EXPECT_TRUE((*f)->blocks());
  double sum = 0;
  for (float p : (*f)->DenseBelief()) sum += p;
  EXPECT_NEAR(sum, 1.0, 1e-4);
  const std::vector<float> maxima = (*f)->CellMaxima();
  EXPECT_EQ(maxima.size(), static_cast<size_t>(table_->num_cells()));
  (*f)->ResetUniform();
  EXPECT_TRUE((*f)->blocks());
  // Without the budget (or without windows) the map is small enough: dense.
  FilterOptions unlimited;
  unlimited.window.max_belief_bytes = 0;
  EXPECT_EQ((*HistogramFilter::Create(*table_, unlimited))->block_factor(), 1);
  EXPECT_EQ((*HistogramFilter::Create(*table_, {}))->block_factor(), 1);
  FilterOptions dense = Dense();
  dense.window.max_belief_bytes = 2 << 20;
  EXPECT_EQ((*HistogramFilter::Create(*table_, dense))->block_factor(), 1);
}

TEST_F(FilterWindowTest, AKidnappedFilterOnBlocksRelocalizesWithin30Frames) {
  auto blocks = HistogramFilter::Create(*table_, OnBlocks(), &pool_);
  ASSERT_THAT(blocks, IsOk());
  const auto [dense_frames, block_frames] = KidnapFrames(blocks->get());
  EXPECT_GT(dense_frames, 0);
  EXPECT_GT(block_frames, 0) << "dense took " << dense_frames;
  EXPECT_LE(block_frames, 30) << "dense took " << dense_frames;
}

}  // namespace
}  // namespace floc::core
