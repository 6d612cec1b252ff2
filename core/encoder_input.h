// The learned encoders' input tensors: one RGB frame + intrinsics + gravity ->
// the network inputs "image" (1x5xHxW) and "mask" (1x1xHxW), float32.
//
// The contract (training/floc_train/gravity.py prepare / ray_channels and
// train.py normalise implement it in Python; every model's fixtures pin it):
//  1. GravityAlignImage(rgb, K, g, linear) and its valid mask (255 = seen);
//  2. both resized to the network's input (W x H) with cv::INTER_AREA; the
//     mask then scaled to [0, 1];
//  3. image channels 0..2 = ((rgb_c / 255 - mean_c) / std_c) * mask;
//     channel 3 = x_n = (u - cx) / fx, channel 4 = y_n = (v - cy) / fy at each
//     input pixel's centre mapped into the original image, u = (j + 0.5) *
//     width / W, v = (i + 0.5) * height / H (corner-origin pixels, original
//     intrinsics); mask = the scaled mask.
// Frames: gravity in the camera frame, pointing down (gravity.h); the aligned
// image is the upright camera with the same intrinsics.
//
// Thread-safety: EncoderInputBuilder is safe for concurrent Build calls.
#ifndef FLOC_CORE_ENCODER_INPUT_H_
#define FLOC_CORE_ENCODER_INPUT_H_

#include <map>
#include <memory>
#include <opencv2/core/mat.hpp>
#include <tuple>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "core/model_manifest.h"
#include "core/ray_encoder.h"

namespace floc::core {

struct EncoderInputs {
  cv::Mat image;  // 1x5xHxW float32
  cv::Mat mask;   // 1x1xHxW float32 in [0, 1]
};

class EncoderInputBuilder {
 public:
  explicit EncoderInputBuilder(ModelManifest::Input input) : input_(std::move(input)) {}

  // InvalidArgument when frame.rgb is empty or not CV_8UC3, its size differs
  // from the intrinsics, or the intrinsics or the gravity are invalid;
  // Internal if OpenCV fails.
  absl::StatusOr<EncoderInputs> Build(const EncoderFrame& frame);

 private:
  // The x_n / y_n channels (2H x W float32) for 'k', cached per camera (a
  // session's camera does not change; the cache is cleared at 16 cameras).
  std::shared_ptr<const cv::Mat> RayChannels(const PinholeIntrinsics& k);

  const ModelManifest::Input input_;
  using IntrinsicsKey = std::tuple<double, double, double, double, int, int>;
  absl::Mutex mu_;
  std::map<IntrinsicsKey, std::shared_ptr<const cv::Mat>> rays_ ABSL_GUARDED_BY(mu_);
};

// A depth-major D x C probability array (C columns, D = depths_m.size()
// hypotheses in metres) -> per column the expected depth sum_d p * depth_d
// and the spread sqrt(max(0, sum_d p * (depth_d - mean)^2)), in double.
void ColumnExpectation(const float* prob, const std::vector<double>& depths_m, int columns,
                       std::vector<double>* depths, std::vector<double>* spreads);

}  // namespace floc::core

#endif  // FLOC_CORE_ENCODER_INPUT_H_
