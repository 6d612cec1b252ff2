#include "core/image_io.h"

#include <cctype>
#include <opencv2/imgcodecs.hpp>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"

namespace floc::core {
namespace {

uint32_t BigEndian32(const unsigned char* p) {
  return (uint32_t{p[0]} << 24) | (uint32_t{p[1]} << 16) | (uint32_t{p[2]} << 8) | p[3];
}

absl::StatusOr<ImageHeader> ProbePng(std::string_view b) {
  // Signature (8) + IHDR length (4) + "IHDR" (4) + width (4) + height (4) + depth (1).
  if (b.size() < 25 || b.substr(12, 4) != "IHDR") {
    return absl::InvalidArgumentError("truncated or malformed PNG header");
  }
  const auto* p = reinterpret_cast<const unsigned char*>(b.data());
  ImageHeader h{ImageFormat::kPng, static_cast<int>(BigEndian32(p + 16) & 0x7fffffff),
                static_cast<int>(BigEndian32(p + 20) & 0x7fffffff), p[24]};
  return h;
}

absl::StatusOr<ImageHeader> ProbeJpeg(std::string_view b) {
  const auto* p = reinterpret_cast<const unsigned char*>(b.data());
  size_t i = 2;
  while (i + 4 <= b.size()) {
    if (p[i] != 0xFF) return absl::InvalidArgumentError("malformed JPEG marker stream");
    const unsigned char marker = p[i + 1];
    if (marker == 0xFF) {  // fill byte
      ++i;
      continue;
    }
    if (marker == 0xD8 || (marker >= 0xD0 && marker <= 0xD7) || marker == 0x01) {
      i += 2;
      continue;
    }
    const size_t len = (size_t{p[i + 2]} << 8) | p[i + 3];
    if (len < 2) return absl::InvalidArgumentError("malformed JPEG segment length");
    const bool sof =
        (marker >= 0xC0 && marker <= 0xCF) && marker != 0xC4 && marker != 0xC8 && marker != 0xCC;
    if (sof) {
      if (i + 9 > b.size()) break;
      ImageHeader h{ImageFormat::kJpeg, (int{p[i + 7]} << 8) | p[i + 8],
                    (int{p[i + 5]} << 8) | p[i + 6], 8};
      return h;
    }
    i += 2 + len;
  }
  return absl::InvalidArgumentError("JPEG has no frame header (SOF)");
}

absl::StatusOr<ImageHeader> ProbePgm(std::string_view b) {
  // P5 <ws> width <ws> height <ws> maxval <single ws>, with '#' comments.
  size_t i = 2;
  long values[3];
  for (int k = 0; k < 3; ++k) {
    for (;;) {
      while (i < b.size() && std::isspace(static_cast<unsigned char>(b[i]))) ++i;
      if (i < b.size() && b[i] == '#') {
        while (i < b.size() && b[i] != '\n') ++i;
        continue;
      }
      break;
    }
    long v = 0;
    size_t start = i;
    while (i < b.size() && std::isdigit(static_cast<unsigned char>(b[i])) && i - start < 9) {
      v = v * 10 + (b[i] - '0');
      ++i;
    }
    if (i == start) return absl::InvalidArgumentError("malformed PGM header");
    values[k] = v;
  }
  if (values[2] <= 0 || values[2] > 65535) {
    return absl::InvalidArgumentError("PGM maxval out of range");
  }
  ImageHeader h{ImageFormat::kPgm, static_cast<int>(values[0]), static_cast<int>(values[1]),
                values[2] > 255 ? 16 : 8};
  return h;
}

}  // namespace

absl::StatusOr<ImageHeader> ProbeImage(std::string_view b) {
  if (b.size() >= 8 && b.substr(0, 8) == std::string_view("\x89PNG\r\n\x1a\n", 8)) {
    return ProbePng(b);
  }
  if (b.size() >= 3 && static_cast<unsigned char>(b[0]) == 0xFF &&
      static_cast<unsigned char>(b[1]) == 0xD8) {
    return ProbeJpeg(b);
  }
  if (b.size() >= 3 && b[0] == 'P' && b[1] == '5') return ProbePgm(b);
  return absl::InvalidArgumentError("not a PNG, JPEG or binary PGM (P5) image");
}

absl::StatusOr<cv::Mat> DecodeImage(std::string_view bytes, int64_t max_pixels, int imread_flags) {
  auto header = ProbeImage(bytes);
  if (!header.ok()) return header.status();
  if (header->width <= 0 || header->height <= 0) {
    return absl::InvalidArgumentError("image has zero width or height");
  }
  const int64_t pixels = int64_t{header->width} * header->height;
  if (pixels > max_pixels) {
    return absl::InvalidArgumentError(absl::StrCat("image is ", header->width, "x", header->height,
                                                   " = ", pixels, " pixels; the limit is ",
                                                   max_pixels));
  }
  cv::Mat decoded;
  try {
    const cv::Mat buf(1, static_cast<int>(bytes.size()), CV_8U, const_cast<char*>(bytes.data()));
    decoded = cv::imdecode(buf, imread_flags);
  } catch (const cv::Exception& e) {
    return absl::InvalidArgumentError(absl::StrCat("image decoding failed: ", e.what()));
  }
  if (decoded.empty()) return absl::InvalidArgumentError("image could not be decoded");
  return decoded;
}

absl::StatusOr<std::string> EncodePng(const cv::Mat& image) {
  std::vector<uchar> buf;
  try {
    if (!cv::imencode(".png", image, buf, {cv::IMWRITE_PNG_COMPRESSION, 3})) {
      return absl::InternalError("PNG encoding failed");
    }
  } catch (const cv::Exception& e) {
    return absl::InternalError(absl::StrCat("PNG encoding failed: ", e.what()));
  }
  return std::string(buf.begin(), buf.end());
}

}  // namespace floc::core
