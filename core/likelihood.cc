// Full-map matching. For one heading bin the predicted ranges of a run of
// cells decode from the table into a contiguous float row (RayTable::ReadRun):
// the kernel below streams spans of cells (all headings of a span stay in L2)
// and vectorises across cells. Costs are evaluated in millimetres. Scoring
// single poses and refining them is in pose_score.cc; the per-ray cost both
// use is in ray_cost.h.
#include "core/likelihood.h"

#include <algorithm>
#include <atomic>
#include <bit>
#include <cmath>
#include <limits>
#include <mutex>
#include <unordered_map>
#include <utility>

#include "absl/container/inlined_vector.h"
#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "core/parallel.h"
#include "core/ray_cost.h"
#include "core/simd.h"

namespace floc::core {
namespace {

using internal::BeamRhoMetres;
using internal::CostParams;
using internal::Rho;

constexpr int kTile = 2048;          // cells per tile
constexpr float kLutStepMm = 10.0f;  // beam-model lookup resolution
constexpr float kNegInf = -std::numeric_limits<float>::infinity();

// One ray prepared for the kernel.
struct PreparedRay {
  double offset;        // bearing / heading step
  int bin_offset;       // floor(bearing / heading step)
  float frac;           // weight of bin_offset + 1
  double raw_range_mm;  // observed range
  float range_mm;       // observed range, clipped to the table's max range
  float weight;         // normalised so that the weights sum to 1 (kGeneral)
  bool no_return;       // Rays::no_return: range_mm is a lower bound
  // The range and weight under each of LikelihoodOptions::RangeScales():
  // min(s r, max range) and weight / sqrt(s).
  std::vector<float> scaled_range_mm, scaled_weight;
  std::vector<float> lut;  // kBeamMixture: cost by predicted range / kLutStepMm
};

absl::StatusOr<std::vector<PreparedRay>> Prepare(const RayTable& table, const Rays& rays,
                                                 const LikelihoodOptions& options) {
  if (auto s = options.Validate(); !s.ok()) return s;
  if (auto s = rays.Validate(); !s.ok()) return s;
  const double step = table.heading_step();
  const double max_mm = table.options().max_range_m * 1000.0;
  std::vector<PreparedRay> out;
  double weight_sum = 0;
  for (size_t k = 0; k < rays.size(); ++k) {
    if (!internal::ScoresRay(rays, k, options)) continue;
    const double offset = rays.bearings[k] / step;
    PreparedRay r;
    r.offset = offset;
    r.bin_offset = static_cast<int>(std::floor(offset));
    r.frac = static_cast<float>(offset - r.bin_offset);
    if (options.mode == MatchMode::kF3Loc) {
      const double nearest = std::round(offset);
      if (std::abs(offset - nearest) > 1e-6) {
        return absl::InvalidArgumentError(
            absl::StrCat("kF3Loc matching needs bearings at whole heading bins; ray ", k, " is ",
                         offset, " bins from the axis"));
      }
      r.bin_offset = static_cast<int>(nearest);
      r.frac = 0.0f;
    }
    r.raw_range_mm = rays.ranges[k] * 1000.0;
    r.range_mm = static_cast<float>(std::min(r.raw_range_mm, max_mm));
    r.weight = options.mode == MatchMode::kF3Loc ? 1.0f : rays.weight(k);
    r.no_return = rays.is_no_return(k);
    weight_sum += r.weight;
    if (options.mode == MatchMode::kGeneral && options.cost == RobustCost::kBeamMixture) {
      const int n = static_cast<int>(max_mm / kLutStepMm) + 2;
      r.lut.resize(n);
      for (int j = 0; j < n; ++j) {
        r.lut[j] = static_cast<float>(1000.0 * BeamRhoMetres(options, r.range_mm / 1000.0,
                                                             j * kLutStepMm / 1000.0,
                                                             table.options().max_range_m));
      }
    }
    out.push_back(std::move(r));
  }
  if (options.mode == MatchMode::kGeneral) {
    for (auto& r : out) r.weight = static_cast<float>(r.weight / weight_sum);
  }
  const std::vector<double> scales =
      options.mode == MatchMode::kGeneral ? options.RangeScales() : std::vector<double>{1.0};
  for (auto& r : out) {
    for (double s : scales) {
      r.scaled_range_mm.push_back(static_cast<float>(std::min(r.raw_range_mm * s, max_mm)));
      r.scaled_weight.push_back(static_cast<float>(r.weight / std::sqrt(s)));
    }
  }
  return out;
}

// acc[c] += w * rho(r - ((1 - f) a[c] + f b[c])) for c in [0, n).
FLOC_HOT_CLONES void AccumulateRay(const float* __restrict a, const float* __restrict b, int n,
                                   float frac, float range_mm, float weight, CostParams params,
                                   float* __restrict acc) {
  const float wa = 1.0f - frac;
  if (frac == 0.0f && params.cost == RobustCost::kL1) {  // F3Loc: whole-bin offsets
    for (int c = 0; c < n; ++c) acc[c] += weight * std::abs(range_mm - a[c]);
    return;
  }
  switch (params.cost) {
    case RobustCost::kL1:
      for (int c = 0; c < n; ++c) {
        acc[c] += weight * std::abs(range_mm - (wa * a[c] + frac * b[c]));
      }
      break;
    case RobustCost::kTruncatedL1:
      for (int c = 0; c < n; ++c) {
        const float e = range_mm - (wa * a[c] + frac * b[c]);
        acc[c] += weight * std::min(std::abs(e), params.trunc);
      }
      break;
    default:
      for (int c = 0; c < n; ++c) {
        const float e = range_mm - (wa * a[c] + frac * b[c]);
        acc[c] += weight * std::min(std::max(e, -params.short_factor * e), params.trunc);
      }
      break;
  }
}

FLOC_HOT_CLONES void AccumulateRayLut(const float* __restrict a, const float* __restrict b, int n,
                                      float frac, float weight, const float* __restrict lut,
                                      float* __restrict acc) {
  const float wa = 1.0f - frac;
  constexpr float kInvStep = 1.0f / kLutStepMm;
  for (int c = 0; c < n; ++c) {
    const int j = static_cast<int>((wa * a[c] + frac * b[c]) * kInvStep + 0.5f);
    acc[c] += weight * lut[j];
  }
}

// AccumulateRay for a ray that may have passed the first plan wall: a, b are
// the first wall's distances, pa, pb the pass-through layer's (RhoPass, one
// loop per cost so that each vectorises).
template <RobustCost kCost>
FLOC_HOT_CLONES void AccumulateRayPassCost(const float* __restrict a, const float* __restrict b,
                                           const float* __restrict pa, const float* __restrict pb,
                                           int n, float frac, float range_mm, float weight,
                                           CostParams params, float penalty_mm,
                                           float* __restrict acc) {
  const float wa = 1.0f - frac;
  const CostParams p{kCost, params.trunc, params.short_factor};
  for (int c = 0; c < n; ++c) {
    const float e = range_mm - (wa * a[c] + frac * b[c]);
    const float e_pass = range_mm - (wa * pa[c] + frac * pb[c]);
    acc[c] += weight * internal::RhoPass(p, e, e_pass, penalty_mm);
  }
}

void AccumulateRayPass(const float* a, const float* b, const float* pa, const float* pb, int n,
                       float frac, float range_mm, float weight, CostParams params,
                       float penalty_mm, float* acc) {
  switch (params.cost) {
    case RobustCost::kL1:
      AccumulateRayPassCost<RobustCost::kL1>(a, b, pa, pb, n, frac, range_mm, weight, params,
                                             penalty_mm, acc);
      break;
    case RobustCost::kTruncatedL1:
      AccumulateRayPassCost<RobustCost::kTruncatedL1>(a, b, pa, pb, n, frac, range_mm, weight,
                                                      params, penalty_mm, acc);
      break;
    default:
      AccumulateRayPassCost<RobustCost::kAsymmetric>(a, b, pa, pb, n, frac, range_mm, weight,
                                                     params, penalty_mm, acc);
      break;
  }
}

// best[c] = min(best[c], acc[c]).
FLOC_HOT_CLONES void MinInto(const float* __restrict acc, int n, float* __restrict best) {
  for (int c = 0; c < n; ++c) best[c] = acc[c] < best[c] ? acc[c] : best[c];
}

// out[c] = free[c] ? -scale * acc[c] : -inf; returns the max over free cells.
// Costs are >= 0, and non-negative floats order like their bit patterns, so
// the minimum cost is an integer min reduction, which vectorises without
// fast-math (a float max does not).
constexpr int32_t kInfBits = 0x7f800000;

FLOC_HOT_CLONES float Finish(const float* __restrict acc, const uint8_t* __restrict free, int n,
                             float scale, float* __restrict out) {
  int32_t best_bits = kInfBits;
  for (int c = 0; c < n; ++c) {
    out[c] = free[c] ? -scale * acc[c] : kNegInf;
    const int32_t b = free[c] ? std::bit_cast<int32_t>(acc[c]) : kInfBits;
    best_bits = b < best_bits ? b : best_bits;
  }
  return best_bits == kInfBits ? kNegInf : -scale * std::bit_cast<float>(best_bits);
}

}  // namespace

double LikelihoodOptions::RangeScale(int k) const {
  if (range_scale_samples <= 1) return 1.0;
  return std::exp(std::log(range_scale_max) * (2.0 * k / (range_scale_samples - 1) - 1.0));
}

std::vector<double> LikelihoodOptions::RangeScales() const {
  std::vector<double> out;
  for (int k = 0; k < std::max(1, range_scale_samples); ++k) out.push_back(RangeScale(k));
  return out;
}

absl::Status LikelihoodOptions::Validate() const {
  auto positive = [](double v, const char* name) -> absl::Status {
    if (!(v > 0) || !std::isfinite(v)) {
      return absl::InvalidArgumentError(absl::StrCat("LikelihoodOptions.", name, " must be > 0"));
    }
    return absl::OkStatus();
  };
  for (auto s : {positive(scale, "scale"), positive(f3loc_temperature, "f3loc_temperature"),
                 positive(truncation_m, "truncation_m"), positive(sigma_hit_m, "sigma_hit_m"),
                 positive(lambda_short, "lambda_short")}) {
    if (!s.ok()) return s;
  }
  if (!(short_ray_factor >= 0 && short_ray_factor <= 1)) {
    return absl::InvalidArgumentError("LikelihoodOptions.short_ray_factor must be in [0, 1]");
  }
  if (heading_samples < 1 || heading_samples > 8) {
    return absl::InvalidArgumentError("LikelihoodOptions.heading_samples must be in [1, 8]");
  }
  if (range_scale_samples < 1 || range_scale_samples > 9) {
    return absl::InvalidArgumentError("LikelihoodOptions.range_scale_samples must be in [1, 9]");
  }
  if (!(range_scale_max >= 1.0 && range_scale_max <= 2.0)) {
    return absl::InvalidArgumentError("LikelihoodOptions.range_scale_max must be in [1, 2]");
  }
  if (!(pass_through_penalty_m >= 0 && pass_through_penalty_m <= 10)) {
    return absl::InvalidArgumentError(
        "LikelihoodOptions.pass_through_penalty_m must be in [0, 10]");
  }
  // The range-scale search and the pass-through change each ray's arithmetic
  // cost, which f3loc mode and the beam mixture's table do not have.
  const bool arithmetic = mode != MatchMode::kF3Loc && cost != RobustCost::kBeamMixture;
  for (const auto& [on, field] :
       {std::pair{range_scale_samples > 1, "range_scale_samples > 1"},
        std::pair{pass_through_penalty_m > 0, "pass_through_penalty_m > 0"}}) {
    if (on && !arithmetic) {
      return absl::InvalidArgumentError(
          absl::StrCat("LikelihoodOptions.", field,
                       " needs general matching with an arithmetic cost (not f3loc mode, not "
                       "the beam mixture)"));
    }
  }
  if (!(z_hit >= 0 && z_short >= 0 && z_rand > 0)) {
    return absl::InvalidArgumentError(
        "LikelihoodOptions.z_hit, z_short must be >= 0 and z_rand > 0");
  }
  return absl::OkStatus();
}

namespace {

// A run of cells contiguous in the table and in a box's storage: within one
// row, or any run when the box spans whole rows.
struct Span {
  int64_t c0;  // flat table cell index of the first cell
  int len;
};

// The box cut into spans of at most kTile cells; with row_step > 1 only its
// rows y with (y - box.y0) % row_step == row_phase.
std::vector<Span> BoxSpans(const RayTable& table, const CellBox& box, int row_step = 1,
                           int row_phase = 0) {
  std::vector<Span> spans;
  const int64_t w = table.width();
  auto add_run = [&](int64_t begin, int64_t end) {
    for (int64_t c = begin; c < end; c += kTile) {
      spans.push_back({c, static_cast<int>(std::min<int64_t>(kTile, end - c))});
    }
  };
  if (box.x0 == 0 && box.width == w && row_step == 1) {
    add_run(box.y0 * w, (box.y0 + box.height) * w);
  } else {
    for (int y = box.y0 + row_phase; y < box.y0 + box.height; y += row_step) {
      add_run(y * w + box.x0, y * w + box.x0 + box.width);
    }
  }
  return spans;
}

// Index in a box's storage (one heading) of table cell c, which lies in it.
int64_t BoxIndex(const RayTable& table, const CellBox& box, int64_t c) {
  const int64_t w = table.width();
  return (c / w - box.y0) * box.width + (c % w - box.x0);
}

bool BoxInGrid(const RayTable& table, const CellBox& box) {
  return !box.empty() && box.x0 >= 0 && box.y0 >= 0 && box.x0 + box.width <= table.width() &&
         box.y0 + box.height <= table.height();
}

// Runs the matching kernel over every span of 'box' and every heading,
// handing each span's scores to 'sink(o, c0, len, cost, free, scale, state)'
// where c0 is the flat table index of the span's first cell, 'cost' holds the
// best (minimum) weighted cost per cell over heading samples (nullptr when
// the span has no free cell) and the log-likelihood is -scale * cost.
// 'State' is per-thread; the states are returned for the caller to combine.
template <typename State, typename Sink>
absl::StatusOr<std::vector<State>> ForEachTileRow(const RayTable& table, const Rays& rays,
                                                  const LikelihoodOptions& options,
                                                  const std::vector<Span>& spans, ThreadPool* pool,
                                                  Sink sink) {
  auto prepared = Prepare(table, rays, options);
  if (!prepared.ok()) return prepared.status();
  const RayTable* pass = options.pass_through_penalty_m > 0 ? table.pass_through() : nullptr;
  if (options.pass_through_penalty_m > 0 && pass == nullptr) {
    return absl::InvalidArgumentError(
        "LikelihoodOptions.pass_through_penalty_m > 0 needs a ray table with a pass-through "
        "layer (RayTable::AttachPassThrough)");
  }
  const float penalty_mm = static_cast<float>(options.pass_through_penalty_m * 1000.0);
  const int num_o = table.num_headings();
  const bool f3loc = options.mode == MatchMode::kF3Loc;
  // F3Loc: -sum |e| (m) / T; general: -scale * sum w rho (m), weights sum to 1.
  const float scale = static_cast<float>((f3loc ? 1.0 / options.f3loc_temperature : options.scale) *
                                         RayTable::kMetresPerUnit);
  const CostParams params{f3loc ? RobustCost::kL1 : options.cost,
                          static_cast<float>(options.truncation_m * 1000.0),
                          static_cast<float>(options.short_ray_factor)};
  const CostParams no_return_params = internal::NoReturnParams(params);
  const bool use_lut = !f3loc && options.cost == RobustCost::kBeamMixture;
  const uint8_t* free = table.free_mask().data();
  const int64_t num_tiles = static_cast<int64_t>(spans.size());
  const int samples = f3loc ? 1 : options.heading_samples;
  // Each heading sample is tried at every range scale (PreparedRay::scaled_*).
  const int range_scales = f3loc ? 1 : options.range_scale_samples;
  std::mutex states_mu;
  std::vector<State> states;
  ParallelFor(pool, num_tiles, 1, [&](int64_t t_begin, int64_t t_end) {
    // Scratch per thread, kept across calls: the rows are 295 KB at 36
    // headings, which malloc would map and the kernel zero-fill on every
    // call (every frame). Each is written before it is read.
    thread_local std::vector<float> acc, best_acc, rows, pass_rows;
    acc.resize(kTile);
    best_acc.resize(kTile);
    // The span's cells of every heading, decoded once (they are read once
    // per ray and sample) and kept in L2; the pass-through layer's alike.
    rows.resize(static_cast<size_t>(num_o) * kTile);
    if (pass != nullptr) pass_rows.resize(static_cast<size_t>(num_o) * kTile);
    State state;
    for (int64_t t = t_begin; t < t_end; ++t) {
      const int64_t c0 = spans[t].c0;
      const int len = spans[t].len;
      const bool any_free = std::any_of(free + c0, free + c0 + len, [](uint8_t f) { return f; });
      if (any_free) {
        for (int o = 0; o < num_o; ++o) {
          table.ReadRun(o, c0, len, rows.data() + static_cast<size_t>(o) * kTile);
          if (pass != nullptr) {
            pass->ReadRun(o, c0, len, pass_rows.data() + static_cast<size_t>(o) * kTile);
          }
        }
      }
      for (int o = 0; o < num_o; ++o) {
        if (!any_free) {
          sink(o, c0, len, nullptr, free + c0, scale, state);
          continue;
        }
        for (int sub = 0; sub < samples * range_scales; ++sub) {
          const int hs = sub / range_scales, ks = sub % range_scales;
          const double sub_offset = samples == 1 ? 0.0 : (hs + 0.5) / samples - 0.5;
          float* target = sub == 0 ? best_acc.data() : acc.data();
          std::fill(target, target + len, 0.0f);
          for (const PreparedRay& r : *prepared) {
            int bin = r.bin_offset;
            float frac = r.frac;
            if (samples > 1) {
              const double off = r.offset + sub_offset;
              bin = static_cast<int>(std::floor(off));
              frac = static_cast<float>(off - bin);
            }
            const int oa = ((o + bin) % num_o + num_o) % num_o;
            const int ob = (oa + 1) % num_o;
            const float* a = rows.data() + static_cast<size_t>(oa) * kTile;
            const float* b = rows.data() + static_cast<size_t>(ob) * kTile;
            if (use_lut) {
              AccumulateRayLut(a, b, len, frac, r.weight, r.lut.data(), target);
            } else if (pass != nullptr && !r.no_return) {
              // (A no-return ray is a bound on the first wall; nothing to pass.)
              AccumulateRayPass(a, b, pass_rows.data() + static_cast<size_t>(oa) * kTile,
                                pass_rows.data() + static_cast<size_t>(ob) * kTile, len, frac,
                                r.scaled_range_mm[ks], r.scaled_weight[ks], params, penalty_mm,
                                target);
            } else {
              AccumulateRay(a, b, len, frac, r.scaled_range_mm[ks], r.scaled_weight[ks],
                            r.no_return ? no_return_params : params, target);
            }
          }
          if (sub > 0) MinInto(acc.data(), len, best_acc.data());
        }
        sink(o, c0, len, best_acc.data(), free + c0, scale, state);
      }
    }
    std::lock_guard<std::mutex> lock(states_mu);
    states.push_back(std::move(state));
  });
  return states;
}

// An upper bound of the log-likelihood of any pose: costs are >= 0 except
// the beam model's, whose per-ray minimum the lookup tables give.
double LogLikelihoodBound(const RayTable& table, const Rays& rays,
                          const LikelihoodOptions& options) {
  if (options.mode == MatchMode::kF3Loc || options.cost != RobustCost::kBeamMixture) return 0.0;
  auto prepared = Prepare(table, rays, options);
  if (!prepared.ok()) return 0.0;
  double min_cost = 0;
  for (const PreparedRay& r : *prepared) {
    min_cost += r.weight * *std::min_element(r.lut.begin(), r.lut.end());
  }
  return -options.scale * RayTable::kMetresPerUnit * min_cost;
}

// out *= exp(-scale * cost - bound) over free cells (0 elsewhere); sums.
FLOC_HOT_CLONES void MultiplyLikelihood(const float* __restrict cost,
                                        const uint8_t* __restrict free, int n, float scale,
                                        float bound, float* __restrict bel, float* before,
                                        float* after, float* max_log) {
  float sb = 0, sa = 0;
  int32_t best_bits = kInfBits;
  for (int c = 0; c < n; ++c) {
    const float l = -scale * cost[c];
    const float v = bel[c];
    sb += v;
    const float nv = free[c] ? v * FastExp(l - bound) : 0.0f;
    bel[c] = nv;
    sa += nv;
    const int32_t b = free[c] ? std::bit_cast<int32_t>(cost[c]) : kInfBits;
    best_bits = b < best_bits ? b : best_bits;
  }
  *before = sb;
  *after = sa;
  *max_log = best_bits == kInfBits ? kNegInf : -scale * std::bit_cast<float>(best_bits);
}

}  // namespace

bool CostIsBounded(const LikelihoodOptions& options, double max_range_m) {
  if (options.mode == MatchMode::kF3Loc) {
    return 11.0 * max_range_m / options.f3loc_temperature < 60.0;  // up to 11 rays
  }
  if (options.cost == RobustCost::kTruncatedL1 || options.cost == RobustCost::kAsymmetric) {
    return options.scale * options.truncation_m < 60.0;
  }
  return false;
}

absl::Status ComputeLikelihood(const RayTable& table, const Rays& rays,
                               const LikelihoodOptions& options, LikelihoodVolume* out,
                               ThreadPool* pool) {
  if (auto s = options.Validate(); !s.ok()) return s;
  if (auto s = rays.Validate(); !s.ok()) return s;
  const int64_t n = table.num_cells();
  out->width = table.width();
  out->height = table.height();
  out->num_headings = table.num_headings();
  out->log_likelihood.resize(static_cast<size_t>(n) * table.num_headings());
  struct Best {
    float value = kNegInf;
    int64_t index = -1;
  };
  auto states = ForEachTileRow<Best>(
      table, rays, options, BoxSpans(table, table.grid()), pool,
      [&](int o, int64_t c0, int len, const float* cost, const uint8_t* free, float scale,
          Best& best) {
        float* dst = out->log_likelihood.data() + static_cast<size_t>(o) * n + c0;
        if (cost == nullptr) {
          std::fill(dst, dst + len, kNegInf);
          return;
        }
        const float m = Finish(cost, free, len, scale, dst);
        if (m > best.value) {
          best.value = m;
          best.index = static_cast<int64_t>(o) * n + c0 + (std::max_element(dst, dst + len) - dst);
        }
      });
  if (!states.ok()) return states.status();
  // Ties go to the smallest flat index, whichever thread found them.
  Best best;
  for (const Best& b : *states) {
    if (b.value > best.value ||
        (b.value == best.value && b.index >= 0 && (best.index < 0 || b.index < best.index))) {
      best = b;
    }
  }
  out->max_log_likelihood = best.value;
  out->argmax = best.index;
  return absl::OkStatus();
}

absl::StatusOr<FusedUpdateStats> MultiplyByLikelihood(const RayTable& table, const Rays& rays,
                                                      const LikelihoodOptions& options,
                                                      std::vector<float>* belief,
                                                      ThreadPool* pool) {
  if (belief->size() != static_cast<size_t>(table.num_cells()) * table.num_headings()) {
    return absl::InvalidArgumentError("belief does not match the ray table's grid");
  }
  return MultiplyByLikelihood(table, rays, options, table.grid(), belief->data(), pool);
}

absl::StatusOr<FusedUpdateStats> MultiplyByLikelihood(const RayTable& table, const Rays& rays,
                                                      const LikelihoodOptions& options,
                                                      const CellBox& box, float* belief,
                                                      ThreadPool* pool,
                                                      std::optional<double> log_bound) {
  if (auto s = options.Validate(); !s.ok()) return s;
  if (auto s = rays.Validate(); !s.ok()) return s;
  if (!BoxInGrid(table, box)) return absl::InvalidArgumentError("cell box outside the grid");
  const int64_t n = box.cells();
  const float bound =
      static_cast<float>(log_bound.value_or(LogLikelihoodBound(table, rays, options)));
  struct Sums {
    double before = 0, after = 0;
    float max_log = kNegInf;
  };
  auto states = ForEachTileRow<Sums>(
      table, rays, options, BoxSpans(table, box), pool,
      [&](int o, int64_t c0, int len, const float* cost, const uint8_t* free, float scale,
          Sums& sums) {
        float* bel = belief + static_cast<size_t>(o) * n + BoxIndex(table, box, c0);
        if (cost == nullptr) {  // no free cell in this span
          std::fill(bel, bel + len, 0.0f);
          return;
        }
        float b, a, m;
        MultiplyLikelihood(cost, free, len, scale, bound, bel, &b, &a, &m);
        sums.before += b;
        sums.after += a;
        sums.max_log = std::max(sums.max_log, m);
      });
  if (!states.ok()) return states.status();
  FusedUpdateStats stats;
  stats.log_bound = bound;
  for (const Sums& s : *states) {
    stats.mass_before += s.before;
    stats.mass_after += s.after;
    stats.max_log_likelihood = std::max<double>(stats.max_log_likelihood, s.max_log);
  }
  return stats;
}

namespace {

// exp(-scale * cost - bound) over free cells into out (0 elsewhere); returns
// the sum.
FLOC_HOT_CLONES double ExpCosts(const float* __restrict cost, const uint8_t* __restrict free, int n,
                                float scale, float bound, float* __restrict out) {
  float s = 0;
  for (int c = 0; c < n; ++c) {
    out[c] = free[c] ? FastExp(-scale * cost[c] - bound) : 0.0f;
    s += out[c];
  }
  return s;
}

// The least cost over free cells, as int bits (costs are >= 0, so their bit
// patterns order like them); kInfBits when no cell is free.
FLOC_HOT_CLONES int32_t MinFreeCostBits(const float* __restrict cost,
                                        const uint8_t* __restrict free, int n) {
  int32_t best = kInfBits;
  for (int c = 0; c < n; ++c) {
    const int32_t b = free[c] ? std::bit_cast<int32_t>(cost[c]) : kInfBits;
    best = b < best ? b : best;
  }
  return best;
}

// best[c] = min(best[c], cost[c]) over free cells, costs as int bits (they
// are >= 0, so their bit patterns order like them; kInfBits: none yet).
FLOC_HOT_CLONES void MinFreeCostInto(const float* __restrict cost, const uint8_t* __restrict free,
                                     int n, int32_t* __restrict best) {
  for (int c = 0; c < n; ++c) {
    const int32_t b = free[c] ? std::bit_cast<int32_t>(cost[c]) : kInfBits;
    best[c] = b < best[c] ? b : best[c];
  }
}

}  // namespace

absl::StatusOr<FusedUpdateStats> MultiplyByPooledLikelihood(const RayTable& table, int factor,
                                                            const Rays& rays,
                                                            const LikelihoodOptions& options,
                                                            float* belief, ThreadPool* pool,
                                                            std::optional<double> log_bound) {
  if (auto s = options.Validate(); !s.ok()) return s;
  if (auto s = rays.Validate(); !s.ok()) return s;
  if (factor < 1) return absl::InvalidArgumentError("pooling factor must be >= 1");
  // Everything that can reject the rays is checked before the belief changes.
  if (auto prepared = Prepare(table, rays, options); !prepared.ok()) return prepared.status();
  const int w = table.width(), h = table.height();
  const int cw = (w + factor - 1) / factor, ch = (h + factor - 1) / factor;
  const int64_t cn = int64_t{cw} * ch;
  const int num_o = table.num_headings();
  const float bound =
      static_cast<float>(log_bound.value_or(LogLikelihoodBound(table, rays, options)));
  // log L = -cost_scale * cost, as ForEachTileRow scores it.
  const float cost_scale = static_cast<float>(
      (options.mode == MatchMode::kF3Loc ? 1.0 / options.f3loc_temperature : options.scale) *
      RayTable::kMetresPerUnit);
  // Per block row, so that the sums do not depend on how rows were split.
  std::vector<double> before(ch, 0.0), after(ch, 0.0);
  std::vector<float> max_log(ch, kNegInf);
  std::vector<absl::Status> errors(ch);
  struct Band {};
  ParallelFor(pool, ch, 1, [&](int64_t yb, int64_t ye) {
    // Per heading, the least cost (as int bits) of each column of the band,
    // then of each block.
    std::vector<int32_t> column_best(static_cast<size_t>(num_o) * w);
    std::vector<int32_t> best_cost(static_cast<size_t>(num_o) * cw);
    for (int64_t by = yb; by < ye; ++by) {
      std::fill(column_best.begin(), column_best.end(), kInfBits);
      const int y0 = static_cast<int>(by) * factor;
      const CellBox band{0, y0, w, std::min(factor, h - y0)};
      auto states = ForEachTileRow<Band>(
          table, rays, options, BoxSpans(table, band), nullptr,
          [&](int o, int64_t c0, int len, const float* cost, const uint8_t* free, float, Band&) {
            if (cost == nullptr) return;
            // The least cost of each column's free cells over the band's
            // rows (L is monotone in the cost). A span may run over several
            // table rows of the band: row piece by row piece.
            int32_t* col = column_best.data() + static_cast<size_t>(o) * w;
            for (int c = 0; c < len;) {
              const int x = static_cast<int>((c0 + c) % w);
              const int n = std::min(len - c, w - x);
              MinFreeCostInto(cost + c, free + c, n, col + x);
              c += n;
            }
          });
      if (!states.ok()) {
        errors[by] = states.status();
        continue;
      }
      for (int o = 0; o < num_o; ++o) {
        const int32_t* col = column_best.data() + static_cast<size_t>(o) * w;
        int32_t* blk = best_cost.data() + static_cast<size_t>(o) * cw;
        for (int bx = 0; bx < cw; ++bx) {
          const int32_t* first = col + bx * factor;
          blk[bx] = *std::min_element(first, col + std::min(w, (bx + 1) * factor));
        }
      }
      const int32_t least = *std::min_element(best_cost.begin(), best_cost.end());
      if (least != kInfBits) max_log[by] = -cost_scale * std::bit_cast<float>(least);
      double sb = 0, sa = 0;
      for (int o = 0; o < num_o; ++o) {
        float* bel = belief + static_cast<size_t>(o) * cn + by * cw;
        const int32_t* m = best_cost.data() + static_cast<size_t>(o) * cw;
        for (int x = 0; x < cw; ++x) {
          sb += bel[x];
          bel[x] = m[x] == kInfBits
                       ? 0.0f
                       : bel[x] * FastExp(-cost_scale * std::bit_cast<float>(m[x]) - bound);
          sa += bel[x];
        }
      }
      before[by] = sb, after[by] = sa;
    }
  });
  for (const absl::Status& e : errors) {
    if (!e.ok()) return e;
  }
  FusedUpdateStats stats;
  stats.log_bound = bound;
  for (int by = 0; by < ch; ++by) {
    stats.mass_before += before[by];
    stats.mass_after += after[by];
    stats.max_log_likelihood = std::max<double>(stats.max_log_likelihood, max_log[by]);
  }
  return stats;
}

absl::StatusOr<LikelihoodSummary> SummarizeLikelihood(const RayTable& table, const Rays& rays,
                                                      const LikelihoodOptions& options,
                                                      const CellBox& region, const CellBox& exclude,
                                                      ThreadPool* pool, int row_step, int row_phase,
                                                      std::optional<double> log_bound) {
  if (auto s = options.Validate(); !s.ok()) return s;
  if (auto s = rays.Validate(); !s.ok()) return s;
  if (!BoxInGrid(table, region)) return absl::InvalidArgumentError("region outside the grid");
  if (row_step < 1 || row_phase < 0 || row_phase >= row_step) {
    return absl::InvalidArgumentError("row_step must be >= 1 and row_phase in [0, row_step)");
  }
  const float bound =
      static_cast<float>(log_bound.value_or(LogLikelihoodBound(table, rays, options)));
  const int64_t w = table.width();
  struct Sums {
    double outside = 0;
    float max_log = kNegInf;
    std::vector<float> lik;
  };
  auto states = ForEachTileRow<Sums>(
      table, rays, options, BoxSpans(table, region, row_step, row_phase), pool,
      [&](int, int64_t c0, int len, const float* cost, const uint8_t* free, float scale,
          Sums& sums) {
        if (cost == nullptr) return;
        sums.lik.resize(kTile);
        const int32_t best_bits = MinFreeCostBits(cost, free, len);
        if (best_bits != kInfBits) {
          sums.max_log = std::max(sums.max_log, -scale * std::bit_cast<float>(best_bits));
        }
        double total = ExpCosts(cost, free, len, scale, bound, sums.lik.data());
        // Take out the part of the span inside 'exclude', row by row.
        for (int64_t y = c0 / w; y <= (c0 + len - 1) / w; ++y) {
          if (exclude.empty() || y < exclude.y0 || y >= exclude.y0 + exclude.height) continue;
          const int64_t b = std::max(c0, y * w + exclude.x0);
          const int64_t e = std::min(c0 + len, y * w + exclude.x0 + exclude.width);
          for (int64_t c = b; c < e; ++c) total -= sums.lik[c - c0];
        }
        sums.outside += std::max(0.0, total);
      });
  if (!states.ok()) return states.status();
  LikelihoodSummary summary;
  summary.log_bound = bound;
  for (const Sums& s : *states) {
    summary.outside_sum += s.outside;
    summary.max_log_likelihood = std::max<double>(summary.max_log_likelihood, s.max_log);
  }
  return summary;
}

}  // namespace floc::core
