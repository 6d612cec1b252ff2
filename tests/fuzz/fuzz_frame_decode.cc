// Fuzz target: what a worker does with a streamed frame's payload. Byte 0
// picks depth PNG (probe, decode, depth -> rays with gravity), raw float
// depth, or RGB (probe, decode); the rest is the payload. Images must match
// the fuzz camera's 32 x 24, as a session demands.
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <opencv2/imgcodecs.hpp>
#include <string>

#include "core/gravity.h"
#include "core/image_io.h"
#include "tests/fuzz/fuzz_fixtures.h"

namespace {

void DepthToRays(const cv::Mat& depth) {
  static const floc::core::PinholeIntrinsics k = floc::fuzz::FuzzCamera();
  static const std::vector<double> bearings = floc::core::DefaultMatchingBearings(k);
  // A slightly tilted camera, so the gravity warp runs too.
  (void)floc::core::RaysFromDepthImage(depth, k, Eigen::Vector3d(0.05, 0.99, 0.1).normalized(),
                                       bearings);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  const std::string payload(reinterpret_cast<const char*>(data) + 1, size - 1);
  const floc::core::PinholeIntrinsics k = floc::fuzz::FuzzCamera();
  const int64_t max_pixels = static_cast<int64_t>(k.width) * k.height;
  switch (data[0] % 3) {
    case 0: {
      absl::StatusOr<floc::core::ImageHeader> h = floc::core::ProbeImage(payload);
      if (!h.ok() || h->width != k.width || h->height != k.height) return 0;
      absl::StatusOr<cv::Mat> d = floc::core::DecodeImage(payload, max_pixels, cv::IMREAD_ANYDEPTH);
      if (d.ok() && d->type() == CV_16UC1) DepthToRays(*d);
      break;
    }
    case 1: {
      if (payload.size() != static_cast<size_t>(max_pixels) * 4) return 0;
      cv::Mat depth(k.height, k.width, CV_32FC1);
      std::memcpy(depth.data, payload.data(), payload.size());
      DepthToRays(depth);
      break;
    }
    case 2: {
      absl::StatusOr<floc::core::ImageHeader> h = floc::core::ProbeImage(payload);
      if (!h.ok()) return 0;
      (void)floc::core::DecodeImage(payload, max_pixels, cv::IMREAD_COLOR);
      break;
    }
  }
  return 0;
}
