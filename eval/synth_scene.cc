#include "eval/synth_scene.h"

#include <opencv2/core.hpp>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "core/drawing_import.h"
#include "sim/camera.h"
#include "sim/renderer.h"

namespace floc::eval {
namespace {

class SynthScene final : public SceneInterface {
 public:
  SynthScene(std::string name, std::shared_ptr<const core::Floorplan> floorplan,
             std::shared_ptr<const core::Floorplan> building_floorplan,
             std::unique_ptr<sim::Scene> scene, std::vector<sim::TrajectoryFrame> frames,
             const core::PinholeIntrinsics& intrinsics)
      : name_(std::move(name)),
        floorplan_(std::move(floorplan)),
        building_floorplan_(std::move(building_floorplan)),
        scene_(std::move(scene)),
        renderer_(*scene_),
        frames_(std::move(frames)),
        intrinsics_(intrinsics) {}

  const std::string& name() const override { return name_; }
  std::shared_ptr<const core::Floorplan> floorplan() const override { return floorplan_; }
  std::shared_ptr<const core::Floorplan> building_floorplan() const override {
    return building_floorplan_;
  }
  int num_frames() const override { return static_cast<int>(frames_.size()); }
  core::Pose2 Pose(int i) const override { return frames_[i].camera.pose; }
  bool is_sequence() const override { return frames_.empty() || frames_.front().view < 0; }
  bool IsEvalFrame(int i) const override { return frames_[i].view < 0 || frames_[i].view == 3; }

  absl::StatusOr<EvalFrame> Frame(int i, const FrameRequest& request) const override {
    if (i < 0 || i >= num_frames()) {
      return absl::OutOfRangeError(absl::StrCat("frame ", i, " not in [0, ", num_frames(), ")"));
    }
    const sim::CameraPose& cam = frames_[i].camera;
    EvalFrame f;
    f.world_pose = cam.pose;
    f.intrinsics = intrinsics_;
    f.gravity = sim::GravityInCamera(cam);
    if (request.depth || request.rgb) {
      sim::RenderOptions ro;
      ro.rgb = request.rgb;
      ro.depth = request.depth;
      absl::StatusOr<sim::RenderedFrame> r = renderer_.Render(intrinsics_, cam, ro);
      if (!r.ok()) return r.status();
      f.depth = std::move(r->depth_mm);
      if (request.rgb) {
        // The renderer's BGR -> the RGB order EvalFrame documents.
        std::vector<cv::Mat> ch;
        cv::split(r->rgb, ch);
        std::swap(ch[0], ch[2]);
        cv::merge(ch, f.rgb);
      }
    }
    return f;
  }

 private:
  const std::string name_;
  const std::shared_ptr<const core::Floorplan> floorplan_;
  const std::shared_ptr<const core::Floorplan> building_floorplan_;
  const std::unique_ptr<sim::Scene> scene_;  // the renderer keeps a reference
  const sim::Renderer renderer_;
  const std::vector<sim::TrajectoryFrame> frames_;
  const core::PinholeIntrinsics intrinsics_;
};

}  // namespace

absl::Status SynthSceneOptions::Validate() const {
  if (absl::Status s = building.Validate(); !s.ok()) return s;
  if (absl::Status s = scene.Validate(); !s.ok()) return s;
  if (absl::Status s = trajectory.Validate(); !s.ok()) return s;
  if (!(map_resolution_m > 0 && map_resolution_m <= 0.1)) {
    return absl::InvalidArgumentError("SynthSceneOptions.map_resolution_m must be in (0, 0.1]");
  }
  if (absl::Status s = plan.Validate(); !s.ok()) return s;
  if (intrinsics.width != 0) return intrinsics.Validate();
  return absl::OkStatus();
}

absl::StatusOr<std::unique_ptr<SceneInterface>> GenerateSynthScene(
    const std::string& name, const SynthSceneOptions& options) {
  if (absl::Status s = options.Validate(); !s.ok()) return s;
  absl::StatusOr<sim::Building> building =
      sim::GenerateBuilding(options.seed, options.style, options.building);
  if (!building.ok()) return building.status();
  absl::StatusOr<core::Floorplan> fp = sim::RasterizeBuilding(*building, options.map_resolution_m);
  if (!fp.ok()) return fp.status();
  auto truth = std::make_shared<const core::Floorplan>(std::move(*fp));
  std::shared_ptr<const core::Floorplan> plan = truth;
  if (!options.plan.empty() || options.plan_from_drawing) {
    absl::StatusOr<sim::Building> planned = sim::PerturbPlan(*building, options.plan);
    if (!planned.ok()) return planned.status();
    absl::StatusOr<core::Floorplan> plan_fp = absl::InternalError("unset");
    if (options.plan_from_drawing) {
      sim::DrawingOptions d;
      d.seed = options.seed;
      absl::StatusOr<sim::Drawing> drawing = sim::RenderDrawing(*planned, d);
      if (!drawing.ok()) return drawing.status();
      absl::StatusOr<core::ImportedDrawing> imported =
          core::ImportDrawing(drawing->sheet, drawing->resolution_m, drawing->world_from_sheet);
      if (!imported.ok()) return imported.status();
      plan_fp = std::move(imported->floorplan);
    } else {
      plan_fp = sim::RasterizeBuilding(*planned, options.map_resolution_m);
    }
    if (!plan_fp.ok()) return plan_fp.status();
    plan = std::make_shared<const core::Floorplan>(std::move(*plan_fp));
  }

  absl::StatusOr<sim::Scene> scene = sim::BuildScene(*building, options.seed, options.scene);
  if (!scene.ok()) return scene.status();
  auto owned_scene = std::make_unique<sim::Scene>(std::move(*scene));
  absl::StatusOr<sim::WalkGrid> grid = sim::ComputeWalkGrid(*owned_scene);
  if (!grid.ok()) return grid.status();
  absl::StatusOr<std::vector<sim::TrajectoryFrame>> frames =
      sim::GenerateTrajectory(*owned_scene, *grid, options.seed, options.trajectory);
  if (!frames.ok()) return frames.status();
  const core::PinholeIntrinsics intrinsics =
      options.intrinsics.width != 0 ? options.intrinsics : sim::GibsonIntrinsics();
  return std::unique_ptr<SceneInterface>(new SynthScene(name, std::move(plan), std::move(truth),
                                                        std::move(owned_scene), std::move(*frames),
                                                        intrinsics));
}

}  // namespace floc::eval
