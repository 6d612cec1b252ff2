// SceneInterface over an F3Loc-format dataset read by sim's
// F3LocDatasetReader (real Gibson data or floc-synth output).
// Frames: the reader returns floc WORLD-frame poses and maps (see
// sim/dataset_f3loc.h); depth images are 16-bit millimetres.
// Thread-safety: immutable after Open; Frame() is safe to call concurrently.
#ifndef FLOC_EVAL_F3LOC_SCENE_H_
#define FLOC_EVAL_F3LOC_SCENE_H_

#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "eval/scene.h"
#include "sim/dataset_f3loc.h"

namespace floc::eval {

class F3LocSceneAdapter final : public SceneInterface {
 public:
  // 'name' overrides the scene's own name when non-empty (e.g. "group/scene").
  explicit F3LocSceneAdapter(sim::F3LocScene scene, std::string name = "");

  const std::string& name() const override { return name_; }
  std::shared_ptr<const core::Floorplan> floorplan() const override { return scene_.map; }
  int num_frames() const override { return static_cast<int>(scene_.frames.size()); }
  absl::StatusOr<EvalFrame> Frame(int i, const FrameRequest& request) const override;
  core::Pose2 Pose(int i) const override { return scene_.frames[i].pose; }
  bool is_sequence() const override { return is_sequence_; }
  bool IsEvalFrame(int i) const override;

 private:
  sim::F3LocScene scene_;
  std::string name_;
  bool is_sequence_ = true;
};

// Opens every scene of 'split' ("test", "val", "train" or "all") of the
// dataset at 'root'. NotFound when the split is empty. With a non-empty
// 'label' the scenes are named "<label>/<scene>".
absl::StatusOr<std::vector<std::unique_ptr<SceneInterface>>> OpenF3LocScenes(
    const std::string& root, const std::string& split, const std::string& label = "");

}  // namespace floc::eval

#endif  // FLOC_EVAL_F3LOC_SCENE_H_
