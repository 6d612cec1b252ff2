#include "core/plane_sweep.h"

#include <algorithm>
#include <cmath>

#include "absl/strings/str_cat.h"

namespace floc::core {

// The arithmetic follows multiview.py in float32, operation by operation, so
// that the cost volume matches the training graph's (this file is compiled
// without -fassociative-math, see CMakeLists.txt).
void SweepCoordinates(std::span<const float> xn, const Pose2& src, std::span<const double> depths,
                      std::vector<float>* pos, std::vector<float>* valid) {
  const int w = static_cast<int>(xn.size());
  const int nd = static_cast<int>(depths.size());
  pos->assign(static_cast<size_t>(nd) * w, 0.0f);
  valid->assign(static_cast<size_t>(nd) * w, 0.0f);
  const float tx = static_cast<float>(src.x), ty = static_cast<float>(src.y);
  const float yaw = static_cast<float>(src.yaw);
  const float c = std::cos(yaw), s = std::sin(yaw);
  const float x0 = xn[0];
  const float dx = (xn[w - 1] - xn[0]) / static_cast<float>(w - 1);
  const float last = static_cast<float>(w - 1);
  for (int di = 0; di < nd; ++di) {
    const float d = static_cast<float>(depths[di]);
    float* p = pos->data() + static_cast<size_t>(di) * w;
    float* v = valid->data() + static_cast<size_t>(di) * w;
    for (int k = 0; k < w; ++k) {
      const float px = d;
      const float py = -d * xn[k];
      const float qx = c * (px - tx) + s * (py - ty);
      const float qy = -s * (px - tx) + c * (py - ty);
      if (!(qx > 0.01f)) continue;
      const float xs = -qy / qx;
      const float q = (xs - x0) / dx;
      if (q >= 0.0f && q <= last) {
        p[k] = q;
        v[k] = 1.0f;
      }
    }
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
  const size_t plane = static_cast<size_t>(nd) * w;
  std::vector<float> total(static_cast<size_t>(channels) * plane);
  std::vector<float> total_sq(total.size());
  std::vector<float> count(plane, 1.0f);
  for (int c = 0; c < channels; ++c) {
    const float* r = reference.data() + static_cast<size_t>(c) * w;
    for (int di = 0; di < nd; ++di) {
      float* t = total.data() + c * plane + static_cast<size_t>(di) * w;
      float* t2 = total_sq.data() + c * plane + static_cast<size_t>(di) * w;
      for (int k = 0; k < w; ++k) {
        t[k] = r[k];
        t2[k] = r[k] * r[k];
      }
    }
  }
  std::vector<float> pos, valid;
  std::vector<int> lo(plane), hi(plane);
  std::vector<float> frac(plane);
  for (size_t si = 0; si < sources.size(); ++si) {
    SweepCoordinates(xn, source_poses[si], depths, &pos, &valid);
    for (size_t i = 0; i < plane; ++i) {
      const float fl = std::clamp(std::floor(pos[i]), 0.0f, static_cast<float>(w - 1));
      lo[i] = static_cast<int>(fl);
      hi[i] = std::min(lo[i] + 1, w - 1);
      frac[i] = pos[i] - fl;
      count[i] = count[i] + valid[i];
    }
    for (int c = 0; c < channels; ++c) {
      const float* f = sources[si].data() + static_cast<size_t>(c) * w;
      float* t = total.data() + c * plane;
      float* t2 = total_sq.data() + c * plane;
      for (size_t i = 0; i < plane; ++i) {
        const float v = (f[lo[i]] * (1.0f - frac[i]) + f[hi[i]] * frac[i]) * valid[i];
        t[i] = t[i] + v;
        t2[i] = t2[i] + v * v;
      }
    }
  }
  cost->resize(static_cast<size_t>(channels + 1) * plane);
  for (int c = 0; c < channels; ++c) {
    const float* t = total.data() + c * plane;
    const float* t2 = total_sq.data() + c * plane;
    float* out = cost->data() + c * plane;
    for (size_t i = 0; i < plane; ++i) {
      const float mean = t[i] / count[i];
      out[i] = std::max(t2[i] / count[i] - mean * mean, 0.0f);
    }
  }
  float* frac_out = cost->data() + static_cast<size_t>(channels) * plane;
  const float n = static_cast<float>(sources.size());
  for (size_t i = 0; i < plane; ++i) frac_out[i] = (count[i] - 1.0f) / n;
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
