#include "eval/scene.h"

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"

namespace floc::eval {

absl::StatusOr<EvalFrame> InMemoryScene::Frame(int i, const FrameRequest& /*request*/) const {
  if (i < 0 || i >= num_frames()) {
    return absl::OutOfRangeError(absl::StrCat("frame ", i, " not in [0, ", num_frames(), ")"));
  }
  return frames_[i];  // cv::Mat copies share pixels; callers do not mutate them
}

}  // namespace floc::eval
