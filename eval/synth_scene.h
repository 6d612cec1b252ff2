// Scenes generated in process with the sim library (no files): a procedural
// building with furniture the floorplan lacks, a Gibson(t)-style tour, and
// depth / RGB rendered lazily per frame. Used by the end-to-end test and for
// quick studies; the committed benchmark reads floc-synth's files instead
// (eval/f3loc_scene.h), which hold the same kind of data.
// Frames: WORLD frame of the building (metres, x right, y up, yaw CCW).
// Thread-safety: immutable after creation; Frame() may be called
// concurrently (the renderer is thread-safe).
#ifndef FLOC_EVAL_SYNTH_SCENE_H_
#define FLOC_EVAL_SYNTH_SCENE_H_

#include <cstdint>
#include <memory>
#include <string>

#include "absl/status/statusor.h"
#include "eval/scene.h"
#include "sim/building.h"
#include "sim/plan_variants.h"
#include "sim/scene.h"
#include "sim/trajectory.h"

namespace floc::eval {

struct SynthSceneOptions {
  uint64_t seed = 9'000'001;  // benchmark seeds are >= 9,000,001 (never used for training)
  sim::BuildingStyle style = sim::BuildingStyle::kApartment;
  sim::BuildingOptions building;
  sim::SceneOptions scene;
  sim::TrajectoryOptions trajectory;
  double map_resolution_m = 0.05;      // floorplan raster, <= the ray table's cell size
  core::PinholeIntrinsics intrinsics;  // default (zero width): Gibson's camera
  // Plan versus reality: the floorplan the localizer gets is the building
  // perturbed by 'plan' (walls removed, added, shifted; doors closed), and,
  // with 'plan_from_drawing', rendered as a raw architect's drawing and
  // imported back with core::ImportDrawing. The frames always show the real
  // building (building_floorplan()).
  sim::PlanPerturbation plan;
  bool plan_from_drawing = false;
  absl::Status Validate() const;
};

absl::StatusOr<std::unique_ptr<SceneInterface>> GenerateSynthScene(
    const std::string& name, const SynthSceneOptions& options);

}  // namespace floc::eval

#endif  // FLOC_EVAL_SYNTH_SCENE_H_
