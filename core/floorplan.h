// Floorplans: 2D occupancy grids of a building storey.
//
// Frames. A Floorplan has two frames, both in metres with x right, y up and
// yaw CCW from +x:
//  * the map frame: origin at the outer lower-left corner of the grid (the
//    corner of pixel column 0 on the bottom row), axes along the grid. Every
//    computation in core (ray tables, matching, the filter) uses this frame.
//  * the world frame: the frame the floorplan file defines (ROS map_server's
//    `origin: [x, y, yaw]` is the pose of the map frame in it). Clients speak
//    in the world frame; convert with WorldFromMap().
// Grid indices: ix = column (0 at left), iy = row counted from the BOTTOM
// (0 at the bottom), so pixel (ix, iy) covers map-frame
// [ix * res, (ix + 1) * res) x [iy * res, (iy + 1) * res).
//
// Thread-safety: immutable after construction; safe for concurrent reads.
#ifndef FLOC_CORE_FLOORPLAN_H_
#define FLOC_CORE_FLOORPLAN_H_

#include <cstdint>
#include <opencv2/core/mat.hpp>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/geometry.h"

namespace floc::core {

enum class Occupancy : uint8_t { kFree = 0, kOccupied = 1, kUnknown = 2 };

// How a floorplan's pixels sit in its world frame: the grid's resolution
// (metres per pixel) and the pose of the map frame in the world.
struct WorldFrame {
  double resolution_m = 0.0;
  Pose2 world_from_map;
};

// True when 'a' and 'b' place every pixel at the same world pose (within
// 1 um and 1e-9 rad): two versions of one floorplan that agree on this keep
// their world frame, so a world pose means the same place in both.
bool SameWorldFrame(const WorldFrame& a, const WorldFrame& b);

// Limits applied when loading, so that a hostile or broken file cannot make a
// process allocate without bound.
struct FloorplanLimits {
  int64_t max_pixels = 100'000'000;  // width * height
  double max_extent_m = 1000.0;      // width and height in metres
  absl::Status Validate() const;
};

// How grey levels map to occupancy (ROS map_server semantics). With
// negate = false a pixel's occupancy probability is (255 - v) / 255.
struct OccupancyThresholds {
  double occupied_thresh = 0.65;  // p > occupied_thresh -> occupied
  double free_thresh = 0.196;     // p < free_thresh -> free; otherwise unknown
  bool negate = false;
  absl::Status Validate() const;
};

// The 8-bit grey level of every pixel of an 8/16-bit, 1/3/4-channel image
// (16-bit scaled to 8, colour channels averaged as ROS map_server does; alpha
// ignored). InvalidArgument for other depths or channel counts.
absl::StatusOr<cv::Mat> GreyLevels(const cv::Mat& image);

class Floorplan {
 public:
  // Builds a floorplan from an 8-bit single-channel image (or a 3/4-channel
  // image, whose colour channels are averaged). 'row0_is_top' says whether
  // image row 0 is the top (largest y) of the map, as in ROS/PNG maps; F3Loc's
  // map.png has row 0 at the smallest y. 'world_from_map' is the map frame's
  // pose in the world frame.
  static absl::StatusOr<Floorplan> FromImage(const cv::Mat& image, double resolution_m,
                                             const Pose2& world_from_map, bool row0_is_top,
                                             const OccupancyThresholds& thresholds = {},
                                             const FloorplanLimits& limits = {});

  // Builds a floorplan from occupancy values laid out with iy = 0 at the bottom.
  static absl::StatusOr<Floorplan> FromOccupancy(int width, int height, double resolution_m,
                                                 const Pose2& world_from_map,
                                                 std::vector<Occupancy> cells,
                                                 const FloorplanLimits& limits = {});

  int width() const { return width_; }
  int height() const { return height_; }
  double resolution() const { return resolution_; }
  double width_m() const { return width_ * resolution_; }
  double height_m() const { return height_ * resolution_; }
  const Pose2& world_from_map() const { return world_from_map_; }
  WorldFrame world_frame() const { return {resolution_, world_from_map_}; }

  Occupancy at(int ix, int iy) const { return cells_[static_cast<size_t>(iy) * width_ + ix]; }
  bool InBounds(int ix, int iy) const { return ix >= 0 && iy >= 0 && ix < width_ && iy < height_; }
  // Out-of-bounds pixels count as occupied: nothing can be seen past the map.
  bool IsOccupied(int ix, int iy) const {
    return !InBounds(ix, iy) || at(ix, iy) == Occupancy::kOccupied;
  }
  bool IsFree(int ix, int iy) const { return InBounds(ix, iy) && at(ix, iy) == Occupancy::kFree; }
  const std::vector<Occupancy>& cells() const { return cells_; }

  Pose2 MapToWorld(const Pose2& map_pose) const { return world_from_map_ * map_pose; }
  Pose2 WorldToMap(const Pose2& world_pose) const { return world_from_map_.Inverse() * world_pose; }

  // Renders the floorplan as an 8-bit image, row 0 at the top: 255 free,
  // 0 occupied, 205 unknown (ROS map_server convention).
  cv::Mat ToImage() const;

  // SHA-256 hex digest of the occupancy, size, resolution and world pose.
  // Equal floorplans have equal hashes; ray-table caches are keyed by it.
  const std::string& content_hash() const { return content_hash_; }

 private:
  Floorplan() = default;
  void ComputeHash();

  int width_ = 0;
  int height_ = 0;
  double resolution_ = 0.0;
  Pose2 world_from_map_;
  std::vector<Occupancy> cells_;
  std::string content_hash_;
};

// Loads a ROS map_server map: a YAML file (image, resolution, origin, negate,
// occupied_thresh, free_thresh, mode: trinary | scale | raw) and the PGM/PNG
// image it names (relative paths are resolved against the YAML's folder).
absl::StatusOr<Floorplan> LoadRosMap(const std::string& yaml_path,
                                     const FloorplanLimits& limits = {});

// Parses ROS map YAML text with the image bytes already in memory (for
// uploads); 'image_bytes' is the encoded PGM/PNG.
absl::StatusOr<Floorplan> ParseRosMap(const std::string& yaml_text, const std::string& image_bytes,
                                      const FloorplanLimits& limits = {});

// The 'resolution' (metres per pixel) a ROS map YAML declares, without
// touching its image: lets a server bound the work a map will cost before
// decoding it. InvalidArgument for malformed YAML or a missing or
// non-positive resolution.
absl::StatusOr<double> RosMapResolution(const std::string& yaml_text);

// F3Loc's map.png: 0.01 m per pixel, 255 = free (everything else occupied),
// world origin at the image centre. Other resolutions (the same polarity
// drawn at another scale) are read with 'resolution_m'.
//
// F3Loc's frame is a MIRROR IMAGE of floc's: its poses (x, y, yaw) and the
// map's rows run along its +y (row = y / 0.01 + H / 2), and its cameras put
// image column i at heading yaw + a_i with a_i < 0 on the image left, i.e.
// image left is clockwise. A right-handed frame with left = counter-clockwise
// (floc's) is obtained by flipping y: floc reads map.png with row 0 as the
// TOP (largest y) and converts F3Loc poses with WorldFromF3LocPose
// (x, -y, -yaw); relative motions convert the same way. With these, F3Loc's
// own formulas hold on its files and floc's bearings hold on floc's frames.
inline constexpr double kF3LocMapResolution = 0.01;
absl::StatusOr<Floorplan> LoadF3LocMap(const std::string& png_path,
                                       const FloorplanLimits& limits = {},
                                       double resolution_m = kF3LocMapResolution);
absl::StatusOr<Floorplan> DecodeF3LocMap(const std::string& png_bytes,
                                         const FloorplanLimits& limits = {},
                                         double resolution_m = kF3LocMapResolution);
inline Pose2 WorldFromF3LocPose(const Pose2& f3loc) {
  return {f3loc.x, -f3loc.y, WrapAngle(-f3loc.yaw)};
}
inline Pose2 F3LocFromWorldPose(const Pose2& world) {
  return {world.x, -world.y, WrapAngle(-world.yaw)};
}

// Writes a floorplan as ROS map_server YAML + PNG (trinary, negate 0).
// Both files are written atomically. 'image_file_name' is relative to the YAML.
absl::Status WriteRosMap(const Floorplan& floorplan, const std::string& yaml_path,
                         const std::string& image_file_name);

// Writes F3Loc's map.png (requires resolution 0.01 and an identity rotation
// with the origin at the centre; otherwise returns InvalidArgument).
absl::Status WriteF3LocMap(const Floorplan& floorplan, const std::string& png_path);

}  // namespace floc::core

#endif  // FLOC_CORE_FLOORPLAN_H_
