// ScanNet-style RGB-D layout: writer, streaming reader, and the scene
// surface as a PLY point cloud.
//
// One scan folder <root>/<scan>/ (scan = "scene<building 04d>_<sequence 02d>"):
//   color/<i>.jpg (or .png)      8-bit colour
//   depth/<i>.png                16-bit z-depth in millimetres, 0 = none
//   pose/<i>.txt                 4x4 camera-to-world (camera OpenCV x right, y down,
//                                z forward; world x right, y up, z up, floor z = 0)
//   gravity/<i>.txt              gravity (down) in the camera frame, unit
//   intrinsic/intrinsic_color.txt, intrinsic_depth.txt  4x4 K (fx, fy, cx - 0.5, cy - 0.5)
//   intrinsic/extrinsic_color.txt, extrinsic_depth.txt  4x4 identity
//   <scan>.txt                   ScanNet meta (sizes, intrinsics, frame counts)
//   <scan>_points.ply            surface points (first scan of each building)
// ScanNet's intrinsics use pixel-centre coordinates (centre of pixel 0 is 0),
// floc's the pixel corner; the files hold ScanNet's convention and the reader
// converts back.
// Thread-safety: ScanNetScanWriter::WriteFrame may be called concurrently for
// distinct indices; the reader is immutable after Open.
#ifndef FLOC_SIM_DATASET_SCANNET_H_
#define FLOC_SIM_DATASET_SCANNET_H_

#include <Eigen/Core>
#include <memory>
#include <opencv2/core/mat.hpp>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/floorplan.h"
#include "core/observation.h"
#include "sim/dataset_f3loc.h"
#include "sim/scene.h"

namespace floc::sim {

struct ScanNetWriterOptions {
  bool jpeg_color = true;  // color/<i>.jpg (ScanNet's own); false = PNG
  int jpeg_quality = 95;   // [50, 100]
  int png_compression = 3;
  absl::Status Validate() const;
};

class ScanNetScanWriter {
 public:
  static absl::StatusOr<std::unique_ptr<ScanNetScanWriter>> Create(
      const std::string& scan_dir, const core::PinholeIntrinsics& intrinsics, size_t num_frames,
      const ScanNetWriterOptions& options);
  // Frame 'index' becomes color/<index>.jpg etc. (ScanNet numbers frames 0..N-1).
  absl::Status WriteFrame(size_t index, const FrameRecord& frame);
  absl::Status Finish();  // intrinsics, extrinsics, meta file

 private:
  ScanNetScanWriter() = default;
  std::string dir_;
  core::PinholeIntrinsics intrinsics_;
  ScanNetWriterOptions options_;
  size_t num_frames_ = 0;
};

struct ScanNetFrame {
  cv::Mat color;     // 8UC3 BGR
  cv::Mat depth_mm;  // 16UC1
  Eigen::Matrix4d camera_to_world = Eigen::Matrix4d::Identity();
  Eigen::Vector3d gravity{0, 1, 0};  // camera frame (from gravity/ or from the pose)
};

class ScanNetScanReader {
 public:
  static absl::StatusOr<ScanNetScanReader> Open(const std::string& scan_dir);
  size_t num_frames() const { return num_frames_; }
  const core::PinholeIntrinsics& intrinsics() const { return intrinsics_; }  // floc convention
  absl::StatusOr<ScanNetFrame> ReadFrame(size_t i) const;
  absl::StatusOr<Eigen::Matrix4d> ReadPose(size_t i) const;

 private:
  std::string dir_, color_ext_;
  size_t num_frames_ = 0;
  core::PinholeIntrinsics intrinsics_;
};

// Lists scan folders (sorted) under a ScanNet-style root.
absl::StatusOr<std::vector<std::string>> ListScanNetScans(const std::string& root);

struct PointCloudOptions {
  double spacing_m = 0.02;  // sample spacing on every surface, [0.005, 0.5]
  bool ceiling = true;
  absl::Status Validate() const;
};

struct SurfacePoint {
  Eigen::Vector3f position, normal;
  uint8_t r = 0, g = 0, b = 0;
  int32_t surface_id = 0;
};

// Samples every visible surface of the scene on a regular grid: floor and
// ceiling over the free floor, wall faces that face free space, furniture.
// 'world_map' (any resolution, the finer the better; 0.01 m) decides which
// floor and wall samples face free space. Deterministic.
absl::StatusOr<std::vector<SurfacePoint>> SampleSurfacePoints(const Scene& scene,
                                                              const core::Floorplan& world_map,
                                                              const PointCloudOptions& options);
// Binary little-endian PLY: float x y z nx ny nz, uchar red green blue, int surface.
absl::Status WritePly(const std::string& path, const std::vector<SurfacePoint>& points);
absl::StatusOr<std::vector<SurfacePoint>> ReadPly(const std::string& path);

}  // namespace floc::sim

#endif  // FLOC_SIM_DATASET_SCANNET_H_
