#include "core/ray_encoder.h"

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"

namespace floc::core {

absl::StatusOr<std::unique_ptr<RayEncoderInterface>> LoadRayEncoder(const std::string& model_dir) {
  // No trained weights ship yet (training/ is later work); say so plainly
  // rather than returning a model that would produce meaningless rays.
  return absl::FailedPreconditionError(absl::StrCat(
      "no learned ray encoder is available (model dir '", model_dir,
      "'): floc does not ship trained weights yet, so RGB observations cannot be localized; "
      "send depth images or rays instead"));
}

}  // namespace floc::core
