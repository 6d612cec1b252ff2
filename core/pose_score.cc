// Scoring single poses against rays, and refining a pose by local search:
// the per-pose counterpart of the full-map kernels in likelihood.cc, with
// the same per-ray cost (ray_cost.h). Declared in likelihood.h.
// Frames and units: map frame (metres, x right, y up), yaw radians CCW from
// +x; ray bearings CCW from the heading.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <unordered_map>
#include <vector>

#include "absl/container/inlined_vector.h"
#include "core/likelihood.h"
#include "core/parallel.h"
#include "core/ray_cost.h"

namespace floc::core {

using internal::BeamRhoMetres;
using internal::CostParams;
using internal::Rho;

namespace {

// One pose's score, accumulated ray by ray in ray order: what both
// PoseLogLikelihood overloads and the refinement compute. Construction does
// the per-ray work that does not depend on the pose (the observed range at
// each range scale), so the refinement, which scores thousands of poses
// against the same rays, pays for it once per frame.
class PoseScorer {
 public:
  PoseScorer(const Rays& rays, const LikelihoodOptions& options, double max_range)
      : options_(options),
        max_range_(max_range),
        f3loc_(options.mode == MatchMode::kF3Loc),
        beam_(!f3loc_ && options.cost == RobustCost::kBeamMixture),
        params_{f3loc_ ? RobustCost::kL1 : options.cost, static_cast<float>(options.truncation_m),
                static_cast<float>(options.short_ray_factor)},
        no_return_params_(internal::NoReturnParams(params_)),
        n_(f3loc_ ? 1 : std::clamp(options.range_scale_samples, 1, kMaxScales)) {
    double scale[kMaxScales] = {1.0};
    for (int j = 0; j < n_ && n_ > 1; ++j) {
      scale[j] = options.RangeScale(j);
      inv_sqrt_[j] = 1.0 / std::sqrt(scale[j]);
    }
    for (size_t k = 0; k < rays.size(); ++k) {
      if (!internal::ScoresRay(rays, k, options)) continue;
      const double w = f3loc_ ? 1.0 : rays.weight(k);
      weight_.push_back(w);
      no_return_.push_back(rays.is_no_return(k));
      for (int j = 0; j < n_; ++j)
        observed_.push_back(std::min(rays.ranges[k] * scale[j], max_range));
      weight_total_ += w;
    }
  }
  // The scored rays (internal::ScoresRay); Add's 'i' counts them in ray order.
  size_t size() const { return weight_.size(); }

  static constexpr int kMaxScales = 9;  // Validate bounds range_scale_samples
  // A pose's running sums; Add(i, predicted) in increasing i.
  struct Sums {
    double acc[kMaxScales] = {};
  };
  void Add(Sums* sums, size_t i, double predicted) const {
    const double w = weight_[i];
    const double* observed = &observed_[i * n_];
    const CostParams& params = no_return_[i] ? no_return_params_ : params_;
    for (int j = 0; j < n_; ++j) {
      const double rho = beam_ ? BeamRhoMetres(options_, observed[j], predicted, max_range_)
                               : Rho(params, static_cast<float>(observed[j] - predicted));
      sums->acc[j] += w * rho * inv_sqrt_[j];
    }
  }
  // The log-likelihood once every ray is added; before that, an upper bound
  // of it: rho >= 0, so every acc only grows (rounding is monotone, so in
  // floating point too), while the weight is already the total.
  double Score(const Sums& sums) const {
    if (weight_total_ == 0) return 0.0;
    const double best = *std::min_element(sums.acc, sums.acc + n_);
    return f3loc_ ? -best / options_.f3loc_temperature : -options_.scale * best / weight_total_;
  }

 private:
  const LikelihoodOptions& options_;
  double max_range_;
  bool f3loc_, beam_;
  CostParams params_, no_return_params_;
  int n_;
  double inv_sqrt_[kMaxScales] = {1.0};
  absl::InlinedVector<double, 64> weight_, observed_;
  absl::InlinedVector<bool, 64> no_return_;
  double weight_total_ = 0;
};

// Shared body of both PoseLogLikelihood overloads: 'predict(k)' returns the
// predicted range of ray k.
template <typename Predict>
double PoseLogLikelihoodImpl(const Rays& rays, const LikelihoodOptions& options, double max_range,
                             Predict predict) {
  const PoseScorer scorer(rays, options, max_range);
  PoseScorer::Sums sums;
  for (size_t k = 0, i = 0; k < rays.size(); ++k) {
    if (!internal::ScoresRay(rays, k, options)) continue;
    scorer.Add(&sums, i++, predict(k));
  }
  return scorer.Score(sums);
}

}  // namespace

double PoseLogLikelihood(const RayTable& table, const Rays& rays, const LikelihoodOptions& options,
                         const Pose2& map_pose) {
  return PoseLogLikelihoodImpl(rays, options, table.options().max_range_m, [&](size_t k) {
    return table.Interpolate(map_pose.translation(), map_pose.yaw + rays.bearings[k]);
  });
}

namespace {

// The unit directions of a pose's scored rays (internal::ScoresRay), in ray
// order, for a pose of yaw 'yaw': what CastMany would compute from them.
struct RayDirections {
  absl::InlinedVector<double, 64> dx, dy;
};

RayDirections DirectionsOf(const Rays& rays, const LikelihoodOptions& options, double yaw) {
  RayDirections d;
  for (size_t k = 0; k < rays.size(); ++k) {
    if (!internal::ScoresRay(rays, k, options)) continue;
    const Eigen::Vector2d u = RayCaster::UnitDirection(yaw + rays.bearings[k]);
    d.dx.push_back(u.x());
    d.dy.push_back(u.y());
  }
  return d;
}

// PoseLogLikelihood of the rays cast from 'origin' along 'dirs' (scorer's
// rays, in order), or -inf as soon as 'give_up(bound)' is true of an upper
// bound of it (after each batch; after the last, the bound is the value):
// the rays are cast a batch at a time, so a hopeless pose costs only the
// casts that showed it.
template <typename GiveUp>
double CastLogLikelihood(const RayCaster& caster, double max_range_m, const PoseScorer& scorer,
                         const Eigen::Vector2d& origin, const RayDirections& dirs, GiveUp give_up) {
  constexpr size_t kBatch = 8;  // CastManyDirections' lanes
  PoseScorer::Sums sums;
  double cast[kBatch];
  for (size_t b = 0; b < scorer.size(); b += kBatch) {
    const size_t m = std::min(kBatch, scorer.size() - b);
    caster.CastManyDirections(origin, &dirs.dx[b], &dirs.dy[b], static_cast<int>(m), max_range_m,
                              cast);
    for (size_t i = 0; i < m; ++i) scorer.Add(&sums, b + i, cast[i]);
    if (give_up(scorer.Score(sums))) return -std::numeric_limits<double>::infinity();
  }
  return scorer.Score(sums);
}

}  // namespace

double PoseLogLikelihood(const RayCaster& caster, double max_range_m, const Rays& rays,
                         const LikelihoodOptions& options, const Pose2& map_pose) {
  return CastLogLikelihood(caster, max_range_m, PoseScorer(rays, options, max_range_m),
                           map_pose.translation(), DirectionsOf(rays, options, map_pose.yaw),
                           [](double) { return false; });
}

Pose2 RefinePose(const RayCaster& caster, double max_range_m, const Rays& rays,
                 const LikelihoodOptions& options, const Pose2& initial,
                 const RefineOptions& refine) {
  return RefinePose(caster, max_range_m, std::vector<RefineFrame>{{&rays, Pose2{}}}, options,
                    initial, refine);
}

Pose2 RefinePose(const RayCaster& caster, double max_range_m,
                 const std::vector<RefineFrame>& frames, const LikelihoodOptions& options,
                 const Pose2& initial, const RefineOptions& refine, ThreadPool* pool) {
  // s (the frames' log-likelihood) less the prior's penalty at p.
  auto with_prior = [&](const Pose2& p, double s) {
    if (refine.prior_sigma_m > 0) {
      const double dx = p.x - initial.x, dy = p.y - initial.y;
      s -= 0.5 * (dx * dx + dy * dy) / (refine.prior_sigma_m * refine.prior_sigma_m);
    }
    if (refine.prior_sigma_rad > 0) {
      const double dyaw = WrapAngle(p.yaw - initial.yaw);
      s -= 0.5 * dyaw * dyaw / (refine.prior_sigma_rad * refine.prior_sigma_rad);
    }
    return s;
  };
  // Every candidate of every level lies on one lattice around 'initial', of
  // the last level's spacing: level l's grid is the lattice at stride
  // 2^(levels - 1 - l) around the best so far. A point is scored once: a
  // level's grid shares its even points with the grid before it (27 of 125
  // at steps = 2, when the best is inside that grid).
  const int levels = std::max(1, refine.levels);
  const int steps = std::max(1, refine.steps);
  const double dm = refine.radius_m / steps / std::ldexp(1.0, levels - 1);
  const double da = refine.radius_rad / steps / std::ldexp(1.0, levels - 1);
  struct Lattice {
    int i = 0, j = 0, k = 0;
    bool operator==(const Lattice&) const = default;
  };
  struct LatticeHash {
    size_t operator()(const Lattice& l) const {
      return std::hash<int64_t>()((int64_t{l.i} * 73856093) ^ (int64_t{l.j} * 19349663) ^
                                  (int64_t{l.k} * 83492791));
    }
  };
  auto pose_at = [&](const Lattice& l) {
    return Pose2{initial.x + l.i * dm, initial.y + l.j * dm, WrapAngle(initial.yaw + l.k * da)};
  };
  // A yaw's cos/sin and each frame's ray directions at it (the values
  // Pose2::operator* and CastMany would compute), once per lattice yaw.
  struct YawFrames {
    double c = 1, s = 0;
    std::vector<RayDirections> dirs;  // per frame
  };
  std::unordered_map<int, YawFrames> yaws;
  // p's score, or -inf once it is sure to fall below 'floor': a frame's
  // log-likelihood is never positive (every rho >= 0), so the frames scored
  // so far plus an upper bound of the one being scored (PoseScorer::Score),
  // less the prior's penalty, bound the total from above. A pose below a score
  // already found at its level can never be chosen (the choice is the first
  // best), so skipping the rest of its casts changes no result.
  std::vector<PoseScorer> scorers;
  for (const RefineFrame& f : frames) scorers.emplace_back(*f.rays, options, max_range_m);
  auto score = [&](const Pose2& p, const YawFrames& y, double floor) {
    double s = 0;
    for (size_t fi = 0; fi < frames.size(); ++fi) {
      const Pose2& f = frames[fi].body_from_frame;
      const Eigen::Vector2d origin(p.x + y.c * f.x - y.s * f.y, p.y + y.s * f.x + y.c * f.y);
      s += CastLogLikelihood(caster, max_range_m, scorers[fi], origin, y.dirs[fi],
                             [&](double bound) { return with_prior(p, s + bound) < floor; });
      if (s == -std::numeric_limits<double>::infinity()) return s;
    }
    return with_prior(p, s);
  };
  auto yaw_frames = [&](int k) -> const YawFrames& {
    auto [it, inserted] = yaws.try_emplace(k);
    if (inserted) {
      const double yaw = pose_at({0, 0, k}).yaw;
      it->second.c = std::cos(yaw);
      it->second.s = std::sin(yaw);
      for (const RefineFrame& f : frames) {
        it->second.dirs.push_back(
            DirectionsOf(*f.rays, options, WrapAngle(yaw + f.body_from_frame.yaw)));
      }
    }
    return it->second;
  };

  std::unordered_map<Lattice, double, LatticeHash> scored;
  Lattice best{};
  double best_score = 0;
  for (const RefineFrame& f : frames) {
    best_score +=
        PoseLogLikelihood(caster, max_range_m, *f.rays, options, initial * f.body_from_frame);
  }
  best_score = with_prior(initial, best_score);
  scored.emplace(best, best_score);
  const int side = 2 * steps + 1;
  std::vector<Lattice> grid(static_cast<size_t>(side) * side * side), fresh;
  std::vector<const YawFrames*> fresh_yaws;
  std::vector<double> fresh_scores;
  for (int level = 0; level < levels; ++level) {
    const int stride = 1 << (levels - 1 - level);
    const Lattice centre = best;
    size_t n = 0;
    fresh.clear();
    fresh_yaws.clear();
    for (int i = -steps; i <= steps; ++i) {
      for (int j = -steps; j <= steps; ++j) {
        for (int k = -steps; k <= steps; ++k) {
          const Lattice l{centre.i + i * stride, centre.j + j * stride, centre.k + k * stride};
          grid[n++] = l;
          if (!scored.contains(l)) {
            fresh.push_back(l);
            fresh_yaws.push_back(&yaw_frames(l.k));
          }
        }
      }
    }
    // The new points scored apart (in parallel when there is a pool), then
    // the grid taken in order: the first best wins, as a sequential scan
    // would choose.
    // 'floor' is the best score found so far (from the levels before, then
    // this level's as its points come in): a point cut short below it keeps
    // -inf in the memo, which is right, as later best scores only exceed it.
    // The choice is the same whichever points get cut (only those that
    // cannot be chosen are), so it does not depend on the pool's timing.
    fresh_scores.assign(fresh.size(), 0.0);
    std::atomic<double> floor{best_score};
    ParallelFor(pool, static_cast<int64_t>(fresh.size()), 8, [&](int64_t b, int64_t e) {
      for (int64_t c = b; c < e; ++c) {
        const double v =
            score(pose_at(fresh[c]), *fresh_yaws[c], floor.load(std::memory_order_relaxed));
        fresh_scores[c] = v;
        double f = floor.load(std::memory_order_relaxed);
        while (v > f && !floor.compare_exchange_weak(f, v, std::memory_order_relaxed)) {
        }
      }
    });
    for (size_t c = 0; c < fresh.size(); ++c) scored.emplace(fresh[c], fresh_scores[c]);
    for (size_t c = 0; c < n; ++c) {
      const double s = scored.at(grid[c]);
      if (s > best_score) {
        best_score = s;
        best = grid[c];
      }
    }
  }
  return best == Lattice{} ? initial : pose_at(best);
}

}  // namespace floc::core
