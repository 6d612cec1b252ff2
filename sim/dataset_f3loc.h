// F3Loc's Gibson dataset layout: writer and streaming reader.
//
// Layout of one dataset root (see docs/sim.md for every file):
//   <root>/split.yaml                 train / val / test scene lists
//   <root>/<scene>/map.png            0.01 m/px, 255 free, origin at image centre, row = F3Loc y
//   <root>/<scene>/poses.txt          "x y yaw" per image, F3Loc frame, name order
//   <root>/<scene>/depth40.txt        40 camera z-depths per image (floorplan ray casts)
//   <root>/<scene>/depth160.txt       160 of them
//   <root>/<scene>/rgb/<name>.png     8-bit colour; <chunk 05d>-<view>.png (f, g) or <step 05d>.png
//   (t)
// floc extras (F3Loc's tools ignore them):
//   depth/<name>.png (16-bit mm z-depth, 0 = none), surface/<name>.png (16-bit surface ids),
//   gravity.txt ("gx gy gz", unit, camera frame, pointing down), camera.txt ("height roll pitch"),
//   odometry.txt (VIO-drifted "x y yaw", F3Loc frame), intrinsics.txt ("fx fy cx cy width height"),
//   map_ros.yaml + map_ros.png (ROS map_server map in the floc world frame), scene.json.
//
// Frames. F3Loc's code casts the ray of image column i (left to right) at
// heading yaw + a_i with a_i = atan((i - 19.5) / (40 F_W)), NEGATIVE on the
// image left: its (x, y, yaw) frame is mirrored with respect to a right-handed
// top view (floc's world: x right, y up, image left = CCW = positive
// bearing). Rendered images are physical, so the F3Loc files use
//   x_f3loc = x_world, y_f3loc = -y_world, yaw_f3loc = -yaw_world,
// i.e. map.png's row 0 is the building's top (largest world y), as in a
// normal top-view picture. The reader undoes this: every pose and map it
// returns is in floc's world frame (metres, x right, y up, yaw CCW from +x),
// consistent with core's left-positive bearings (core::ColumnBearings,
// core::RaysFromColumnDepths) applied to the images and depth columns as
// they are. Real Gibson data read with this reader gets the same treatment.
//
// Thread-safety: F3LocDatasetReader and F3LocScene are immutable after
// creation and safe for concurrent reads; F3LocSceneWriter::WriteFrame may be
// called concurrently for distinct frame indices, Finish once at the end.
#ifndef FLOC_SIM_DATASET_F3LOC_H_
#define FLOC_SIM_DATASET_F3LOC_H_

#include <Eigen/Core>
#include <memory>
#include <opencv2/core/mat.hpp>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "core/floorplan.h"
#include "core/geometry.h"
#include "core/observation.h"
#include "sim/camera.h"

namespace floc::sim {

// F3Loc-frame <-> floc world-frame pose conversion (the mirror above).
using core::F3LocFromWorldPose;  // the F3Loc frame convention lives in core/floorplan.h
using core::WorldFromF3LocPose;

// One image of a scene. Images are read lazily (F3LocScene::ReadRgb).
struct F3LocFrame {
  std::string name;                        // "00012-3" (f, g) or "00012" (t)
  int chunk = -1;                          // f, g: chunk index; t: step index
  int view = -1;                           // f, g: 0..3 (3 = reference frame); t: -1
  std::string rgb_path;                    // absolute or root-relative path as found
  std::string depth_path;                  // floc extra; empty when the file is absent
  core::Pose2 pose;                        // ground truth, floc WORLD frame
  std::vector<double> depth40;             // camera z-depths, left to right; empty if absent
  std::vector<double> depth160;            // idem
  std::optional<Eigen::Vector3d> gravity;  // camera frame, unit, down (gravity.txt)
  std::optional<double> camera_height;     // metres (camera.txt)
  std::optional<double> roll, pitch;       // radians (camera.txt)
  std::optional<core::Pose2> odometry;     // VIO pose, odometry frame in world conventions
};

struct F3LocScene {
  std::string name;
  std::string path;  // scene folder
  // The floorplan in the floc world frame (map.png flipped to row 0 = top).
  std::shared_ptr<const core::Floorplan> map;
  // From intrinsics.txt, else F3Loc's Gibson camera (640x480, f = 240).
  core::PinholeIntrinsics intrinsics;
  bool intrinsics_from_file = false;
  std::vector<F3LocFrame> frames;  // in name order

  // BGR 8UC3 image of frame i.
  absl::StatusOr<cv::Mat> ReadRgb(size_t i) const;
  // CV_16U millimetre depth of frame i (NotFound when the scene has no depth/).
  absl::StatusOr<cv::Mat> ReadDepth(size_t i) const;
};

struct F3LocReadOptions {
  bool load_map = true;                // decode map.png (the slowest part of LoadScene)
  bool require_depth_columns = false;  // fail when depth40.txt is missing
  core::FloorplanLimits limits;
  absl::Status Validate() const;
};

class F3LocDatasetReader {
 public:
  // 'root' holds split.yaml and one folder per scene. Without split.yaml the
  // scenes are the sub-folders holding poses.txt, all listed as "test".
  static absl::StatusOr<F3LocDatasetReader> Open(const std::string& root);

  const std::string& root() const { return root_; }
  // All scenes: train, then val, then test (each in file order, no repeats).
  const std::vector<std::string>& scenes() const { return scenes_; }
  // Scenes of one split: "train", "val" or "test" (empty when unknown).
  const std::vector<std::string>& split(const std::string& which) const;
  absl::StatusOr<F3LocScene> LoadScene(const std::string& name,
                                       const F3LocReadOptions& options = {}) const;

 private:
  std::string root_;
  std::vector<std::string> scenes_, train_, val_, test_, empty_;
};

// ---------------------------------------------------------------- writing

// Everything known about one rendered frame.
struct FrameRecord {
  std::string name;      // "00012-3" or "00012"
  CameraPose camera;     // ground truth, world frame
  core::Pose2 odometry;  // VIO-drifted pose, odometry frame (world conventions)
  cv::Mat rgb;           // 8UC3 BGR
  cv::Mat depth_mm;      // 16UC1, optional (empty = not written)
  cv::Mat surface_ids;   // 32SC1, optional
};

struct F3LocWriterOptions {
  bool write_depth_images = true;
  bool write_surface_ids = false;
  int png_compression = 3;  // 0..9; fixed so that output is byte-identical
  double ray_max_range_m = 100.0;
  absl::Status Validate() const;
};

class F3LocSceneWriter {
 public:
  // 'world_map' is the scene's floorplan in the world frame at 0.01 m/px
  // with the world origin at the grid centre (Building::Rasterize does so).
  static absl::StatusOr<std::unique_ptr<F3LocSceneWriter>> Create(
      const std::string& scene_dir, std::shared_ptr<const core::Floorplan> world_map,
      const core::PinholeIntrinsics& intrinsics, size_t num_frames,
      const F3LocWriterOptions& options);

  // Writes the frame's images and keeps its text lines; 'index' in [0, num_frames).
  absl::Status WriteFrame(size_t index, const FrameRecord& frame);
  // Writes map.png, poses.txt, depth40/160.txt and the extra text files.
  absl::Status Finish();

 private:
  F3LocSceneWriter() = default;
  std::string dir_;
  std::shared_ptr<const core::Floorplan> map_;
  core::PinholeIntrinsics intrinsics_;
  F3LocWriterOptions options_;
  size_t num_frames_ = 0;  // lines_.size(), constant after Create
  absl::Mutex mu_;
  struct Lines {
    bool done = false;
    std::string name, pose, depth40, depth160, gravity, camera, odometry;
  };
  std::vector<Lines> lines_ ABSL_GUARDED_BY(mu_);
};

// Writes <root>/split.yaml.
absl::Status WriteF3LocSplit(const std::string& root, const std::vector<std::string>& train,
                             const std::vector<std::string>& val,
                             const std::vector<std::string>& test);

// F3Loc's ground-truth column depths: for n columns of 'intrinsics' (core
// ColumnBearings), CastRay(world_map, camera, yaw + bearing) * cos(bearing).
std::vector<double> FloorplanColumnDepths(const core::Floorplan& world_map,
                                          const core::Pose2& world_pose,
                                          const core::PinholeIntrinsics& intrinsics, int n,
                                          double max_range_m);

}  // namespace floc::sim

#endif  // FLOC_SIM_DATASET_F3LOC_H_
