#include "core/floorplan.h"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "core/file_util.h"
#include "core/image_io.h"

namespace floc::core {

bool SameWorldFrame(const WorldFrame& a, const WorldFrame& b) {
  constexpr double kMetres = 1e-6, kRadians = 1e-9;
  return std::abs(a.resolution_m - b.resolution_m) <= 1e-12 &&
         std::abs(a.world_from_map.x - b.world_from_map.x) <= kMetres &&
         std::abs(a.world_from_map.y - b.world_from_map.y) <= kMetres &&
         std::abs(WrapAngle(a.world_from_map.yaw - b.world_from_map.yaw)) <= kRadians;
}
namespace {

enum class RosMode { kTrinary, kScale, kRaw };

absl::Status CheckSize(int width, int height, double resolution, const FloorplanLimits& limits) {
  if (!(resolution > 0) || !std::isfinite(resolution)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "floorplan resolution must be a positive number of metres per pixel, got ", resolution));
  }
  if (width <= 0 || height <= 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("floorplan is empty (", width, "x", height, " pixels)"));
  }
  if (int64_t{width} * height > limits.max_pixels) {
    return absl::InvalidArgumentError(absl::StrCat("floorplan has ", int64_t{width} * height,
                                                   " pixels; the limit is ", limits.max_pixels));
  }
  if (width * resolution > limits.max_extent_m || height * resolution > limits.max_extent_m) {
    return absl::InvalidArgumentError(absl::StrCat("floorplan is ", width * resolution, " m x ",
                                                   height * resolution, " m; the limit is ",
                                                   limits.max_extent_m, " m on each side"));
  }
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<cv::Mat> GreyLevels(const cv::Mat& image) {
  cv::Mat img = image;
  if (img.depth() == CV_16U) img.convertTo(img, CV_8U, 1.0 / 257.0);
  if (img.depth() != CV_8U) {
    return absl::InvalidArgumentError("floorplan image must have 8- or 16-bit channels");
  }
  cv::Mat grey;
  switch (img.channels()) {
    case 1:
      grey = img;
      break;
    case 3:
    case 4: {
      // ROS averages the colour channels (alpha is handled separately).
      std::vector<cv::Mat> ch;
      cv::split(img, ch);
      cv::Mat sum;
      ch[0].convertTo(sum, CV_32F);
      cv::add(sum, ch[1], sum, cv::noArray(), CV_32F);
      cv::add(sum, ch[2], sum, cv::noArray(), CV_32F);
      sum.convertTo(grey, CV_8U, 1.0 / 3.0);
      break;
    }
    default:
      return absl::InvalidArgumentError(
          absl::StrCat("floorplan image has ", img.channels(), " channels; need 1, 3 or 4"));
  }
  return grey;
}

namespace {

absl::StatusOr<Floorplan> FromImageWithMode(const cv::Mat& image, double resolution,
                                            const Pose2& world_from_map, bool row0_is_top,
                                            const OccupancyThresholds& t, RosMode mode,
                                            const FloorplanLimits& limits) {
  if (image.empty()) return absl::InvalidArgumentError("floorplan image is empty");
  if (auto s = t.Validate(); !s.ok()) return s;
  if (auto s = CheckSize(image.cols, image.rows, resolution, limits); !s.ok()) return s;
  auto grey = GreyLevels(image);
  if (!grey.ok()) return grey.status();
  cv::Mat alpha;
  if (image.channels() == 4 && mode == RosMode::kScale) {
    cv::extractChannel(image, alpha, 3);
    if (alpha.depth() == CV_16U) alpha.convertTo(alpha, CV_8U, 1.0 / 257.0);
  }
  const int w = image.cols, h = image.rows;
  std::vector<Occupancy> cells(static_cast<size_t>(w) * h);
  for (int r = 0; r < h; ++r) {
    const uint8_t* row = grey->ptr<uint8_t>(r);
    const int iy = row0_is_top ? h - 1 - r : r;
    for (int c = 0; c < w; ++c) {
      Occupancy o;
      if (!alpha.empty() && alpha.at<uint8_t>(r, c) < 255) {
        o = Occupancy::kUnknown;
      } else if (mode == RosMode::kRaw) {
        const double v = row[c];
        o = v > t.occupied_thresh * 100 && v <= 100 ? Occupancy::kOccupied
            : v < t.free_thresh * 100               ? Occupancy::kFree
                                                    : Occupancy::kUnknown;
      } else {
        const double p = t.negate ? row[c] / 255.0 : (255.0 - row[c]) / 255.0;
        o = p > t.occupied_thresh ? Occupancy::kOccupied
            : p < t.free_thresh   ? Occupancy::kFree
                                  : Occupancy::kUnknown;
      }
      cells[static_cast<size_t>(iy) * w + c] = o;
    }
  }
  return Floorplan::FromOccupancy(w, h, resolution, world_from_map, std::move(cells), limits);
}

absl::StatusOr<Floorplan> ParseRosYaml(const std::string& yaml_text, const std::string& yaml_dir,
                                       const std::string* image_bytes,
                                       const FloorplanLimits& limits) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::Exception& e) {
    return absl::InvalidArgumentError(absl::StrCat("malformed map YAML: ", e.what()));
  }
  if (!root.IsMap()) return absl::InvalidArgumentError("map YAML must be a mapping");
  try {
    for (const char* key : {"image", "resolution", "origin"}) {
      if (!root[key]) {
        return absl::InvalidArgumentError(absl::StrCat("map YAML lacks required key '", key, "'"));
      }
    }
    const double resolution = root["resolution"].as<double>();
    const YAML::Node origin = root["origin"];
    if (!origin.IsSequence() || origin.size() != 3) {
      return absl::InvalidArgumentError("map YAML 'origin' must be [x, y, yaw]");
    }
    const Pose2 world_from_map{origin[0].as<double>(), origin[1].as<double>(),
                               origin[2].as<double>()};
    if (!world_from_map.IsFinite()) {
      return absl::InvalidArgumentError("map YAML 'origin' must be finite");
    }
    OccupancyThresholds t;
    if (root["negate"]) {
      const int negate = root["negate"].as<int>();
      if (negate != 0 && negate != 1) {
        return absl::InvalidArgumentError("map YAML 'negate' must be 0 or 1");
      }
      t.negate = negate == 1;
    }
    if (root["occupied_thresh"]) t.occupied_thresh = root["occupied_thresh"].as<double>();
    if (root["free_thresh"]) t.free_thresh = root["free_thresh"].as<double>();
    RosMode mode = RosMode::kTrinary;
    if (root["mode"]) {
      const std::string m = root["mode"].as<std::string>();
      if (m == "trinary") {
        mode = RosMode::kTrinary;
      } else if (m == "scale") {
        mode = RosMode::kScale;
      } else if (m == "raw") {
        mode = RosMode::kRaw;
      } else {
        return absl::InvalidArgumentError(
            absl::StrCat("map YAML 'mode' must be trinary, scale or raw, got '", m, "'"));
      }
    }
    std::string bytes_storage;
    const std::string* bytes = image_bytes;
    if (bytes == nullptr) {
      std::filesystem::path image_path(root["image"].as<std::string>());
      if (image_path.is_relative()) image_path = std::filesystem::path(yaml_dir) / image_path;
      auto read = ReadFile(image_path.string(), int64_t{1} << 31);
      if (!read.ok()) {
        return absl::Status(read.status().code(),
                            absl::StrCat("map image: ", read.status().message()));
      }
      bytes_storage = std::move(*read);
      bytes = &bytes_storage;
    }
    auto image = DecodeImage(*bytes, limits.max_pixels, cv::IMREAD_UNCHANGED);
    if (!image.ok()) {
      return absl::InvalidArgumentError(absl::StrCat("map image: ", image.status().message()));
    }
    return FromImageWithMode(*image, resolution, world_from_map, /*row0_is_top=*/true, t, mode,
                             limits);
  } catch (const YAML::Exception& e) {
    return absl::InvalidArgumentError(absl::StrCat("malformed map YAML: ", e.what()));
  }
}

}  // namespace

absl::Status FloorplanLimits::Validate() const {
  if (max_pixels <= 0) return absl::InvalidArgumentError("FloorplanLimits.max_pixels must be > 0");
  if (!(max_extent_m > 0)) {
    return absl::InvalidArgumentError("FloorplanLimits.max_extent_m must be > 0");
  }
  return absl::OkStatus();
}

absl::Status OccupancyThresholds::Validate() const {
  if (!(occupied_thresh >= 0 && occupied_thresh <= 1)) {
    return absl::InvalidArgumentError("occupied_thresh must be in [0, 1]");
  }
  if (!(free_thresh >= 0 && free_thresh <= 1)) {
    return absl::InvalidArgumentError("free_thresh must be in [0, 1]");
  }
  if (free_thresh > occupied_thresh) {
    return absl::InvalidArgumentError("free_thresh must not exceed occupied_thresh");
  }
  return absl::OkStatus();
}

absl::StatusOr<Floorplan> Floorplan::FromImage(const cv::Mat& image, double resolution_m,
                                               const Pose2& world_from_map, bool row0_is_top,
                                               const OccupancyThresholds& thresholds,
                                               const FloorplanLimits& limits) {
  return FromImageWithMode(image, resolution_m, world_from_map, row0_is_top, thresholds,
                           RosMode::kTrinary, limits);
}

absl::StatusOr<Floorplan> Floorplan::FromOccupancy(int width, int height, double resolution_m,
                                                   const Pose2& world_from_map,
                                                   std::vector<Occupancy> cells,
                                                   const FloorplanLimits& limits) {
  if (auto s = limits.Validate(); !s.ok()) return s;
  if (auto s = CheckSize(width, height, resolution_m, limits); !s.ok()) return s;
  if (cells.size() != static_cast<size_t>(width) * height) {
    return absl::InvalidArgumentError(
        absl::StrCat("floorplan has ", cells.size(), " cells; expected ", width, "x", height));
  }
  if (!world_from_map.IsFinite()) {
    return absl::InvalidArgumentError("floorplan origin must be finite");
  }
  bool any_free = false;
  for (Occupancy o : cells) {
    if (static_cast<uint8_t>(o) > 2) return absl::InvalidArgumentError("bad occupancy value");
    any_free |= o == Occupancy::kFree;
  }
  if (!any_free) return absl::InvalidArgumentError("floorplan has no free space");
  Floorplan f;
  f.width_ = width;
  f.height_ = height;
  f.resolution_ = resolution_m;
  f.world_from_map_ = world_from_map;
  f.cells_ = std::move(cells);
  f.ComputeHash();
  return f;
}

void Floorplan::ComputeHash() {
  std::string data = absl::StrCat("floc-floorplan-v1 ", width_, " ", height_, " ");
  for (double v : {resolution_, world_from_map_.x, world_from_map_.y, world_from_map_.yaw}) {
    char b[sizeof(double)];
    std::memcpy(b, &v, sizeof(double));
    data.append(b, sizeof(double));
  }
  data.append(reinterpret_cast<const char*>(cells_.data()), cells_.size());
  content_hash_ = Sha256Hex(data);
}

cv::Mat Floorplan::ToImage() const {
  cv::Mat img(height_, width_, CV_8U);
  for (int iy = 0; iy < height_; ++iy) {
    uint8_t* row = img.ptr<uint8_t>(height_ - 1 - iy);
    for (int ix = 0; ix < width_; ++ix) {
      const Occupancy o = at(ix, iy);
      row[ix] = o == Occupancy::kFree ? 255 : o == Occupancy::kOccupied ? 0 : 205;
    }
  }
  return img;
}

absl::StatusOr<Floorplan> LoadRosMap(const std::string& yaml_path, const FloorplanLimits& limits) {
  auto text = ReadFile(yaml_path, 1 << 20);
  if (!text.ok()) return text.status();
  return ParseRosYaml(*text, std::filesystem::path(yaml_path).parent_path().string(), nullptr,
                      limits);
}

absl::StatusOr<double> RosMapResolution(const std::string& yaml_text) {
  try {
    const YAML::Node root = YAML::Load(yaml_text);
    if (!root.IsMap() || !root["resolution"]) {
      return absl::InvalidArgumentError("map YAML lacks required key 'resolution'");
    }
    const double resolution = root["resolution"].as<double>();
    if (!(resolution > 0) || !std::isfinite(resolution)) {
      return absl::InvalidArgumentError(
          absl::StrCat("map YAML 'resolution' must be > 0 metres per pixel, got ", resolution));
    }
    return resolution;
  } catch (const YAML::Exception& e) {
    return absl::InvalidArgumentError(absl::StrCat("malformed map YAML: ", e.what()));
  }
}

absl::StatusOr<Floorplan> ParseRosMap(const std::string& yaml_text, const std::string& image_bytes,
                                      const FloorplanLimits& limits) {
  return ParseRosYaml(yaml_text, "", &image_bytes, limits);
}

absl::StatusOr<Floorplan> DecodeF3LocMap(const std::string& png_bytes,
                                         const FloorplanLimits& limits, double resolution_m) {
  auto image = DecodeImage(png_bytes, limits.max_pixels, cv::IMREAD_GRAYSCALE);
  if (!image.ok()) {
    return absl::InvalidArgumentError(absl::StrCat("F3Loc map: ", image.status().message()));
  }
  if (auto s = CheckSize(image->cols, image->rows, resolution_m, limits); !s.ok()) return s;
  const int w = image->cols, h = image->rows;
  std::vector<Occupancy> cells(static_cast<size_t>(w) * h);
  for (int r = 0; r < h; ++r) {
    const uint8_t* row = image->ptr<uint8_t>(r);
    for (int c = 0; c < w; ++c) {
      // Row 0 is the top (see floorplan.h: F3Loc's frame is mirrored in y).
      cells[static_cast<size_t>(h - 1 - r) * w + c] =
          row[c] == 255 ? Occupancy::kFree : Occupancy::kOccupied;
    }
  }
  const Pose2 origin{-0.5 * w * resolution_m, -0.5 * h * resolution_m, 0.0};
  return Floorplan::FromOccupancy(w, h, resolution_m, origin, std::move(cells), limits);
}

absl::StatusOr<Floorplan> LoadF3LocMap(const std::string& png_path, const FloorplanLimits& limits,
                                       double resolution_m) {
  auto bytes = ReadFile(png_path, int64_t{1} << 31);
  if (!bytes.ok()) return bytes.status();
  return DecodeF3LocMap(*bytes, limits, resolution_m);
}

absl::Status WriteRosMap(const Floorplan& floorplan, const std::string& yaml_path,
                         const std::string& image_file_name) {
  auto png = EncodePng(floorplan.ToImage());
  if (!png.ok()) return png.status();
  const std::filesystem::path dir = std::filesystem::path(yaml_path).parent_path();
  if (auto s = WriteFileAtomic((dir / image_file_name).string(), *png); !s.ok()) return s;
  const Pose2& o = floorplan.world_from_map();
  const std::string yaml =
      absl::StrCat("image: ", image_file_name, "\nresolution: ", floorplan.resolution(),
                   "\norigin: [", o.x, ", ", o.y, ", ", o.yaw,
                   "]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n", "mode: trinary\n");
  return WriteFileAtomic(yaml_path, yaml);
}

absl::Status WriteF3LocMap(const Floorplan& floorplan, const std::string& png_path) {
  const double res = floorplan.resolution();
  const Pose2& o = floorplan.world_from_map();
  if (std::abs(res - kF3LocMapResolution) > 1e-12 || o.yaw != 0.0 ||
      std::abs(o.x + 0.5 * floorplan.width() * res) > 1e-9 ||
      std::abs(o.y + 0.5 * floorplan.height() * res) > 1e-9) {
    return absl::InvalidArgumentError(
        "F3Loc map.png needs 0.01 m/px and the world origin at the image centre");
  }
  cv::Mat img(floorplan.height(), floorplan.width(), CV_8U);
  for (int iy = 0; iy < floorplan.height(); ++iy) {
    uint8_t* row = img.ptr<uint8_t>(floorplan.height() - 1 - iy);  // row 0 = top
    for (int ix = 0; ix < floorplan.width(); ++ix) row[ix] = floorplan.IsFree(ix, iy) ? 255 : 0;
  }
  auto png = EncodePng(img);
  if (!png.ok()) return png.status();
  return WriteFileAtomic(png_path, *png);
}

}  // namespace floc::core
