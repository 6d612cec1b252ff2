// What users upload instead of the true building: an architect's raw drawing
// (walls plus text, grid and dimension lines, hatching, door swings, a title
// block and a sheet frame) and plans that differ from the building (walls
// removed, added or shifted, doors drawn closed). For the import tests and
// the plan-versus-reality benchmark.
//
// Frames and units: the building's world frame, metres, x right, y up; sheet
// pixels have row 0 at the top.
// Thread-safety: reentrant; results are deterministic in (building, options).
#ifndef FLOC_SIM_PLAN_VARIANTS_H_
#define FLOC_SIM_PLAN_VARIANTS_H_

#include <cstdint>
#include <opencv2/core/mat.hpp>

#include "absl/status/statusor.h"
#include "core/geometry.h"
#include "sim/building.h"

namespace floc::sim {

struct DrawingOptions {
  double resolution_m = 0.02;  // metres per sheet pixel
  uint64_t seed = 1;
  double margin_m = 4.0;            // paper around the building (dimension lines and grid bubbles)
  double title_block_m = 7.0;       // extra paper on the right for the title block
  double partition_fraction = 0.4;  // interior walls drawn grey instead of black
  int partition_grey = 145;
  bool text = true, grid = true, dimensions = true, door_swings = true, hatching = true,
       title_block = true, frame = true;
};

struct Drawing {
  cv::Mat sheet;                 // CV_8UC1, white paper, row 0 at the top
  double resolution_m = 0;       // as drawn
  core::Pose2 world_from_sheet;  // the sheet's lower-left corner in the building's frame
};

absl::StatusOr<Drawing> RenderDrawing(const Building& building, const DrawingOptions& options);

struct PlanPerturbation {
  uint64_t seed = 1;
  double remove_wall_fraction = 0;  // of interior walls, absent from the plan
  double add_wall_fraction = 0;     // plan walls that are not in the building (per interior wall)
  double shift_m = 0;               // interior walls moved across themselves by up to this much
  double close_door_fraction = 0;   // doors the plan draws as wall
  bool empty() const {              // the plan is the building
    return remove_wall_fraction == 0 && add_wall_fraction == 0 && shift_m == 0 &&
           close_door_fraction == 0;
  }
  absl::Status Validate() const;
};

// The building as a plan that differs from it. Exterior walls and pillars
// stay; interior walls are removed, added (new partitions across rooms) or
// shifted; doors are closed by wall boxes. Rooms and doors are kept as they
// are (they describe the real building).
absl::StatusOr<Building> PerturbPlan(const Building& building, const PlanPerturbation& options);

}  // namespace floc::sim

#endif  // FLOC_SIM_PLAN_VARIANTS_H_
