// Fuzz target: what a worker does with a streamed frame's payload, through
// the server's own decoders (server/frame.h). Byte 0 picks a depth PNG
// (decode, then depth -> rays with gravity, as a depth session does), raw
// float depth (the same), or RGB (decode); the rest is the payload. The
// session's camera is the fuzz camera (32 x 24).
#include <cstddef>
#include <cstdint>
#include <string>

#include "core/gravity.h"
#include "server/frame.h"
#include "tests/fuzz/fuzz_fixtures.h"

namespace {

// As Session does with a decoded depth image (16-bit mm or float metres).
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
  std::string payload(reinterpret_cast<const char*>(data) + 1, size - 1);
  static const floc::core::PinholeIntrinsics k = floc::fuzz::FuzzCamera();
  const floc::server::FrameLimits limits;
  switch (data[0] % 3) {
    case 0: {
      absl::StatusOr<cv::Mat> d =
          floc::server::DecodeDepth(floc::server::DepthPng16{.png = std::move(payload)}, k, limits);
      if (d.ok()) DepthToRays(*d);
      break;
    }
    case 1: {
      absl::StatusOr<cv::Mat> d = floc::server::DecodeDepth(
          floc::server::DepthRawFloat32{
              .width = k.width, .height = k.height, .data = std::move(payload)},
          k, limits);
      if (d.ok()) DepthToRays(*d);
      break;
    }
    case 2:
      (void)floc::server::DecodeRgb(floc::server::RgbImage{.encoded = std::move(payload)}, k,
                                    limits);
      break;
  }
  return 0;
}
