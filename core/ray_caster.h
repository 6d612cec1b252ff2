// Fast exact ray casting on a floorplan: sphere tracing over a Euclidean
// distance transform, finished by pixel traversal (see ray_caster.cc).
//
// Frames: map frame of the floorplan (metres, x right, y up, yaw CCW from
// +x). A ray's distance is where it enters its first occupied pixel; the map
// border counts as a wall; unknown pixels are passable.
// Thread-safety: immutable after construction; Cast is safe to call
// concurrently.
#ifndef FLOC_CORE_RAY_CASTER_H_
#define FLOC_CORE_RAY_CASTER_H_

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>
#include <vector>

#include "absl/status/statusor.h"
#include "core/floorplan.h"

namespace floc::core {

class RayCaster {
 public:
  static absl::StatusOr<RayCaster> Create(const Floorplan& floorplan);

  // Distance in metres from map-frame point 'p' along yaw 'heading' to the
  // first occupied pixel, at most 'max_range_m'. Same result as CastRay.
  double Cast(const Eigen::Vector2d& p, double heading, double max_range_m) const;
  // The same along a unit direction (dx, dy), for callers that cast many
  // rays per heading (axis directions must have exact zero components).
  double CastDirection(const Eigen::Vector2d& p, double dx, double dy, double max_range_m) const;
  // out[i] = Cast(p, headings[i], max_range_m) for i < n, bit for bit. The
  // rays advance together, a few at a time, so one ray's EDT lookups overlap
  // the others' instead of each step waiting for the last (a sphere-traced
  // ray is a chain of dependent loads): what the refinement, which casts
  // every candidate pose's rays from one point, spends most of its time on.
  void CastMany(const Eigen::Vector2d& p, const double* headings, int n, double max_range_m,
                double* out) const;
  // The same along unit directions (dx[i], dy[i]), as UnitDirection gives
  // them: for callers that cast many rays along the same directions (the
  // table build, the refinement), which then pay for cos/sin once.
  void CastManyDirections(const Eigen::Vector2d& p, const double* dx, const double* dy, int n,
                          double max_range_m, double* out) const;
  // cos/sin of a heading with axis headings snapped to exact zeros
  // (cos(3 pi / 2) = -1.8e-16), as CastDirection requires.
  static Eigen::Vector2d UnitDirection(double heading);

  double resolution() const { return resolution_; }
  size_t memory_bytes() const { return occupied_.size() + edt_.total() * sizeof(float); }

 private:
  RayCaster() = default;
  // One step of a ray from pixel coordinates (px, py) along (dx, dy), at t
  // pixels (max_t = max_range_m in pixels): true with *range_m set when the
  // ray ended, else *t advanced.
  bool Step(double px, double py, double dx, double dy, double max_range_m, double max_t, double* t,
            double* range_m) const;
  bool Occupied(int ix, int iy) const {
    return ix < 0 || iy < 0 || ix >= width_ || iy >= height_ ||
           occupied_[static_cast<size_t>(iy) * width_ + ix] != 0;
  }

  int width_ = 0, height_ = 0;
  double resolution_ = 0;
  std::vector<uint8_t> occupied_;
  cv::Mat edt_;  // CV_32F, (height + 2) x (width + 2), pixels to the nearest wall centre
};

}  // namespace floc::core

#endif  // FLOC_CORE_RAY_CASTER_H_
