#include "core/ray_cost.h"

namespace floc::core::internal {

double BeamRhoMetres(const LikelihoodOptions& o, double observed, double predicted,
                     double max_range) {
  auto p = [&](double r, double d) {
    const double s = o.sigma_hit_m;
    double v = o.z_hit * std::exp(-0.5 * (r - d) * (r - d) / (s * s)) / (s * 2.5066282746310002);
    if (r < d && d > 0) {
      v += o.z_short * o.lambda_short * std::exp(-o.lambda_short * r) /
           (1.0 - std::exp(-o.lambda_short * d));
    }
    return v + o.z_rand / max_range;
  };
  // Shift by the supremum over predicted ranges of p(r | d), reached as d
  // approaches r from above (hit peak plus the short-ray term), so that
  // rho >= 0 like every other cost (the kernel's minimum search relies on it).
  const double r = observed, s = o.sigma_hit_m;
  double sup = o.z_hit / (s * 2.5066282746310002) + o.z_rand / max_range;
  if (r > 0) {
    sup += o.z_short * o.lambda_short * std::exp(-o.lambda_short * r) /
           (1.0 - std::exp(-o.lambda_short * r));
  } else {
    sup += o.z_short / 1e-9;  // r = 0: the short term is unbounded as d -> 0
  }
  return std::max(0.0, -std::log(p(observed, predicted)) + std::log(sup));
}

}  // namespace floc::core::internal
