// What the evaluation runs on: a scene (one floorplan) with an ordered
// sequence of ground-truth frames and whatever each frame carries (a rendered
// depth image, F3Loc depth40 column depths, an RGB image).
//
// Frames and units: poses are in the floorplan's WORLD frame (metres, x right,
// y up, yaw CCW from +x); depth images are camera z-depths (CV_32F metres or
// CV_16U millimetres, 0 = none); gravity points down in the camera frame.
// Thread-safety: SceneInterface implementations must allow concurrent const
// calls (Frame() loads from disk or memory without shared mutable state).
#ifndef FLOC_EVAL_SCENE_H_
#define FLOC_EVAL_SCENE_H_

#include <Eigen/Core>
#include <memory>
#include <opencv2/core/mat.hpp>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"
#include "core/floorplan.h"
#include "core/geometry.h"
#include "core/observation.h"

namespace floc::eval {

struct EvalFrame {
  core::Pose2 world_pose;  // ground truth
  core::PinholeIntrinsics intrinsics;
  Eigen::Vector3d gravity{0, 1, 0};
  cv::Mat depth;                      // optional rendered depth image
  std::vector<double> column_depths;  // optional (depth40 / depth160), left to right
  cv::Mat rgb;                        // optional, CV_8UC3 RGB
};

// Which optional parts of a frame to load (images are costly to decode).
struct FrameRequest {
  bool depth = false;
  bool rgb = false;
};

class SceneInterface {
 public:
  virtual ~SceneInterface() = default;
  virtual const std::string& name() const = 0;
  // The plan the localizer matches against.
  virtual std::shared_ptr<const core::Floorplan> floorplan() const = 0;
  // The building as it is, which the camera sees: differs from floorplan()
  // in plan-versus-reality scenes (a plan with walls missing, added or moved,
  // or imported from a raw drawing). The oracle source casts its rays here.
  virtual std::shared_ptr<const core::Floorplan> building_floorplan() const { return floorplan(); }
  virtual int num_frames() const = 0;
  // Frame 'i' in [0, num_frames()) with the requested images (others may be
  // left empty); OutOfRange for a bad index, or the load error.
  virtual absl::StatusOr<EvalFrame> Frame(int i, const FrameRequest& request) const = 0;
  // Whether consecutive frames form one trajectory (Gibson(t)); false for
  // F3Loc's 4-frame chunks (gibson_f / gibson_g), which get no sequence eval.
  virtual bool is_sequence() const { return true; }
  // Whether frame 'i' counts in single-frame eval (F3Loc: the reference view
  // of each chunk). Default: every frame.
  virtual bool IsEvalFrame(int /*i*/) const { return true; }
  // Ground-truth pose of frame 'i' without loading images (for odometry).
  virtual core::Pose2 Pose(int i) const = 0;
};

// A scene held in memory (tests, in-process generated buildings).
class InMemoryScene final : public SceneInterface {
 public:
  InMemoryScene(std::string name, std::shared_ptr<const core::Floorplan> floorplan,
                std::vector<EvalFrame> frames)
      : name_(std::move(name)), floorplan_(std::move(floorplan)), frames_(std::move(frames)) {}

  const std::string& name() const override { return name_; }
  std::shared_ptr<const core::Floorplan> floorplan() const override { return floorplan_; }
  int num_frames() const override { return static_cast<int>(frames_.size()); }
  absl::StatusOr<EvalFrame> Frame(int i, const FrameRequest& request) const override;
  core::Pose2 Pose(int i) const override { return frames_[i].world_pose; }

 private:
  std::string name_;
  std::shared_ptr<const core::Floorplan> floorplan_;
  std::vector<EvalFrame> frames_;
};

}  // namespace floc::eval

#endif  // FLOC_EVAL_SCENE_H_
