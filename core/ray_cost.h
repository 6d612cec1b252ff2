// The per-ray robust cost rho (LikelihoodOptions::cost): what the full-map
// kernels (likelihood.cc) and the single-pose scorer and refinement
// (pose_score.cc) both charge a ray, so the two cannot drift apart. Internal
// to core; the public API is likelihood.h.
// Units: ranges in metres for BeamRhoMetres; see CostParams for the rest.
#ifndef FLOC_CORE_RAY_COST_H_
#define FLOC_CORE_RAY_COST_H_

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/likelihood.h"

namespace floc::core::internal {

// rho for the arithmetic costs, on e = observed - predicted, with e and
// trunc in one unit (the table kernels use millimetres, the pose scorer
// metres).
struct CostParams {
  RobustCost cost;
  float trunc;
  float short_factor;
};

inline float Rho(const CostParams& p, float e) {
  switch (p.cost) {
    case RobustCost::kL1:
      return std::abs(e);
    case RobustCost::kTruncatedL1:
      return std::min(std::abs(e), p.trunc);
    case RobustCost::kAsymmetric:
    default:
      return std::min(std::max(e, -p.short_factor * e), p.trunc);
  }
}

// A ray's cost when it may also have passed the first plan wall
// (LikelihoodOptions::pass_through_penalty_m): e on the first wall, e_pass on
// the one behind it, 'penalty' in e's unit. Never above Rho(p, e).
inline float RhoPass(const CostParams& p, float e, float e_pass, float penalty) {
  return std::min(Rho(p, e), Rho(p, e_pass) + penalty);
}

// A no-return ray's cost (Rays::no_return): e = bound - predicted is
// charged only when positive (the pose predicts a wall closer than the
// sensor saw free), capped as 'p' caps (L1: not at all).
inline CostParams NoReturnParams(const CostParams& p) {
  return {RobustCost::kAsymmetric,
          p.cost == RobustCost::kL1 ? std::numeric_limits<float>::infinity() : p.trunc, 0.0f};
}

// Whether matching with 'options' scores ray k of 'rays': valid with a
// positive weight, and not a no-return ray where the cost cannot take one
// (F3Loc matching, the beam mixture).
inline bool ScoresRay(const Rays& rays, size_t k, const LikelihoodOptions& options) {
  if (!rays.is_valid(k) || rays.weight(k) <= 0) return false;
  return !rays.is_no_return(k) ||
         (options.mode == MatchMode::kGeneral && options.cost != RobustCost::kBeamMixture);
}

// The beam mixture's rho (metres): -log p(observed | predicted) shifted by its
// supremum over predicted ranges, so that rho >= 0 like the other costs.
double BeamRhoMetres(const LikelihoodOptions& o, double observed, double predicted,
                     double max_range);

}  // namespace floc::core::internal

#endif  // FLOC_CORE_RAY_COST_H_
