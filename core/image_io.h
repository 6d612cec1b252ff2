// Image decoding with limits checked BEFORE decoding, so that a small
// compressed file cannot make a process allocate gigabytes.
// Thread-safety: free functions, reentrant.
#ifndef FLOC_CORE_IMAGE_IO_H_
#define FLOC_CORE_IMAGE_IO_H_

#include <cstdint>
#include <opencv2/core/mat.hpp>
#include <string>
#include <string_view>

#include "absl/status/statusor.h"

namespace floc::core {

enum class ImageFormat { kPng, kJpeg, kPgm, kUnknown };

struct ImageHeader {
  ImageFormat format = ImageFormat::kUnknown;
  int width = 0;
  int height = 0;
  int bit_depth = 8;  // per channel (PNG/PGM); 8 for JPEG
};

// Reads the dimensions from a PNG, JPEG or binary PGM (P5) header without
// decoding pixels. InvalidArgument for anything else or a malformed header.
absl::StatusOr<ImageHeader> ProbeImage(std::string_view bytes);

// Probes, checks width * height <= 'max_pixels', then decodes with OpenCV
// ('imread_flags', e.g. cv::IMREAD_UNCHANGED). Colour images come back BGR
// as OpenCV decodes them. InvalidArgument on any failure.
absl::StatusOr<cv::Mat> DecodeImage(std::string_view bytes, int64_t max_pixels, int imread_flags);

// Encodes as PNG with fixed settings (deterministic output).
absl::StatusOr<std::string> EncodePng(const cv::Mat& image);

}  // namespace floc::core

#endif  // FLOC_CORE_IMAGE_IO_H_
