#include "core/likelihood.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>

#include "core/parallel.h"
#include "core/testing/matchers.h"
#include "core/testing/test_maps.h"

namespace floc::core {
namespace {

using ::floc::core::testing::IsOk;
using ::floc::core::testing::PoseNear;
using ::floc::core::testing::StatusIs;

class LikelihoodTest : public ::testing::Test {
 protected:
  void SetUp() override {
    map_ = std::make_unique<Floorplan>(testing::MakeMultiRoom(0.05));
    table_ = std::make_unique<RayTable>(*RayTable::Build(*map_, {}, &pool_));
  }
  // Exact rays from a continuous map-frame pose.
  Rays OracleRays(const Pose2& pose, const std::vector<double>& bearings) const {
    Rays r;
    r.bearings = bearings;
    for (double b : bearings)
      r.ranges.push_back(CastRay(*map_, pose.translation(), pose.yaw + b, 10.0));
    return r;
  }
  ThreadPool pool_{2};
  std::unique_ptr<Floorplan> map_;
  std::unique_ptr<RayTable> table_;
};

TEST_F(LikelihoodTest, F3LocModeMatchesIndependentBruteForce) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> range(0.2, 8.0);
  Rays rays;
  rays.bearings = EquiangularBearings(11, table_->heading_step());
  for (int k = 0; k < 11; ++k) rays.ranges.push_back(range(rng));
  LikelihoodOptions opt;
  opt.mode = MatchMode::kF3Loc;
  LikelihoodVolume vol;
  ASSERT_THAT(ComputeLikelihood(*table_, rays, opt, &vol, &pool_), IsOk());
  const int O = table_->num_headings();
  const int64_t n = table_->num_cells();
  double worst = 0;
  for (int cy = 0; cy < table_->height(); cy += 3) {
    for (int cx = 0; cx < table_->width(); cx += 3) {
      if (!table_->IsFreeCell(cx, cy)) continue;
      for (int i = 0; i < O; ++i) {
        // F3Loc: cost = sum_k |desdf[(i - 5 + k) mod O] - ray_k| on CCW rays.
        double cost = 0;
        for (int k = 0; k < 11; ++k) {
          cost += std::abs(table_->distance(cx, cy, ((i - 5 + k) % O + O) % O) - rays.ranges[k]);
        }
        const double expected = -cost / 40.0;
        const double got =
            vol.log_likelihood[static_cast<size_t>(i) * n + cy * table_->width() + cx];
        worst = std::max(worst, std::abs(got - expected));
      }
    }
  }
  EXPECT_LT(worst, 1e-4);
  // Non-free cells are impossible.
  EXPECT_EQ(vol.log_likelihood[0], -std::numeric_limits<float>::infinity());
}

TEST_F(LikelihoodTest, F3LocModeRejectsOffBinBearings) {
  Rays rays;
  rays.bearings = {0.01, 0.2};
  rays.ranges = {1, 1};
  LikelihoodOptions opt;
  opt.mode = MatchMode::kF3Loc;
  LikelihoodVolume vol;
  EXPECT_THAT(ComputeLikelihood(*table_, rays, opt, &vol),
              StatusIs(absl::StatusCode::kInvalidArgument));
}

TEST_F(LikelihoodTest, GeneralModeAgreesWithPoseLikelihoodAtCellCentres) {
  const Pose2 truth{3.3, 2.6, 0.7};
  const Rays rays = OracleRays(truth, EquiangularBearings(17, 0.1));  // off-bin bearings
  for (RobustCost cost : {RobustCost::kL1, RobustCost::kTruncatedL1, RobustCost::kAsymmetric,
                          RobustCost::kBeamMixture}) {
    LikelihoodOptions opt;
    opt.cost = cost;
    opt.heading_samples = 1;  // bin centres only, as PoseLogLikelihood evaluates
    LikelihoodVolume vol;
    ASSERT_THAT(ComputeLikelihood(*table_, rays, opt, &vol, &pool_), IsOk());
    const int64_t n = table_->num_cells();
    for (int cy = 5; cy < table_->height(); cy += 17) {
      for (int cx = 5; cx < table_->width(); cx += 13) {
        if (!table_->IsFreeCell(cx, cy)) continue;
        for (int o = 0; o < table_->num_headings(); o += 5) {
          const Eigen::Vector2d c = table_->CellCentre(cx, cy);
          const double expected =
              PoseLogLikelihood(*table_, rays, opt, {c.x(), c.y(), o * table_->heading_step()});
          const double got = vol.log_likelihood[o * n + cy * table_->width() + cx];
          // The beam model's lookup table is 1 cm wide.
          EXPECT_NEAR(got, expected, cost == RobustCost::kBeamMixture ? 0.02 * opt.scale : 1e-3)
              << static_cast<int>(cost);
        }
      }
    }
  }
}

TEST_F(LikelihoodTest, ExactRaysPeakAtTheTruePose) {
  const Pose2 truth{2.05, 6.55, 10 * table_->heading_step()};  // a cell centre and a bin
  for (MatchMode mode : {MatchMode::kF3Loc, MatchMode::kGeneral}) {
    LikelihoodOptions opt;
    opt.mode = mode;
    const Rays rays = OracleRays(truth, EquiangularBearings(11, table_->heading_step()));
    LikelihoodVolume vol;
    ASSERT_THAT(ComputeLikelihood(*table_, rays, opt, &vol, &pool_), IsOk());
    const int64_t n = table_->num_cells();
    const int o = static_cast<int>(vol.argmax / n);
    const int c = static_cast<int>(vol.argmax % n);
    const Eigen::Vector2d p = table_->CellCentre(c % table_->width(), c / table_->width());
    EXPECT_THAT((Pose2{p.x(), p.y(), o * table_->heading_step()}), PoseNear(truth, 0.01, 0.01));
  }
}

TEST_F(LikelihoodTest, HeadingSamplesScoreTheBestHeadingWithinEachBin) {
  const Rays rays = OracleRays({3.3, 2.6, 0.7}, EquiangularBearings(9, 0.12));
  LikelihoodOptions one;
  one.heading_samples = 1;
  LikelihoodOptions three;
  three.heading_samples = 3;
  LikelihoodVolume a, b;
  ASSERT_THAT(ComputeLikelihood(*table_, rays, one, &a, &pool_), IsOk());
  ASSERT_THAT(ComputeLikelihood(*table_, rays, three, &b, &pool_), IsOk());
  const int64_t n = table_->num_cells();
  const double step = table_->heading_step();
  int checked = 0;
  for (int64_t i = 0; i < static_cast<int64_t>(a.log_likelihood.size()); i += 997) {
    if (!std::isfinite(a.log_likelihood[i])) continue;
    // Odd sample counts include the bin centre, so the best can only be higher.
    EXPECT_GE(b.log_likelihood[i], a.log_likelihood[i] - 1e-4);
    const int o = static_cast<int>(i / n);
    const int c = static_cast<int>(i % n);
    const Eigen::Vector2d p = table_->CellCentre(c % table_->width(), c / table_->width());
    double best = -1e30;
    for (double off : {-1.0 / 3, 0.0, 1.0 / 3}) {
      best =
          std::max(best, PoseLogLikelihood(*table_, rays, one, {p.x(), p.y(), (o + off) * step}));
    }
    EXPECT_NEAR(b.log_likelihood[i], best, 1e-3);
    ++checked;
  }
  EXPECT_GT(checked, 100);
}

TEST_F(LikelihoodTest, RangeScaleSearchScoresTheBestScalingOfTheRays) {
  const Pose2 truth{3.3, 2.6, 0.7};
  Rays rays = OracleRays(truth, EquiangularBearings(9, 0.12));
  for (double& r : rays.ranges) r *= 1.2;  // a monocular network's scale error
  LikelihoodOptions off;
  off.cost = RobustCost::kL1;
  off.heading_samples = 1;
  LikelihoodOptions on = off;
  on.range_scale_samples = 5;
  on.range_scale_max = 1.2;
  const std::vector<double> scales = on.RangeScales();
  ASSERT_EQ(scales.size(), 5u);
  EXPECT_NEAR(scales.front(), 1 / 1.2, 1e-12);
  EXPECT_NEAR(scales[2], 1.0, 1e-12);
  EXPECT_NEAR(scales.back(), 1.2, 1e-12);
  // At the true pose the 1 / 1.2 scaling undoes the error exactly.
  EXPECT_LT(PoseLogLikelihood(*table_, rays, off, truth), -0.5);
  const RayCaster caster = *RayCaster::Create(*map_);
  EXPECT_NEAR(PoseLogLikelihood(caster, 10.0, rays, on, truth), 0.0, 1e-3);
  // The volume equals the best scaling of PoseLogLikelihood without search,
  // each scaling's cost divided by sqrt(s).
  LikelihoodVolume vol;
  ASSERT_THAT(ComputeLikelihood(*table_, rays, on, &vol, &pool_), IsOk());
  const int64_t n = table_->num_cells();
  int checked = 0;
  for (int64_t i = 0; i < static_cast<int64_t>(vol.log_likelihood.size()); i += 991) {
    if (!std::isfinite(vol.log_likelihood[i])) continue;
    const int o = static_cast<int>(i / n);
    const int c = static_cast<int>(i % n);
    const Eigen::Vector2d p = table_->CellCentre(c % table_->width(), c / table_->width());
    const Pose2 pose{p.x(), p.y(), o * table_->heading_step()};
    double best = -1e30;
    for (double s : scales) {
      Rays scaled = rays;
      for (double& r : scaled.ranges) r *= s;
      best = std::max(best, PoseLogLikelihood(*table_, scaled, off, pose) / std::sqrt(s));
    }
    EXPECT_NEAR(vol.log_likelihood[i], best, 2e-3 * std::max(1.0, std::abs(best)));
    EXPECT_NEAR(PoseLogLikelihood(*table_, rays, on, pose), best, 1e-6 * std::max(1.0, -best));
    ++checked;
  }
  EXPECT_GT(checked, 100);
  // The search is general matching with an arithmetic cost only.
  LikelihoodOptions bad = on;
  bad.cost = RobustCost::kBeamMixture;
  EXPECT_THAT(bad.Validate(), StatusIs(absl::StatusCode::kInvalidArgument));
  bad = on;
  bad.mode = MatchMode::kF3Loc;
  EXPECT_THAT(bad.Validate(), StatusIs(absl::StatusCode::kInvalidArgument));
  bad = on;
  bad.range_scale_max = 0.9;
  EXPECT_THAT(bad.Validate(), StatusIs(absl::StatusCode::kInvalidArgument));
  bad = on;
  bad.range_scale_samples = 10;
  EXPECT_THAT(bad.Validate(), StatusIs(absl::StatusCode::kInvalidArgument));
}

TEST_F(LikelihoodTest, AsymmetricCostForgivesShortRays) {
  const Pose2 truth{2.05, 6.55, 0.0};
  Rays rays = OracleRays(truth, EquiangularBearings(11, 0.15));
  Rays occluded = rays;
  occluded.ranges[3] *= 0.3;  // furniture in front of the wall
  occluded.ranges[4] *= 0.4;
  LikelihoodOptions l1;
  l1.cost = RobustCost::kL1;
  LikelihoodOptions asym;
  asym.cost = RobustCost::kAsymmetric;
  const double drop_l1 =
      PoseLogLikelihood(*table_, rays, l1, truth) - PoseLogLikelihood(*table_, occluded, l1, truth);
  const double drop_asym = PoseLogLikelihood(*table_, rays, asym, truth) -
                           PoseLogLikelihood(*table_, occluded, asym, truth);
  EXPECT_GT(drop_l1, 0);
  EXPECT_LT(drop_asym, 0.5 * drop_l1);
}

// A short-range sensor's rays with nothing within reach (Rays::no_return):
// a pose is charged only for a plan wall closer than the sensor's range, and
// the full-map kernel, the table scorer and the ray-cast scorer agree.
TEST_F(LikelihoodTest, NoReturnRaysChargeOnlyWallsCloserThanTheSensorsRange) {
  const Pose2 truth{3.3, 2.6, 0.7};
  Rays rays = OracleRays(truth, EquiangularBearings(17, 0.1));
  // A sensor that reaches the median wall: about half the rays see nothing.
  std::vector<double> sorted = rays.ranges;
  std::sort(sorted.begin(), sorted.end());
  const double sensor = sorted[8];
  int far = 0;
  for (double& r : rays.ranges) {
    rays.no_return.push_back(r >= sensor ? 1 : 0);
    far += r >= sensor;
    r = std::min(r, sensor);
  }
  ASSERT_GT(far, 3);
  ASSERT_LT(far, 17);
  for (RobustCost cost : {RobustCost::kL1, RobustCost::kTruncatedL1, RobustCost::kAsymmetric}) {
    LikelihoodOptions opt;
    opt.cost = cost;
    opt.heading_samples = 1;
    LikelihoodVolume vol;
    ASSERT_THAT(ComputeLikelihood(*table_, rays, opt, &vol, &pool_), IsOk());
    const int64_t n = table_->num_cells();
    int compared = 0;
    for (int cy = 5; cy < table_->height(); cy += 17) {
      for (int cx = 5; cx < table_->width(); cx += 13) {
        if (!table_->IsFreeCell(cx, cy)) continue;
        for (int o = 0; o < table_->num_headings(); o += 5) {
          const Eigen::Vector2d c = table_->CellCentre(cx, cy);
          const Pose2 pose{c.x(), c.y(), o * table_->heading_step()};
          // By hand: the rays that returned pay rho(e); the others pay only
          // for a predicted wall closer than the bound.
          double expected = 0;
          for (size_t k = 0; k < rays.size(); ++k) {
            const double e = rays.ranges[k] -
                             table_->Interpolate(pose.translation(), pose.yaw + rays.bearings[k]);
            double rho = cost == RobustCost::kL1 ? std::abs(e)
                         : cost == RobustCost::kTruncatedL1
                             ? std::min(std::abs(e), opt.truncation_m)
                             : std::min(std::max(e, -opt.short_ray_factor * e), opt.truncation_m);
            if (rays.is_no_return(k)) {
              rho = cost == RobustCost::kL1 ? std::max(e, 0.0)
                                            : std::min(std::max(e, 0.0), opt.truncation_m);
            }
            expected -= opt.scale * rho / rays.size();
          }
          EXPECT_NEAR(PoseLogLikelihood(*table_, rays, opt, pose), expected, 1e-3);
          EXPECT_NEAR(vol.log_likelihood[o * n + cy * table_->width() + cx], expected, 1e-3)
              << static_cast<int>(cost);
          ++compared;
        }
      }
    }
    EXPECT_GT(compared, 20);
  }
  // At the truth (exact casts) they cost nothing, as the walls there are
  // beyond the sensor's range; read as returns at its range they would cost.
  absl::StatusOr<RayCaster> caster = RayCaster::Create(*map_);
  ASSERT_TRUE(caster.ok());
  LikelihoodOptions l1;
  l1.cost = RobustCost::kL1;
  EXPECT_NEAR(PoseLogLikelihood(*caster, 10.0, rays, l1, truth), 0.0, 1e-6);
  Rays as_returns = rays;
  as_returns.no_return.clear();
  EXPECT_LT(PoseLogLikelihood(*caster, 10.0, as_returns, l1, truth), -0.1);
}

TEST_F(LikelihoodTest, RefinementRecoversSubCellPose) {
  const Pose2 truth{3.337, 2.618, 0.4321};
  const Rays rays = OracleRays(truth, EquiangularBearings(21, 0.08));
  const Pose2 start{3.35, 2.65, 0.3491};  // the nearest cell centre and bin
  const RayCaster caster = *RayCaster::Create(*map_);
  const Pose2 refined = RefinePose(caster, 10.0, rays, {}, start, {0.1, 0.0873, 5, 2});
  EXPECT_THAT(refined, PoseNear(truth, 0.03, 0.02));
  // On a pool: the very same pose (candidates scored apart, taken in order).
  const Pose2 pooled =
      RefinePose(caster, 10.0, {{&rays, Pose2{}}}, {}, start, {0.1, 0.0873, 5, 2}, &pool_);
  EXPECT_EQ(pooled.x, refined.x);
  EXPECT_EQ(pooled.y, refined.y);
  EXPECT_EQ(pooled.yaw, refined.yaw);
}

// The refinement's search written plainly: every level's 5 x 5 x 5 grid
// scored in full (no memo, no cut-off), the first best taken. RefinePose
// must choose exactly this pose.
Pose2 ReferenceRefine(const RayCaster& caster, const std::vector<RefineFrame>& frames,
                      const LikelihoodOptions& options, const Pose2& initial,
                      const RefineOptions& r) {
  const double dm = r.radius_m / r.steps / std::ldexp(1.0, r.levels - 1);
  const double da = r.radius_rad / r.steps / std::ldexp(1.0, r.levels - 1);
  auto score = [&](int i, int j, int k) {
    const Pose2 p{initial.x + i * dm, initial.y + j * dm, WrapAngle(initial.yaw + k * da)};
    double s = 0;
    for (const RefineFrame& f : frames) {
      s += PoseLogLikelihood(caster, 10.0, *f.rays, options, p * f.body_from_frame);
    }
    const double ex = p.x - initial.x, ey = p.y - initial.y, ea = WrapAngle(p.yaw - initial.yaw);
    s -= 0.5 * (ex * ex + ey * ey) / (r.prior_sigma_m * r.prior_sigma_m);
    return s - 0.5 * ea * ea / (r.prior_sigma_rad * r.prior_sigma_rad);
  };
  int bi = 0, bj = 0, bk = 0;
  double best = score(0, 0, 0);
  for (int level = 0; level < r.levels; ++level) {
    const int stride = 1 << (r.levels - 1 - level);
    const int ci = bi, cj = bj, ck = bk;
    for (int i = -r.steps; i <= r.steps; ++i) {
      for (int j = -r.steps; j <= r.steps; ++j) {
        for (int k = -r.steps; k <= r.steps; ++k) {
          const double s = score(ci + i * stride, cj + j * stride, ck + k * stride);
          if (s > best) {
            best = s;
            bi = ci + i * stride, bj = cj + j * stride, bk = ck + k * stride;
          }
        }
      }
    }
  }
  if (bi == 0 && bj == 0 && bk == 0) return initial;
  return {initial.x + bi * dm, initial.y + bj * dm, WrapAngle(initial.yaw + bk * da)};
}

TEST_F(LikelihoodTest, MultiFrameRefinementChoosesTheFullSearchsPose) {
  const RayCaster caster = *RayCaster::Create(*map_);
  std::mt19937 rng(17);
  std::normal_distribution<double> noise(0.0, 0.05);
  std::uniform_real_distribution<double> jitter(-0.12, 0.12);
  LikelihoodOptions l1;
  l1.cost = RobustCost::kL1;
  LikelihoodOptions beam;
  beam.cost = RobustCost::kBeamMixture;
  for (const LikelihoodOptions& options : {LikelihoodOptions{}, l1, beam}) {
    for (int trial = 0; trial < 8; ++trial) {
      // Four frames a step apart, with noisy and occluded rays, and a start
      // off the truth: most candidates are cut short, a few are not.
      const Pose2 truth{3.0 + 0.2 * trial, 2.5, 0.3 + 0.4 * trial};
      std::vector<Rays> rays;
      std::vector<RefineFrame> frames;
      const std::vector<Pose2> offsets = {{-0.6, 0.0, 0.1}, {-0.4, 0.05, 0.05}, {-0.2, 0, 0}, {}};
      for (const Pose2& o : offsets) {
        rays.push_back(OracleRays(truth * o, EquiangularBearings(11, 0.1)));
        for (double& d : rays.back().ranges) d = std::max(0.05, d + noise(rng));
        rays.back().ranges[trial + 2] *= 0.5;
      }
      for (size_t f = 0; f < offsets.size(); ++f) frames.push_back({&rays[f], offsets[f]});
      const Pose2 start{truth.x + jitter(rng), truth.y + jitter(rng), truth.yaw + jitter(rng)};
      const RefineOptions refine{0.1, 0.0873, 5, 2, 0.15, 0.1};
      const Pose2 want = ReferenceRefine(caster, frames, options, start, refine);
      for (ThreadPool* pool : {static_cast<ThreadPool*>(nullptr), &pool_}) {
        // The same lattice point (points are >= 2.7 mm or mrad apart; the
        // arithmetic may round differently where the compiler fuses it).
        EXPECT_THAT(RefinePose(caster, 10.0, frames, options, start, refine, pool),
                    PoseNear(want, 1e-9, 1e-9))
            << "trial " << trial;
      }
    }
  }
}

TEST_F(LikelihoodTest, RejectsBadInput) {
  LikelihoodVolume vol;
  Rays empty;
  EXPECT_THAT(ComputeLikelihood(*table_, empty, {}, &vol),
              StatusIs(absl::StatusCode::kInvalidArgument));
  Rays ok;
  ok.bearings = {0.0};
  ok.ranges = {1.0};
  LikelihoodOptions bad;
  bad.scale = -1;
  EXPECT_THAT(ComputeLikelihood(*table_, ok, bad, &vol),
              StatusIs(absl::StatusCode::kInvalidArgument));
  bad = {};
  bad.z_rand = 0;
  EXPECT_THAT(ComputeLikelihood(*table_, ok, bad, &vol),
              StatusIs(absl::StatusCode::kInvalidArgument));
}

TEST_F(LikelihoodTest, SameResultWithAndWithoutThreads) {
  const Rays rays = OracleRays({5.0, 2.0, 1.0}, EquiangularBearings(9, 0.12));
  LikelihoodVolume a, b;
  ASSERT_THAT(ComputeLikelihood(*table_, rays, {}, &a, nullptr), IsOk());
  ASSERT_THAT(ComputeLikelihood(*table_, rays, {}, &b, &pool_), IsOk());
  EXPECT_EQ(a.log_likelihood, b.log_likelihood);
  EXPECT_EQ(a.argmax, b.argmax);
}

// Two 4 x 3 m rooms side by side in 0.1 m outer walls. The plan also draws a
// thin partition (0.2 m, x in [4, 4.2)) between them that the building lacks.
Floorplan TwoRooms(bool partition) {
  return testing::MakeFloorplan(8.4, 3.2, 0.05, [partition](double x, double y) {
    return x < 0.1 || y < 0.1 || x > 8.3 || y > 3.1 || (partition && x >= 4.0 && x < 4.2) ||
           (x > 6.5 && x < 7.0 && y > 1.0 && y < 1.4);  // a pillar: no symmetry
  });
}

TEST(PassThroughLikelihoodTest, RaysMayPassOnePlanWallAtItsPenalty) {
  ThreadPool pool(2);
  const Floorplan building = TwoRooms(false), plan = TwoRooms(true);
  auto table = RayTable::Build(plan, {}, &pool);
  ASSERT_THAT(table, IsOk());
  // Rays cast in the building, from the left room across where the plan
  // draws the partition.
  const Pose2 truth{2.0, 1.6, 0.1};
  Rays rays;
  rays.bearings = EquiangularBearings(11, 0.15);
  for (double b : rays.bearings) {
    rays.ranges.push_back(CastRay(building, truth.translation(), truth.yaw + b, 10.0));
  }
  LikelihoodOptions opt;
  opt.cost = RobustCost::kTruncatedL1;
  opt.heading_samples = 1;
  opt.pass_through_penalty_m = 0.3;
  LikelihoodVolume vol;
  // The option needs the layer.
  EXPECT_THAT(ComputeLikelihood(*table, rays, opt, &vol, &pool),
              StatusIs(absl::StatusCode::kInvalidArgument));
  ASSERT_THAT(table->BuildPassThrough(plan, 0.3, "", &pool), IsOk());
  for (RobustCost cost : {RobustCost::kL1, RobustCost::kTruncatedL1, RobustCost::kAsymmetric}) {
    opt.cost = cost;
    ASSERT_THAT(ComputeLikelihood(*table, rays, opt, &vol, &pool), IsOk());
    auto rho = [&](double e) {
      return cost == RobustCost::kL1 ? std::abs(e)
             : cost == RobustCost::kTruncatedL1
                 ? std::min(std::abs(e), opt.truncation_m)
                 : std::min(std::max(e, -opt.short_ray_factor * e), opt.truncation_m);
    };
    const int64_t n = table->num_cells();
    int compared = 0;
    for (int cy = 3; cy < table->height(); cy += 7) {
      for (int cx = 3; cx < table->width(); cx += 9) {
        if (!table->IsFreeCell(cx, cy)) continue;
        for (int o = 0; o < table->num_headings(); o += 5) {
          const Eigen::Vector2d c = table->CellCentre(cx, cy);
          const double yaw = o * table->heading_step();
          // By hand: each ray pays the cheaper of the first plan wall and the
          // wall behind it plus the penalty.
          double expected = 0;
          for (size_t k = 0; k < rays.size(); ++k) {
            const double heading = yaw + rays.bearings[k];
            const double e = rays.ranges[k] - table->Interpolate(c, heading);
            const double e_pass = rays.ranges[k] - table->pass_through()->Interpolate(c, heading);
            expected -= opt.scale * std::min(rho(e), rho(e_pass) + 0.3) / rays.size();
          }
          EXPECT_NEAR(vol.log_likelihood[o * n + cy * table->width() + cx], expected, 1e-3)
              << static_cast<int>(cost);
          ++compared;
        }
      }
    }
    EXPECT_GT(compared, 20);
  }
  // At the truth the rays that crossed the missing partition cost the
  // penalty, not their full error: the pose explains the frame far better.
  opt.cost = RobustCost::kTruncatedL1;
  LikelihoodOptions first_wall = opt;
  first_wall.pass_through_penalty_m = 0;
  LikelihoodVolume with, without;
  ASSERT_THAT(ComputeLikelihood(*table, rays, opt, &with, &pool), IsOk());
  ASSERT_THAT(ComputeLikelihood(*table, rays, first_wall, &without, &pool), IsOk());
  const int64_t at =
      static_cast<int64_t>(std::lround(truth.yaw / table->heading_step())) * table->num_cells() +
      static_cast<int64_t>(truth.y / 0.1) * table->width() + static_cast<int64_t>(truth.x / 0.1);
  EXPECT_GT(with.log_likelihood[at], without.log_likelihood[at] + 2.0);
}

TEST(PassThroughLikelihoodTest, OptionIsValidated) {
  LikelihoodOptions o;
  o.pass_through_penalty_m = -0.1;
  EXPECT_THAT(o.Validate(), StatusIs(absl::StatusCode::kInvalidArgument));
  o.pass_through_penalty_m = 11;
  EXPECT_THAT(o.Validate(), StatusIs(absl::StatusCode::kInvalidArgument));
  o.pass_through_penalty_m = 0.3;
  EXPECT_THAT(o.Validate(), IsOk());
  o.cost = RobustCost::kBeamMixture;
  EXPECT_THAT(o.Validate(), StatusIs(absl::StatusCode::kInvalidArgument));
  o.cost = RobustCost::kL1;
  o.mode = MatchMode::kF3Loc;
  EXPECT_THAT(o.Validate(), StatusIs(absl::StatusCode::kInvalidArgument));
}

}  // namespace
}  // namespace floc::core
