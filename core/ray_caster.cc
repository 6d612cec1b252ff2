// Why sphere tracing: F3Loc casts every ray pixel by pixel (hours for a
// 50 m map). Here a ray advances by the clearance the EDT guarantees,
// EDT - sqrt(2) pixels (the start point and the nearest occupied square can
// each be sqrt(2)/2 from their pixel centres), so open space costs a handful
// of steps; within ~2.4 pixels of a wall it switches to Amanatides-Woo
// traversal, which finds exactly the pixel a brute-force caster finds.
#include "core/ray_caster.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "core/pixel_traversal.h"

namespace floc::core {

absl::StatusOr<RayCaster> RayCaster::Create(const Floorplan& floorplan) {
  RayCaster c;
  c.width_ = floorplan.width();
  c.height_ = floorplan.height();
  c.resolution_ = floorplan.resolution();
  c.occupied_.resize(static_cast<size_t>(c.width_) * c.height_);
  // Padded binary image: 0 = occupied or border, 255 = passable.
  cv::Mat passable(c.height_ + 2, c.width_ + 2, CV_8U, cv::Scalar(0));
  for (int iy = 0; iy < c.height_; ++iy) {
    uint8_t* row = passable.ptr<uint8_t>(iy + 1);
    for (int ix = 0; ix < c.width_; ++ix) {
      const bool occ = floorplan.at(ix, iy) == Occupancy::kOccupied;
      c.occupied_[static_cast<size_t>(iy) * c.width_ + ix] = occ;
      row[ix + 1] = occ ? 0 : 255;
    }
  }
  try {
    cv::distanceTransform(passable, c.edt_, cv::DIST_L2, cv::DIST_MASK_PRECISE, CV_32F);
  } catch (const cv::Exception& e) {
    return absl::InternalError(absl::StrCat("distance transform failed: ", e.what()));
  }
  return c;
}

Eigen::Vector2d RayCaster::UnitDirection(double heading) {
  const double c = std::cos(heading), s = std::sin(heading);
  return {std::abs(c) < 1e-12 ? 0.0 : c, std::abs(s) < 1e-12 ? 0.0 : s};
}

double RayCaster::Cast(const Eigen::Vector2d& p, double heading, double max_range_m) const {
  const Eigen::Vector2d d = UnitDirection(heading);
  return CastDirection(p, d.x(), d.y(), max_range_m);
}

bool RayCaster::Step(double px, double py, double dx, double dy, double max_range_m, double max_t,
                     double* t, double* range_m) const {
  constexpr double kMargin = 1.41421356237309515;
  if (!(*t < max_t)) {
    *range_m = max_range_m;  // exactly, not max_t * resolution_
    return true;
  }
  const double qx = px + *t * dx, qy = py + *t * dy;
  const int ix = static_cast<int>(std::floor(qx)), iy = static_cast<int>(std::floor(qy));
  if (ix < 0 || iy < 0 || ix >= width_ || iy >= height_) {
    *range_m = *t * resolution_;
    return true;
  }
  const double clearance = edt_.at<float>(iy + 1, ix + 1) - kMargin;
  if (clearance >= 1.0) {
    *t += clearance;
    return false;
  }
  // Four pixels after the start lie at least (4 - 2) / sqrt(2) pixels
  // along the ray, so each round of exact traversal makes progress.
  double resume = 0.0;
  const double hit = TraversePixels(
      qx, qy, dx, dy, max_t - *t, /*max_cells=*/4, [this](int x, int y) { return Occupied(x, y); },
      &resume);
  if (hit >= 0.0) {
    *range_m = std::min(max_t, *t + hit) * resolution_;
    return true;
  }
  *t += resume;
  return false;
}

double RayCaster::CastDirection(const Eigen::Vector2d& p, double dx, double dy,
                                double max_range_m) const {
  const double px = p.x() / resolution_, py = p.y() / resolution_;
  const double max_t = max_range_m / resolution_;
  double t = 0.0, range = 0.0;
  while (!Step(px, py, dx, dy, max_range_m, max_t, &t, &range)) {
  }
  return range;
}

void RayCaster::CastMany(const Eigen::Vector2d& p, const double* headings, int n,
                         double max_range_m, double* out) const {
  constexpr int kLanes = 8;
  for (int base = 0; base < n; base += kLanes) {
    const int m = std::min(kLanes, n - base);
    double dx[kLanes], dy[kLanes];
    for (int i = 0; i < m; ++i) {
      const Eigen::Vector2d d = UnitDirection(headings[base + i]);
      dx[i] = d.x();
      dy[i] = d.y();
    }
    CastManyDirections(p, dx, dy, m, max_range_m, out + base);
  }
}

void RayCaster::CastManyDirections(const Eigen::Vector2d& p, const double* dx, const double* dy,
                                   int n, double max_range_m, double* out) const {
  constexpr int kLanes = 8;
  const double px = p.x() / resolution_, py = p.y() / resolution_;
  const double max_t = max_range_m / resolution_;
  for (int base = 0; base < n; base += kLanes) {
    const int m = std::min(kLanes, n - base);
    double t[kLanes];
    bool done[kLanes];
    for (int i = 0; i < m; ++i) {
      t[i] = 0.0;
      done[i] = false;
    }
    for (int left = m; left > 0;) {
      for (int i = 0; i < m; ++i) {
        if (done[i]) continue;
        if (Step(px, py, dx[base + i], dy[base + i], max_range_m, max_t, &t[i], &out[base + i])) {
          done[i] = true;
          --left;
        }
      }
    }
  }
}

}  // namespace floc::core
