#include "core/observation.h"

#include <algorithm>
#include <cmath>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "core/geometry.h"

namespace floc::core {

absl::Status PinholeIntrinsics::Validate() const {
  if (width <= 0 || height <= 0 || width > 16384 || height > 16384) {
    return absl::InvalidArgumentError(
        absl::StrCat("intrinsics width/height must be in [1, 16384], got ", width, "x", height));
  }
  for (double v : {fx, fy, cx, cy}) {
    if (!std::isfinite(v)) return absl::InvalidArgumentError("intrinsics must be finite");
  }
  if (fx <= 0 || fy <= 0) return absl::InvalidArgumentError("intrinsics fx and fy must be > 0");
  if (cx < 0 || cx > width || cy < 0 || cy > height) {
    return absl::InvalidArgumentError("intrinsics principal point must lie inside the image");
  }
  const double hfov = horizontal_fov();
  if (hfov < 20.0 * kPi / 180.0 || hfov > 170.0 * kPi / 180.0) {
    return absl::InvalidArgumentError(absl::StrCat(
        "horizontal field of view must be in [20, 170] degrees, got ", hfov * 180.0 / kPi));
  }
  return absl::OkStatus();
}

double PinholeIntrinsics::horizontal_fov() const {
  return std::atan(cx / fx) + std::atan((width - cx) / fx);
}

PinholeIntrinsics PinholeIntrinsics::FromHorizontalFov(int width, int height, double hfov_rad) {
  PinholeIntrinsics k;
  k.width = width;
  k.height = height;
  k.fx = k.fy = 0.5 * width / std::tan(0.5 * hfov_rad);
  k.cx = 0.5 * width;
  k.cy = 0.5 * height;
  return k;
}

Rays SubsampleRays(const Rays& rays, size_t max_rays) {
  std::vector<size_t> usable;
  usable.reserve(rays.size());
  for (size_t k = 0; k < rays.size(); ++k) {
    if (rays.is_valid(k) && rays.weight(k) > 0) usable.push_back(k);
  }
  if (usable.size() > max_rays) {
    std::stable_sort(usable.begin(), usable.end(),
                     [&](size_t a, size_t b) { return rays.bearings[a] < rays.bearings[b]; });
    std::vector<size_t> kept(max_rays);
    for (size_t i = 0; i < max_rays; ++i) {
      kept[i] = usable[static_cast<size_t>((i + 0.5) * usable.size() / max_rays)];
    }
    usable = std::move(kept);
  }
  Rays out;
  for (size_t k : usable) {
    out.bearings.push_back(rays.bearings[k]);
    out.ranges.push_back(rays.ranges[k]);
    if (!rays.weights.empty()) out.weights.push_back(rays.weights[k]);
    if (!rays.no_return.empty()) out.no_return.push_back(rays.no_return[k]);
  }
  return out;
}

absl::Status Rays::Validate() const {
  const size_t n = bearings.size();
  if (n == 0) return absl::InvalidArgumentError("rays: no rays");
  if (ranges.size() != n) {
    return absl::InvalidArgumentError(
        absl::StrCat("rays: ", n, " bearings but ", ranges.size(), " ranges"));
  }
  if (!weights.empty() && weights.size() != n) {
    return absl::InvalidArgumentError("rays: weights must be empty or one per ray");
  }
  if (!valid.empty() && valid.size() != n) {
    return absl::InvalidArgumentError("rays: valid must be empty or one per ray");
  }
  if (!no_return.empty() && no_return.size() != n) {
    return absl::InvalidArgumentError("rays: no_return must be empty or one per ray");
  }
  size_t num_valid = 0;
  for (size_t k = 0; k < n; ++k) {
    if (!std::isfinite(bearings[k]) || bearings[k] <= -kPi || bearings[k] >= kPi) {
      return absl::InvalidArgumentError(
          absl::StrCat("rays: bearing ", k, " must be finite and in (-pi, pi)"));
    }
    if (!weights.empty() && (!std::isfinite(weights[k]) || weights[k] < 0)) {
      return absl::InvalidArgumentError(absl::StrCat("rays: weight ", k, " must be finite, >= 0"));
    }
    if (!is_valid(k)) continue;
    if (!std::isfinite(ranges[k]) || ranges[k] < 0) {
      return absl::InvalidArgumentError(
          absl::StrCat("rays: range ", k, " must be finite and >= 0 metres"));
    }
    if (weight(k) > 0) ++num_valid;
  }
  if (num_valid == 0) return absl::InvalidArgumentError("rays: no valid ray with positive weight");
  return absl::OkStatus();
}

std::vector<double> EquiangularBearings(int n, double spacing_rad) {
  std::vector<double> b(std::max(n, 0));
  for (int k = 0; k < n; ++k) b[k] = (k - 0.5 * (n - 1)) * spacing_rad;
  return b;
}

std::vector<double> ColumnBearings(const PinholeIntrinsics& k, int n) {
  std::vector<double> b(std::max(n, 0));
  for (int i = 0; i < n; ++i) {
    const double u = (i + 0.5) * k.width / n;
    b[i] = -std::atan((u - k.cx) / k.fx);  // image right is negative bearing
  }
  return b;
}

absl::StatusOr<Rays> RaysFromColumnDepths(const std::vector<double>& depths,
                                          const PinholeIntrinsics& k,
                                          const std::vector<double>& bearings) {
  if (auto s = k.Validate(); !s.ok()) return s;
  const int n = static_cast<int>(depths.size());
  if (n < 2) return absl::InvalidArgumentError("need at least 2 column depths");
  if (bearings.empty()) return absl::InvalidArgumentError("no bearings requested");
  Rays rays;
  rays.bearings = bearings;
  rays.ranges.assign(bearings.size(), 0.0);
  rays.valid.assign(bearings.size(), 0);
  for (size_t r = 0; r < bearings.size(); ++r) {
    const double b = bearings[r];
    if (!std::isfinite(b) || std::abs(b) >= 0.5 * kPi) continue;
    const double u = k.cx - k.fx * std::tan(b);  // image x of the bearing
    const double q = u * n / k.width - 0.5;      // fractional column index
    if (q < -1e-9 || q > n - 1 + 1e-9) continue;
    const int i0 = std::clamp(static_cast<int>(std::floor(q)), 0, n - 2);
    const double w = std::clamp(q - i0, 0.0, 1.0);
    const double d0 = depths[i0], d1 = depths[i0 + 1];
    if (!(d0 > 0) || !(d1 > 0) || !std::isfinite(d0) || !std::isfinite(d1)) continue;
    rays.ranges[r] = ((1 - w) * d0 + w * d1) / std::cos(b);
    rays.valid[r] = 1;
  }
  return rays;
}

std::vector<double> DefaultMatchingBearings(const PinholeIntrinsics& k, double spacing_rad) {
  // Usable half-angle: the narrower side of the image less a degree, so that
  // the outermost ray still falls between column centres of a 40-column
  // prediction (Gibson's 106-degree camera keeps F3Loc's +-50 degrees).
  const double half =
      std::min(std::atan(k.cx / k.fx), std::atan((k.width - k.cx) / k.fx)) - kPi / 180.0;
  double spacing = spacing_rad;
  int n = 2 * static_cast<int>(std::floor(half / spacing)) + 1;
  if (n < 3) {
    n = 3;
    spacing = half / 1.5;
  }
  return EquiangularBearings(n, spacing);
}

}  // namespace floc::core
