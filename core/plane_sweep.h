// The multi-view model's plane sweep (training/floc_train/multiview.py
// sweep_coordinates / sample_columns / plane_sweep, which these mirror):
// the reference frame's column features are compared with each earlier
// frame's features where the reference's (column, depth hypothesis) points
// land in that frame.
//
// Frames and units: the upright (gravity-aligned) camera; x_n = (u - cx) / fx
// is the normalised image coordinate of a column centre (right positive),
// depths are camera z-depths in metres. A source frame's pose is a
// core::Pose2 in the reference's body frame (x forward = optical axis, y left,
// yaw CCW; metres, radians): RelativePose(reference, source). Every frame of
// one sweep has the same intrinsics, so x_n is the same affine function of
// the column index in all of them.
//
// Feature layout: one frame's column features are channels x columns floats,
// channel-major (the frame graph's 1 x C x 1 x W output as it lies in
// memory). The cost volume is (C + 1) x D x W, channel-major: channels 0..C-1
// the per-channel variance across the views that see each cell (the
// reference always does), channel C the fraction of sources that see it.
//
// Thread-safety: pure functions.
#ifndef FLOC_CORE_PLANE_SWEEP_H_
#define FLOC_CORE_PLANE_SWEEP_H_

#include <span>
#include <vector>

#include "absl/status/status.h"
#include "core/geometry.h"

namespace floc::core {

// Where the reference's columns land in one source frame: for every depth d
// (outer) and column k (inner), pos[d * W + k] is the continuous source
// column index (column j's centre at j) and valid[d * W + k] is 1 where the
// point is more than 1 cm in front of the source camera and the position is
// within [0, W - 1], else 0 (pos then 0). 'xn' has W >= 2 values, affine in
// the column index.
void SweepCoordinates(std::span<const float> xn, const Pose2& source_in_reference,
                      std::span<const double> depths, std::vector<float>* pos,
                      std::vector<float>* valid);

// The cost volume into 'cost' (resized to (C + 1) * D * W; pass the same
// vector every frame to reuse its memory). 'reference' and
// each of 'sources' hold C * W floats. InvalidArgument for inconsistent sizes,
// no sources, fewer than 2 columns or non-finite poses.
absl::Status PlaneSweepCost(std::span<const float> reference,
                            std::span<const std::span<const float>> sources,
                            std::span<const Pose2> source_poses, int channels,
                            std::span<const float> xn, std::span<const double> depths,
                            std::vector<float>* cost);

// Column x_n of 'columns' equally spaced columns (column k centred at u =
// (k + 0.5) * width / columns), as floats computed in double (multiview.py
// column_xn).
std::vector<float> ColumnXn(double fx, double cx, int width, int columns);

// D x C probabilities (depth-major) resized to D x 'columns' by linear
// interpolation between column centres (multiview.py resize_columns).
std::vector<float> ResizeColumns(std::span<const float> prob, int depths, int columns_in,
                                 int columns_out);

}  // namespace floc::core

#endif  // FLOC_CORE_PLANE_SWEEP_H_
