#include "eval/f3loc_scene.h"

#include <opencv2/imgproc.hpp>
#include <utility>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"

namespace floc::eval {

F3LocSceneAdapter::F3LocSceneAdapter(sim::F3LocScene scene, std::string name)
    : scene_(std::move(scene)), name_(name.empty() ? scene_.name : std::move(name)) {
  // gibson_f / gibson_g name frames "<chunk>-<view>": 4-frame chunks, not one
  // trajectory.
  for (const sim::F3LocFrame& f : scene_.frames) {
    if (f.view >= 0) {
      is_sequence_ = false;
      break;
    }
  }
}

bool F3LocSceneAdapter::IsEvalFrame(int i) const {
  // F3Loc evaluates the reference view (3) of each chunk.
  const int view = scene_.frames[i].view;
  return view < 0 || view == 3;
}

absl::StatusOr<EvalFrame> F3LocSceneAdapter::Frame(int i, const FrameRequest& request) const {
  if (i < 0 || i >= num_frames()) {
    return absl::OutOfRangeError(absl::StrCat("frame ", i, " not in [0, ", num_frames(), ")"));
  }
  const sim::F3LocFrame& f = scene_.frames[i];
  EvalFrame out;
  out.world_pose = f.pose;
  out.intrinsics = scene_.intrinsics;
  if (f.gravity.has_value()) out.gravity = *f.gravity;
  out.column_depths = f.depth40;
  if (request.depth) {
    absl::StatusOr<cv::Mat> depth = scene_.ReadDepth(i);
    if (!depth.ok()) {
      // A scene without depth/ leaves the image empty; the depth source then
      // reports FailedPrecondition per frame.
      if (depth.status().code() != absl::StatusCode::kNotFound) return depth.status();
    } else {
      out.depth = std::move(*depth);
    }
  }
  if (request.rgb) {
    absl::StatusOr<cv::Mat> bgr = scene_.ReadRgb(i);
    if (!bgr.ok()) return bgr.status();
    try {
      cv::cvtColor(*bgr, out.rgb, cv::COLOR_BGR2RGB);
    } catch (const cv::Exception& e) {
      return absl::InternalError(absl::StrCat("RGB conversion: ", e.what()));
    }
  }
  return out;
}

absl::StatusOr<std::vector<std::unique_ptr<SceneInterface>>> OpenF3LocScenes(
    const std::string& root, const std::string& split, const std::string& label) {
  absl::StatusOr<sim::F3LocDatasetReader> reader = sim::F3LocDatasetReader::Open(root);
  if (!reader.ok()) return reader.status();
  const std::vector<std::string>& names = split == "all" ? reader->scenes() : reader->split(split);
  if (names.empty()) {
    return absl::NotFoundError(absl::StrCat("dataset ", root, " has no '", split, "' scenes"));
  }
  std::vector<std::unique_ptr<SceneInterface>> scenes;
  for (const std::string& name : names) {
    absl::StatusOr<sim::F3LocScene> scene = reader->LoadScene(name);
    if (!scene.ok()) return scene.status();
    scenes.push_back(std::make_unique<F3LocSceneAdapter>(
        std::move(*scene), label.empty() ? "" : absl::StrCat(label, "/", name)));
  }
  return scenes;
}

}  // namespace floc::eval
