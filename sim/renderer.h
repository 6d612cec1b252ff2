// CPU ray caster for synthetic scenes: RGB (8-bit), metric z-depth (16-bit
// millimetres, ScanNet convention, 0 = no surface) and per-pixel surface ids,
// for any pinhole camera, height, roll and pitch.
//
// One ray per pixel through the pixel centre (u + 0.5, v + 0.5) (floc's
// pixel convention, core/observation.h), traversed over a uniform 2D grid of
// the scene's boxes and cylinders; the floor and ceiling planes bound it.
// Shading: per-surface procedural albedo, ambient light plus up to four
// point lights of the hit point's room with Lambert and (1 + d^2/d0^2)^-1
// falloff (no shadows), then gamma 2.2.
// Frames: world (metres, x right, y up, z up; see sim/camera.h for the
// camera orientation). Depth is the z coordinate in the camera frame.
// Thread-safety: a Renderer is immutable after construction; Render and
// CastPixel may be called concurrently. The Scene must outlive it.
#ifndef FLOC_SIM_RENDERER_H_
#define FLOC_SIM_RENDERER_H_

#include <Eigen/Core>
#include <cstdint>
#include <opencv2/core/mat.hpp>
#include <optional>
#include <vector>

#include "absl/status/statusor.h"
#include "core/observation.h"
#include "core/parallel.h"
#include "sim/camera.h"
#include "sim/scene.h"

namespace floc::sim {

struct RenderOptions {
  bool rgb = true;
  bool depth = true;
  bool surface_ids = false;
  absl::Status Validate() const { return absl::OkStatus(); }
};

struct RenderedFrame {
  cv::Mat rgb;          // CV_8UC3, BGR (OpenCV order)
  cv::Mat depth_mm;     // CV_16UC1, z-depth in mm, 0 = none or beyond 65.535 m
  cv::Mat surface_ids;  // CV_32SC1, see Scene's surface ids
};

struct RayHit {
  double depth = 0;     // camera z-depth, metres
  double distance = 0;  // Euclidean distance from the camera centre, metres
  int32_t surface_id = 0;
  Eigen::Vector3d point{0, 0, 0};
  Eigen::Vector3d normal{0, 0, 0};
};

class Renderer {
 public:
  explicit Renderer(const Scene& scene, double cell_size_m = 0.5);
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  // REQUIRES nothing of the camera beyond finite values; a camera outside the
  // building sees its outer walls. InvalidArgument for bad intrinsics.
  absl::StatusOr<RenderedFrame> Render(const core::PinholeIntrinsics& intrinsics,
                                       const CameraPose& camera, const RenderOptions& options = {},
                                       core::ThreadPool* pool = nullptr) const;

  // The first surface along the ray through continuous pixel coordinates
  // (u, v) (pixel centres at half-integers); nullopt if none.
  std::optional<RayHit> CastPixel(const core::PinholeIntrinsics& intrinsics,
                                  const CameraPose& camera, double u, double v) const;

  const Scene& scene() const { return scene_; }

 private:
  struct Hit {
    float t;
    int32_t id;
    int8_t axis;  // 0 x, 1 y, 2 z, 3 cylinder side
    int8_t sign;
  };
  Hit Trace(const Eigen::Vector3f& o, const Eigen::Vector3f& d) const;
  Eigen::Vector3f Shade(const Hit& h, const Eigen::Vector3f& o, const Eigen::Vector3f& d,
                        float pixel_angle) const;

  const Scene& scene_;
  float cell_ = 0.5f, gx0_ = 0, gy0_ = 0;
  int gw_ = 0, gh_ = 0;
  std::vector<int32_t> cell_start_;  // gw*gh + 1
  std::vector<int32_t> refs_;        // >= 0 box index, < 0 -(cylinder + 1)
  std::vector<uint8_t> gamma_lut_;   // linear [0, 1] in 4096 steps -> 8-bit
};

}  // namespace floc::sim

#endif  // FLOC_SIM_RENDERER_H_
