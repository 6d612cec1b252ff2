// The per-ray robust cost rho (LikelihoodOptions::cost): what the full-map
// kernels (likelihood.cc) and the single-pose scorer and refinement
// (pose_score.cc) both charge a ray, so the two cannot drift apart. Internal
// to core; the public API is likelihood.h.
// Units: ranges in metres for BeamRhoMetres; see CostParams for the rest.
#ifndef FLOC_CORE_RAY_COST_H_
#define FLOC_CORE_RAY_COST_H_

#include <algorithm>
#include <cmath>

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

// The beam mixture's rho (metres): -log p(observed | predicted) shifted by its
// supremum over predicted ranges, so that rho >= 0 like the other costs.
double BeamRhoMetres(const LikelihoodOptions& o, double observed, double predicted,
                     double max_range);

}  // namespace floc::core::internal

#endif  // FLOC_CORE_RAY_COST_H_
