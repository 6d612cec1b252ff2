// Full-map matching: the log-likelihood of a ray observation at every
// (cell, heading) of a RayTable.
//
// For a candidate pose (cell centre, heading theta_o) the predicted range of a
// ray with bearing b is the table's distance along theta_o + b, linearly
// interpolated between the two nearest heading bins, so any bearings and any
// number of headings O work. Modes:
//  * kF3Loc reproduces F3Loc's localize(): 11 rays 2 pi / O apart, plain L1,
//    log L = -sum_k |d - r_k| / 40 (rays flipped into CCW order are what floc's
//    bearings already are). Requires bearings at exact bin offsets.
//  * kGeneral: log L = -scale * sum_k w_k rho(e_k) / sum_k w_k with
//    e_k = observed - predicted (metres) and a robust rho (see RobustCost).
//    Dividing by the weight sum keeps the sharpness independent of how many
//    (correlated) rays a source produces: 40 or 160.
// Frames: map frame of the table (metres, radians CCW from +x).
// Thread-safety: functions are reentrant; concurrent calls are safe.
#ifndef FLOC_CORE_LIKELIHOOD_H_
#define FLOC_CORE_LIKELIHOOD_H_

#include <cstdint>
#include <limits>
#include <optional>
#include <vector>

#include "absl/status/statusor.h"
#include "core/observation.h"
#include "core/ray_caster.h"
#include "core/raymap.h"

namespace floc::core {

enum class MatchMode { kF3Loc, kGeneral };

enum class RobustCost {
  kL1,           // rho(e) = |e|
  kTruncatedL1,  // rho(e) = min(|e|, truncation_m)
  // Rays that come back SHORT (e < 0: furniture in front of the wall) cost
  // short_ray_factor * |e|; long rays cost |e|; both capped at truncation_m.
  kAsymmetric,
  // AMCL's beam model: p(e) = z_hit N(e; 0, sigma_hit) + z_short lambda
  // exp(-lambda r) [r < predicted] + z_rand / max_range; rho = -log p,
  // shifted by its supremum over predicted ranges so that rho >= 0.
  kBeamMixture,
};

struct LikelihoodOptions {
  MatchMode mode = MatchMode::kGeneral;
  RobustCost cost = RobustCost::kAsymmetric;
  double scale = 12.0;            // 1/m; kGeneral sharpness (log L per metre of mean cost)
  double f3loc_temperature = 40;  // kF3Loc: log L = -cost / temperature
  double truncation_m = 1.5;
  double short_ray_factor = 0.3;
  double sigma_hit_m = 0.15;
  double z_hit = 0.7, z_short = 0.2, z_rand = 0.1, lambda_short = 0.5;
  // kGeneral: each heading bin scores the best of this many headings spread
  // evenly within it (offsets (j + 0.5) / n - 0.5 bins), so a camera whose
  // yaw falls between bin centres is not out-scored by a wrong position that
  // happens to compensate (1 = bin centres only; costs n times the work).
  int heading_samples = 3;
  // kGeneral, arithmetic costs: each pose also scores the best of this many
  // global scalings s of the observed ranges, log-spaced over
  // [1 / range_scale_max, range_scale_max] (an odd count includes s = 1),
  // each costing rho(s r - d) / sqrt(s), which treats s and 1 / s alike.
  // Learned monocular rays err mostly by one scale per frame (the network
  // guesses the camera's height and the room's size from the image); the
  // search lets the true pose match them anyway. 1 = off; costs n times the
  // matching work.
  int range_scale_samples = 1;
  double range_scale_max = 1.15;
  // kGeneral, arithmetic costs, [0, 10] metres; 0 = off. > 0: each ray may
  // also have passed through the first plan wall it meets (a door drawn
  // closed, a partition the building lacks) and hit the wall behind it, at
  // this extra cost: rho = min(rho(r - d), rho(r - d_pass) + penalty), d_pass
  // from the table's pass-through layer (RayTable::pass_through(), which the
  // matching kernels then require: InvalidArgument without one). The penalty
  // is the price of assuming a plan wall absent, so a pose whose plan
  // explains the ray as drawn still wins. Used by the map-wide matching (the
  // dense, windowed, re-examination and block passes); the single-pose
  // scorer, the refinement and the fit residual score the first wall only.
  double pass_through_penalty_m = 0;
  // The scalings the search tries (one entry, 1.0, when it is off), and the
  // k-th of them.
  std::vector<double> RangeScales() const;
  double RangeScale(int k) const;
  absl::Status Validate() const;
};

// Log-likelihoods laid out like the table: values[o * num_cells + cy * W + cx].
// Cells outside free space hold -infinity.
struct LikelihoodVolume {
  int width = 0, height = 0, num_headings = 0;
  std::vector<float> log_likelihood;
  float max_log_likelihood = 0;  // over free cells
  int64_t argmax = -1;           // flat index of the maximum
  int64_t num_cells() const { return static_cast<int64_t>(width) * height; }
};

// Computes the volume into 'out' (reusing its storage). Returns
// InvalidArgument for bad rays or options, or for kF3Loc with bearings that
// are not whole bins apart. Ranges beyond the table's max range are clipped.
absl::Status ComputeLikelihood(const RayTable& table, const Rays& rays,
                               const LikelihoodOptions& options, LikelihoodVolume* out,
                               ThreadPool* pool = nullptr);

// The measurement update without materialising the volume (which would be
// as large as the belief): belief[i] *= exp(log L(i) - log_bound) in place,
// where log_bound >= every log L, and 0 outside free space. Returns the
// sums before and after and the true max log L, from which the caller gets
// the evidence and renormalises. InvalidArgument as ComputeLikelihood, or if
// 'belief' does not match the grid.
// True when every log-likelihood lies within 60 nats of the bound used by
// MultiplyByLikelihood, so the fused update loses nothing to underflow:
// kF3Loc (ranges are clipped), truncated and asymmetric costs.
bool CostIsBounded(const LikelihoodOptions& options, double max_range_m);

struct FusedUpdateStats {
  double mass_before = 0, mass_after = 0;
  double max_log_likelihood = -std::numeric_limits<double>::infinity();
  double log_bound = 0;
};
absl::StatusOr<FusedUpdateStats> MultiplyByLikelihood(const RayTable& table, const Rays& rays,
                                                      const LikelihoodOptions& options,
                                                      std::vector<float>* belief,
                                                      ThreadPool* pool = nullptr);
// The same over the cells of 'box' only, for a belief stored as the box's
// cells (belief[o * box.cells() + (y - y0) * box.width + (x - x0)]): the cost
// follows the box, not the grid (a tracking filter's window). 'log_bound'
// replaces the cost's bound (e.g. the box's best log L, for an unbounded
// cost, found by a first pass: MultiplyByLikelihood reports it even when
// every product underflowed). InvalidArgument also when 'box' is empty or
// leaves the grid.
absl::StatusOr<FusedUpdateStats> MultiplyByLikelihood(
    const RayTable& table, const Rays& rays, const LikelihoodOptions& options, const CellBox& box,
    float* belief, ThreadPool* pool = nullptr, std::optional<double> log_bound = std::nullopt);

// The measurement update of a belief over blocks of factor x factor table
// cells (a large map's global search; see FilterOptions::max_belief_bytes):
// block (X, Y) covers table cells [X f, X f + f) x [Y f, Y f + f), clipped at
// the grid's edge, and 'belief' holds ceil(W / f) x ceil(H / f) blocks per
// heading, heading-major and row-major like the table. Each block's value is
// multiplied by the largest exp(log L - log_bound) of its free cells (0 when
// it has none), so a block is never scored below the best pose inside it:
// the search can only keep too many places, never lose the true one. Work
// and scratch follow the table (every cell is matched); the belief is f^2
// times smaller. log_bound as in MultiplyByLikelihood (a bounded cost's
// bound when not given). InvalidArgument as MultiplyByLikelihood, or for a
// factor < 1.
absl::StatusOr<FusedUpdateStats> MultiplyByPooledLikelihood(
    const RayTable& table, int factor, const Rays& rays, const LikelihoodOptions& options,
    float* belief, ThreadPool* pool = nullptr, std::optional<double> log_bound = std::nullopt);

// Read-only pass over the cells of 'region' (no volume, no belief): the
// largest log-likelihood of any free pose there, and the sum over its free
// poses outside 'exclude' (which may be empty) of exp(log L - log_bound),
// log_bound as in MultiplyByLikelihood. A windowed filter uses it to
// re-examine the map it does not store: what the observation says about
// everywhere else. With row_step > 1 only the region's rows y with
// (y - region.y0) % row_step == row_phase (an interleaved subset: every part
// of the map is near one). InvalidArgument also when 'region' leaves the
// grid or the row subset is malformed.
struct LikelihoodSummary {
  double max_log_likelihood = -std::numeric_limits<double>::infinity();
  double log_bound = 0;
  double outside_sum = 0;
};
absl::StatusOr<LikelihoodSummary> SummarizeLikelihood(
    const RayTable& table, const Rays& rays, const LikelihoodOptions& options,
    const CellBox& region, const CellBox& exclude, ThreadPool* pool = nullptr, int row_step = 1,
    int row_phase = 0, std::optional<double> log_bound = std::nullopt);

// The log-likelihood of one continuous pose (map frame), using trilinear
// interpolation of the table. Equals the volume's value at cell centres and
// bin headings; between bins the interpolation blurs wall corners, so
// refinement uses the exact version below.
double PoseLogLikelihood(const RayTable& table, const Rays& rays, const LikelihoodOptions& options,
                         const Pose2& map_pose);

// The same with exact ray casts from the continuous pose (ranges clipped at
// 'max_range_m' like the table's).
double PoseLogLikelihood(const RayCaster& caster, double max_range_m, const Rays& rays,
                         const LikelihoodOptions& options, const Pose2& map_pose);

// Continuous refinement of a pose (map frame) by a coarse-to-fine search of
// the exact PoseLogLikelihood around 'initial' within +-'radius_m' and
// +-'radius_rad', plus an optional Gaussian prior around 'initial' (sigma_m,
// sigma_rad; zero disables). Returns the best pose found.
struct RefineOptions {
  double radius_m = 0.1;
  double radius_rad = 0.0873;
  int levels = 5;
  int steps = 2;  // samples per axis and side at each level
  double prior_sigma_m = 0.0;
  double prior_sigma_rad = 0.0;
};
Pose2 RefinePose(const RayCaster& caster, double max_range_m, const Rays& rays,
                 const LikelihoodOptions& options, const Pose2& initial,
                 const RefineOptions& refine = {});

// Multi-frame refinement: 'frames[j]' holds earlier rays and the pose of
// that earlier camera in the current camera's body frame (from odometry);
// the score of a candidate pose p sums the log-likelihoods of every frame's
// rays at p * body_from_frame. A window of a few frames resolves what one
// frame cannot (a corridor seen lengthwise) while odometry is still exact
// enough over it.
struct RefineFrame {
  const Rays* rays;
  Pose2 body_from_frame;
};
// 'pool' (optional) scores each level's candidates in parallel; the result
// is the same with or without it (ties go to the first candidate either way).
// A candidate stops being scored once it cannot beat the best so far (its
// frames' scores are bounded above), which changes no result.
Pose2 RefinePose(const RayCaster& caster, double max_range_m,
                 const std::vector<RefineFrame>& frames, const LikelihoodOptions& options,
                 const Pose2& initial, const RefineOptions& refine = {},
                 ThreadPool* pool = nullptr);

}  // namespace floc::core

#endif  // FLOC_CORE_LIKELIHOOD_H_
