#include "core/plane_sweep.h"

#include <algorithm>
#include <cmath>

#include "absl/strings/str_cat.h"

namespace floc::core {

namespace {

// One source pose's constants, in the float32 the training graph uses.
struct SweepPose {
  explicit SweepPose(const Pose2& src)
      : tx(static_cast<float>(src.x)),
        ty(static_cast<float>(src.y)),
        c(std::cos(static_cast<float>(src.yaw))),
        s(std::sin(static_cast<float>(src.yaw))) {}
  float tx, ty, c, s;
};

// Row 'd' (one depth hypothesis) of SweepCoordinates into p[0..W) and
// v[0..W), which the caller has zeroed.
void SweepRow(std::span<const float> xn, const SweepPose& sp, float d, float* p, float* v) {
  const int w = static_cast<int>(xn.size());
  const float x0 = xn[0];
  const float dx = (xn[w - 1] - xn[0]) / static_cast<float>(w - 1);
  const float last = static_cast<float>(w - 1);
  for (int k = 0; k < w; ++k) {
    const float px = d;
    const float py = -d * xn[k];
    const float qx = sp.c * (px - sp.tx) + sp.s * (py - sp.ty);
    const float qy = -sp.s * (px - sp.tx) + sp.c * (py - sp.ty);
    if (!(qx > 0.01f)) continue;
    const float xs = -qy / qx;
    const float q = (xs - x0) / dx;
    if (q >= 0.0f && q <= last) {
      p[k] = q;
      v[k] = 1.0f;
    }
  }
}

}  // namespace

// The arithmetic follows multiview.py in float32, operation by operation, so
// that the cost volume matches the training graph's (this file is compiled
// without -fassociative-math, see CMakeLists.txt).
void SweepCoordinates(std::span<const float> xn, const Pose2& src, std::span<const double> depths,
                      std::vector<float>* pos, std::vector<float>* valid) {
  const int w = static_cast<int>(xn.size());
  const int nd = static_cast<int>(depths.size());
  pos->assign(static_cast<size_t>(nd) * w, 0.0f);
  valid->assign(static_cast<size_t>(nd) * w, 0.0f);
  const SweepPose sp(src);
  for (int di = 0; di < nd; ++di) {
    const size_t row = static_cast<size_t>(di) * w;
    SweepRow(xn, sp, static_cast<float>(depths[di]), pos->data() + row, valid->data() + row);
  }
}

absl::Status PlaneSweepCost(std::span<const float> reference,
                            std::span<const std::span<const float>> sources,
                            std::span<const Pose2> source_poses, int channels,
                            std::span<const float> xn, std::span<const double> depths,
                            std::vector<float>* cost) {
  const int w = static_cast<int>(xn.size());
  const int nd = static_cast<int>(depths.size());
  const size_t cw = static_cast<size_t>(channels) * w;
  if (channels < 1 || w < 2 || nd < 1) {
    return absl::InvalidArgumentError(
        absl::StrCat("plane sweep needs >= 1 channel, >= 2 columns "
                     "and >= 1 depth, got ",
                     channels, ", ", w, ", ", nd));
  }
  if (reference.size() != cw) {
    return absl::InvalidArgumentError(absl::StrCat("reference features have ", reference.size(),
                                                   " values, expected ", channels, " x ", w));
  }
  if (sources.empty() || sources.size() != source_poses.size()) {
    return absl::InvalidArgumentError(
        absl::StrCat("plane sweep needs one pose per source and at "
                     "least one source, got ",
                     sources.size(), " sources and ", source_poses.size(), " poses"));
  }
  for (size_t i = 0; i < sources.size(); ++i) {
    if (sources[i].size() != cw) {
      return absl::InvalidArgumentError(absl::StrCat("source ", i, " features have ",
                                                     sources[i].size(), " values, expected ",
                                                     channels, " x ", w));
    }
    if (!source_poses[i].IsFinite()) {
      return absl::InvalidArgumentError(absl::StrCat("source ", i, " pose is not finite"));
    }
  }
  // One depth row at a time: each source's sampling positions for the row,
  // then, column by column, every channel's variance. The features are first
  // transposed to column-major (W x C) so that the interpolation of one
  // sampled column is a contiguous run of C floats, which the compiler
  // vectorises across channels (the channel-major layout needed a gather per
  // value). Per cell the sums still run in the training graph's order (the
  // reference, then the sources in order), and the only large buffer is
  // 'cost' itself, which a caller can reuse from call to call (a fresh
  // multi-megabyte buffer per frame costs page faults that dominated the
  // first frames of every worker thread).
  const size_t plane = static_cast<size_t>(nd) * w;
  const size_t ns = sources.size();
  const size_t nc = static_cast<size_t>(channels);
  cost->resize((nc + 1) * plane);
  std::vector<SweepPose> sweep_poses;
  for (const Pose2& p : source_poses) sweep_poses.emplace_back(p);
  // ref_t[k * C + c]; src_t[(s * W + k) * C + c].
  std::vector<float> ref_t(cw), src_t(ns * cw);
  auto transpose = [&](const float* in, float* out) {
    for (size_t c = 0; c < nc; ++c) {
      for (int k = 0; k < w; ++k) out[k * nc + c] = in[c * w + k];
    }
  };
  transpose(reference.data(), ref_t.data());
  for (size_t si = 0; si < ns; ++si) transpose(sources[si].data(), src_t.data() + si * cw);
  std::vector<float> pos(ns * w), valid(ns * w), frac(ns * w), count(w);
  std::vector<int> lo(ns * w), hi(ns * w);
  std::vector<float> t(nc), t2(nc), row_out(cw);  // row_out[k * C + c]
  const float n = static_cast<float>(ns);
  for (int di = 0; di < nd; ++di) {
    const size_t row = static_cast<size_t>(di) * w;
    std::fill(pos.begin(), pos.end(), 0.0f);
    std::fill(valid.begin(), valid.end(), 0.0f);
    std::fill(count.begin(), count.end(), 1.0f);
    for (size_t si = 0; si < ns; ++si) {
      float* p = pos.data() + si * w;
      float* v = valid.data() + si * w;
      SweepRow(xn, sweep_poses[si], static_cast<float>(depths[di]), p, v);
      for (int k = 0; k < w; ++k) {
        const float fl = std::clamp(std::floor(p[k]), 0.0f, static_cast<float>(w - 1));
        lo[si * w + k] = static_cast<int>(fl);
        hi[si * w + k] = std::min(lo[si * w + k] + 1, w - 1);
        frac[si * w + k] = p[k] - fl;
        count[k] = count[k] + v[k];
      }
    }
    for (int k = 0; k < w; ++k) {
      const float* r = ref_t.data() + k * nc;
      float* tk = t.data();
      float* t2k = t2.data();
      for (size_t c = 0; c < nc; ++c) {
        tk[c] = r[c];
        t2k[c] = r[c] * r[c];
      }
      for (size_t si = 0; si < ns; ++si) {
        const size_t at = si * w + k;
        const float* fl = src_t.data() + si * cw + static_cast<size_t>(lo[at]) * nc;
        const float* fh = src_t.data() + si * cw + static_cast<size_t>(hi[at]) * nc;
        const float fr = frac[at], keep = 1.0f - fr, v = valid[at];
        for (size_t c = 0; c < nc; ++c) {
          const float x = (fl[c] * keep + fh[c] * fr) * v;
          tk[c] = tk[c] + x;
          t2k[c] = t2k[c] + x * x;
        }
      }
      float* out = row_out.data() + k * nc;
      const float cnt = count[k];
      for (size_t c = 0; c < nc; ++c) {
        const float mean = tk[c] / cnt;
        out[c] = std::max(t2k[c] / cnt - mean * mean, 0.0f);
      }
    }
    for (size_t c = 0; c < nc; ++c) {
      float* out = cost->data() + c * plane + row;
      for (int k = 0; k < w; ++k) out[k] = row_out[k * nc + c];
    }
    float* frac_out = cost->data() + nc * plane + row;
    for (int k = 0; k < w; ++k) frac_out[k] = (count[k] - 1.0f) / n;
  }
  return absl::OkStatus();
}

std::vector<float> ColumnXn(double fx, double cx, int width, int columns) {
  std::vector<float> xn(columns);
  for (int k = 0; k < columns; ++k) {
    const double u = (k + 0.5) * width / columns;
    xn[k] = static_cast<float>((u - cx) / fx);
  }
  return xn;
}

std::vector<float> ResizeColumns(std::span<const float> prob, int depths, int columns_in,
                                 int columns_out) {
  std::vector<float> out(static_cast<size_t>(depths) * columns_out);
  for (int k = 0; k < columns_out; ++k) {
    const double p = std::clamp((k + 0.5) * columns_in / columns_out - 0.5, 0.0,
                                static_cast<double>(columns_in - 1));
    const int lo = std::min(static_cast<int>(std::floor(p)), columns_in - 1);
    const int hi = std::min(lo + 1, columns_in - 1);
    const float t = static_cast<float>(p - lo);
    for (int d = 0; d < depths; ++d) {
      const float* row = prob.data() + static_cast<size_t>(d) * columns_in;
      out[static_cast<size_t>(d) * columns_out + k] = row[lo] * (1.0f - t) + row[hi] * t;
    }
  }
  return out;
}

}  // namespace floc::core
