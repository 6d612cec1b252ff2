#include "core/encoder_input.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "core/gravity.h"

namespace floc::core {
namespace {
constexpr size_t kMaxCachedCameras = 16;
}  // namespace

std::shared_ptr<const cv::Mat> EncoderInputBuilder::RayChannels(const PinholeIntrinsics& k) {
  const IntrinsicsKey key{k.fx, k.fy, k.cx, k.cy, k.width, k.height};
  {
    absl::MutexLock lock(&mu_);
    auto it = rays_.find(key);
    if (it != rays_.end()) return it->second;
  }
  // As training/floc_train/gravity.py ray_channels: double, then float.
  const int H = input_.height, W = input_.width;
  auto m = std::make_shared<cv::Mat>(2 * H, W, CV_32F);  // rows 0..H-1: x_n; H..2H-1: y_n
  const double su = static_cast<double>(k.width) / W, sv = static_cast<double>(k.height) / H;
  for (int i = 0; i < H; ++i) {
    float* xn = m->ptr<float>(i);
    float* yn = m->ptr<float>(H + i);
    const float y = static_cast<float>(((i + 0.5) * sv - k.cy) / k.fy);
    for (int j = 0; j < W; ++j) {
      xn[j] = static_cast<float>(((j + 0.5) * su - k.cx) / k.fx);
      yn[j] = y;
    }
  }
  absl::MutexLock lock(&mu_);
  if (rays_.size() >= kMaxCachedCameras) rays_.clear();
  rays_.emplace(key, m);
  return m;
}

absl::StatusOr<EncoderInputs> EncoderInputBuilder::Build(const EncoderFrame& frame) {
  const PinholeIntrinsics& k = frame.intrinsics;
  if (frame.rgb.empty()) return absl::InvalidArgumentError("rgb image is empty");
  if (frame.rgb.type() != CV_8UC3) {
    return absl::InvalidArgumentError(
        absl::StrCat("rgb image must be CV_8UC3 (8-bit, 3 channels, RGB order), got ",
                     cv::typeToString(frame.rgb.type())));
  }
  if (absl::Status s = k.Validate(); !s.ok()) return s;
  if (frame.rgb.cols != k.width || frame.rgb.rows != k.height) {
    return absl::InvalidArgumentError(absl::StrCat("rgb image is ", frame.rgb.cols, "x",
                                                   frame.rgb.rows, " but the intrinsics say ",
                                                   k.width, "x", k.height));
  }
  if (absl::Status s = ValidateGravity(frame.gravity); !s.ok()) return s;

  // 1-2: align (bilinear colour, nearest mask), resize both with INTER_AREA.
  cv::Mat mask255;
  absl::StatusOr<cv::Mat> aligned =
      GravityAlignImage(frame.rgb, k, frame.gravity, /*interpolate_linear=*/true, &mask255);
  if (!aligned.ok()) return aligned.status();
  const int H = input_.height, W = input_.width;
  cv::Mat small, small_mask;
  try {
    cv::resize(*aligned, small, cv::Size(W, H), 0, 0, cv::INTER_AREA);
    cv::resize(mask255, small_mask, cv::Size(W, H), 0, 0, cv::INTER_AREA);
  } catch (const cv::Exception& e) {
    return absl::InternalError(absl::StrCat("resize failed: ", e.what()));
  }

  // 3: the tensors, in float32 arithmetic in the reference's order (this
  // file is compiled without -fassociative-math, see CMakeLists.txt).
  const size_t plane = static_cast<size_t>(H) * W;
  EncoderInputs out{cv::Mat(std::vector<int>{1, 5, H, W}, CV_32F),
                    cv::Mat(std::vector<int>{1, 1, H, W}, CV_32F)};
  float* img = out.image.ptr<float>();
  float* msk = out.mask.ptr<float>();
  float mean[3], stdev[3];
  for (int c = 0; c < 3; ++c) {
    mean[c] = static_cast<float>(input_.rgb_mean[c]);
    stdev[c] = static_cast<float>(input_.rgb_std[c]);
  }
  for (int i = 0; i < H; ++i) {
    const uint8_t* px = small.ptr<uint8_t>(i);
    const uint8_t* pm = small_mask.ptr<uint8_t>(i);
    for (int j = 0; j < W; ++j) {
      const size_t at = static_cast<size_t>(i) * W + j;
      const float m = static_cast<float>(pm[j]) / 255.0f;
      msk[at] = m;
      for (int c = 0; c < 3; ++c) {
        const float v = static_cast<float>(px[3 * j + c]) / 255.0f;
        img[c * plane + at] = ((v - mean[c]) / stdev[c]) * m;
      }
    }
  }
  const std::shared_ptr<const cv::Mat> rays = RayChannels(k);
  std::memcpy(img + 3 * plane, rays->ptr<float>(), 2 * plane * sizeof(float));
  return out;
}

void ColumnExpectation(const float* p, const std::vector<double>& d, int columns,
                       std::vector<double>* depths, std::vector<double>* spreads) {
  const int num_depths = static_cast<int>(d.size());
  depths->assign(columns, 0.0);
  spreads->assign(columns, 0.0);
  for (int k = 0; k < columns; ++k) {
    double mean = 0;
    for (int i = 0; i < num_depths; ++i) mean += p[i * columns + k] * d[i];
    double var = 0;
    for (int i = 0; i < num_depths; ++i) {
      const double e = d[i] - mean;
      var += p[i * columns + k] * e * e;
    }
    (*depths)[k] = mean;
    (*spreads)[k] = std::sqrt(std::max(0.0, var));
  }
}

}  // namespace floc::core
