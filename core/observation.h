// Rays: the one observation type every source produces (oracle ray casts,
// depth images, learned networks), and conversions from per-column depths.
//
// Frames: a ray's bearing is measured in the gravity-aligned camera frame
// projected on the floor plane, in radians CCW from the optical axis seen
// from above, so image LEFT is POSITIVE (F3Loc's angles have the opposite
// sign). Ranges are horizontal distances in metres from the camera centre.
// Thread-safety: plain value types.
#ifndef FLOC_CORE_OBSERVATION_H_
#define FLOC_CORE_OBSERVATION_H_

#include <cstdint>
#include <vector>

#include "absl/status/statusor.h"

namespace floc::core {

// Pinhole camera. Pixel coordinates are continuous, with (0, 0) at the outer
// top-left corner of the image, u right and v down; so the centre of pixel
// (i, j) is at (i + 0.5, j + 0.5). fx, fy in pixels.
struct PinholeIntrinsics {
  double fx = 0, fy = 0, cx = 0, cy = 0;
  int width = 0, height = 0;
  absl::Status Validate() const;
  double horizontal_fov() const;  // radians
  // A camera with the given size and horizontal field of view (radians),
  // principal point at the image centre, square pixels.
  static PinholeIntrinsics FromHorizontalFov(int width, int height, double hfov_rad);
};

struct Rays {
  std::vector<double> bearings;  // radians, CCW from the optical axis (left +)
  std::vector<double> ranges;    // metres, horizontal
  std::vector<float> weights;    // optional; empty = all 1; each >= 0
  std::vector<uint8_t> valid;    // optional; empty = all valid
  // Optional; empty = none. 1: the sensor saw nothing closer than ranges[k]
  // (its range): a lower bound, not a return. Matching charges a pose only
  // for predicting a wall closer than that (a one-sided cost; the
  // 'max-range' reading of a beam model), so open space beyond a short-range
  // sensor still tells places apart instead of being dropped. F3Loc matching
  // and the beam mixture ignore such rays.
  std::vector<uint8_t> no_return;

  size_t size() const { return bearings.size(); }
  bool is_valid(size_t k) const { return valid.empty() || valid[k] != 0; }
  bool is_no_return(size_t k) const { return !no_return.empty() && no_return[k] != 0; }
  float weight(size_t k) const { return weights.empty() ? 1.0f : weights[k]; }
  // Sizes agree, bearings finite and within (-pi, pi), valid ranges finite
  // and >= 0, weights finite and >= 0, at least one valid ray.
  absl::Status Validate() const;
};

// At most 'max_rays' of the rays that count (valid, weight > 0), evenly
// spread over them in bearing order, so that a frame's matching cost is
// bounded whatever a client sends (matching is linear in the rays). Returns
// the usable rays unchanged in order when there are at most 'max_rays'.
// Precondition: rays.Validate() is OK and max_rays >= 1.
Rays SubsampleRays(const Rays& rays, size_t max_rays);

// 'n' bearings 'spacing' radians apart, centred on the optical axis, in
// increasing (CCW, right-to-left) order.
std::vector<double> EquiangularBearings(int n, double spacing_rad);

// The bearing of each of 'n' equally spaced image columns (column k centred
// at u = (k + 0.5) * width / n), left to right, i.e. decreasing bearings.
std::vector<double> ColumnBearings(const PinholeIntrinsics& intrinsics, int n);

// Converts per-column camera z-depths (left to right, column centres as in
// ColumnBearings; F3Loc's depth40 / depth160 and network outputs) into rays
// at the requested bearings by linear interpolation of the column depths and
// division by cos(bearing). A bearing outside the columns' span, or next to a
// non-positive or non-finite depth, yields an invalid ray.
absl::StatusOr<Rays> RaysFromColumnDepths(const std::vector<double>& column_depths,
                                          const PinholeIntrinsics& intrinsics,
                                          const std::vector<double>& bearings);

// The fan of rays floc matches by default for a camera: as many rays
// 'spacing_rad' apart as fit in the horizontal FoV less a margin of one
// degree on each side, at least 3 (for narrow cameras the spacing
// shrinks). F3Loc's fan is 11 rays at 10 degrees.
std::vector<double> DefaultMatchingBearings(const PinholeIntrinsics& intrinsics,
                                            double spacing_rad = 0.17453292519943295);

}  // namespace floc::core

#endif  // FLOC_CORE_OBSERVATION_H_
