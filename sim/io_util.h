// File helpers shared by the dataset writers and readers: deterministic
// image encoding, atomic writes, directories, text tables.
// Thread-safety: free functions, reentrant.
#ifndef FLOC_SIM_IO_UTIL_H_
#define FLOC_SIM_IO_UTIL_H_

#include <opencv2/core/mat.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace floc::sim {

// Encodes by extension (".png" with 'png_compression' 0..9, ".jpg" with
// 'jpeg_quality') and writes atomically without fsync
// (core::WriteFileAtomic with Durability::kNoSync: datasets are regenerable).
absl::Status WriteImageAtomic(const std::string& path, const cv::Mat& image,
                              int png_compression = 3, int jpeg_quality = 95);
// Reads an image with OpenCV flags (cv::IMREAD_*), with a pixel limit.
absl::StatusOr<cv::Mat> ReadImage(const std::string& path, int imread_flags,
                                  int64_t max_pixels = 100'000'000);
absl::Status MakeDirs(const std::string& path);
// Whitespace-separated numbers per line; '#' starts a comment; blank lines skipped.
absl::StatusOr<std::vector<std::vector<double>>> ReadNumberTable(const std::string& path);
// Formats with %.*f.
std::string FormatNumbers(const std::vector<double>& v, int precision);

}  // namespace floc::sim

#endif  // FLOC_SIM_IO_UTIL_H_
