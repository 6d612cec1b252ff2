// Plausibility checks of a floorplan: the mistakes a user makes when
// uploading a plan (a raw sheet whose margins count as free, inverted
// polarity, a wrong resolution or format option) leave signatures that can be
// measured on the occupancy grid alone. The checks warn; they never refuse.
//
// The scale check measures door openings: gaps in a straight wall, as wide as
// a door and as deep as the wall, with free space on both sides. Doors are
// 0.8-1.0 m wide almost everywhere (the and building codes' figure;
// floc-synth's doors are 0.8-1.1 m), so the median of the densest cluster of
// opening widths gives the plan's resolution to within ~10 % when several
// doors are found.
//
// Frames and units: metres; grid as in floorplan.h.
// Thread-safety: reentrant.
#ifndef FLOC_CORE_FLOORPLAN_CHECKS_H_
#define FLOC_CORE_FLOORPLAN_CHECKS_H_

#include <string>
#include <vector>

#include "core/floorplan.h"

namespace floc::core {

struct FloorplanWarning {
  // Stable machine-readable code: "free_fraction_low", "free_fraction_high",
  // "free_touches_border", "extent_small", "extent_large", "scale_mismatch",
  // "few_openings".
  std::string code;
  std::string message;  // for people: what was measured and what to do
};

struct PlausibilityOptions {
  double typical_door_m = 0.9;      // the door width the scale check assumes
  double door_tolerance = 0.15;     // warn when the implied door is off by more than this fraction
  int min_openings = 3;             // openings needed for a scale estimate
  double max_opening_m = 2.0;       // the widest gap examined, at the stated scale
  double min_free_fraction = 0.03;  // of the grid
  double max_free_fraction = 0.95;  // a cropped plan of big halls is ~90 % free
  double max_free_border_fraction = 0.2;  // of the grid's border pixels
  double min_extent_m = 3.0;
  double max_extent_m = 600.0;
};

struct PlausibilityReport {
  double free_fraction = 0;         // of the grid
  double free_border_fraction = 0;  // of the border pixels that are free
  int openings = 0;                 // door-like gaps: the densest cluster of widths within x1.25
  double median_opening_px = 0;     // of that cluster
  double median_opening_m = 0;      // at the stated resolution
  // The resolution the openings imply (typical_door_m / median_opening_px);
  // 0 with fewer than min_openings openings.
  double estimated_resolution_m = 0;
  std::vector<FloorplanWarning> warnings;
};

PlausibilityReport CheckPlausibility(const Floorplan& floorplan,
                                     const PlausibilityOptions& options = {});

// Widths (pixels) of the door-like openings of the grid: gaps of at most
// 'max_gap_px' in straight walls with free space on both sides.
std::vector<int> FindDoorOpenings(const Floorplan& floorplan, int max_gap_px);

}  // namespace floc::core

#endif  // FLOC_CORE_FLOORPLAN_CHECKS_H_
