// Observation sources: how the evaluation turns a ground-truth frame into the
// rays the engine matches.
//  * OracleRaySource: rays cast in the floorplan from the ground-truth pose
//    (core::CastRay), the upper bound: a perfect observation model that sees
//    exactly the walls the floorplan has. Optional Gaussian range noise.
//  * DepthImageRaySource: rays from the frame's rendered depth image
//    (core::RaysFromDepthImage); it sees the furniture the floorplan lacks.
//  * DepthScanRaySource: the depth image as a virtual laser at knee height
//    (sees low furniture), for robust-cost studies.
//  * ColumnDepthRaySource: rays from F3Loc depth40 / depth160 column depths
//    (core::RaysFromColumnDepths), e.g. a dataset's ground truth or a network's
//    saved predictions.
//  * EncoderRaySource: a learned model behind core::RayEncoderInterface, fed the
//    frame's RGB image; this is where trained models plug in.
// Frames: see observation.h (bearings CCW from the optical axis, image left +).
// Thread-safety: a source is used by one evaluation thread at a time
// (EncoderRaySource forwards to an encoder that is itself thread-safe).
#ifndef FLOC_EVAL_SOURCES_H_
#define FLOC_EVAL_SOURCES_H_

#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/gravity.h"
#include "core/observation.h"
#include "core/ray_encoder.h"
#include "eval/scene.h"

namespace floc::eval {

class RaySourceInterface {
 public:
  virtual ~RaySourceInterface() = default;
  // Short identifier used in tables and file names ("oracle", "depth", ...).
  virtual std::string name() const = 0;
  // The images this source reads from a frame.
  virtual FrameRequest needs() const { return {}; }
  // Rays for frame 'frame' of 'scene'. FailedPrecondition when the frame lacks
  // what the source needs (no depth image, no RGB): the runners stop with it.
  // InvalidArgument when the observation has no usable ray: the runners count
  // the frame as a failed localization and go on.
  virtual absl::StatusOr<core::Rays> RaysFor(const SceneInterface& scene,
                                             const EvalFrame& frame) = 0;
  // Called before the first frame of every tracking segment and of every
  // single-frame evaluation: stateful (multi-frame) sources forget earlier frames.
  virtual void BeginSequence() {}
  // Frames before an evaluated frame that a single-frame evaluation feeds
  // (in order, through RaysFor, results ignored) so that a multi-frame source
  // sees the window a session would have; 0 for single-frame sources.
  virtual int context_frames() const { return 0; }
};

// Which bearings a source produces: explicit ones, or the camera's default
// matching fan (core::DefaultMatchingBearings with 'spacing_rad').
struct BearingOptions {
  std::vector<double> bearings;              // radians, image left +; empty = camera default
  double spacing_rad = 0.17453292519943295;  // 10 degrees
  absl::Status Validate() const;
};
std::vector<double> ResolveBearings(const BearingOptions& options,
                                    const core::PinholeIntrinsics& intrinsics);

struct OracleOptions {
  BearingOptions bearings;
  double max_range_m = 10.0;   // > 0; matches the ray table's clip
  double range_noise_m = 0.0;  // >= 0, Gaussian std added to each range
  uint64_t seed = 1;           // for the noise
  absl::Status Validate() const;
};

class OracleRaySource final : public RaySourceInterface {
 public:
  static absl::StatusOr<std::unique_ptr<OracleRaySource>> Create(const OracleOptions& options);
  std::string name() const override { return "oracle"; }
  absl::StatusOr<core::Rays> RaysFor(const SceneInterface& scene, const EvalFrame& frame) override;

 private:
  explicit OracleRaySource(const OracleOptions& options) : options_(options), rng_(options.seed) {}
  const OracleOptions options_;
  std::mt19937_64 rng_;
};

struct DepthImageSourceOptions {
  BearingOptions bearings;
  core::DepthToRaysOptions depth;
  absl::Status Validate() const;
};

class DepthImageRaySource final : public RaySourceInterface {
 public:
  static absl::StatusOr<std::unique_ptr<DepthImageRaySource>> Create(
      const DepthImageSourceOptions& options);
  std::string name() const override { return "depth"; }
  FrameRequest needs() const override { return {.depth = true, .rgb = false}; }
  absl::StatusOr<core::Rays> RaysFor(const SceneInterface& scene, const EvalFrame& frame) override;

 private:
  explicit DepthImageRaySource(const DepthImageSourceOptions& options) : options_(options) {}
  const DepthImageSourceOptions options_;
};

// A depth camera used as a virtual 2D laser scanner: only the points whose
// height relative to the camera lies in [band_low_m, band_high_m] (negative
// = below the camera) count, so a band at knee height sees the furniture a
// laser would (unlike DepthImageRaySource's high quantile, which recovers the
// wall behind low furniture). Within each ray's strip the range is the
// 'range_quantile' of the horizontal distances.
struct DepthScanOptions {
  BearingOptions bearings;
  double band_low_m = -1.1;   // 0.3 m above the floor for a camera at 1.4 m
  double band_high_m = -0.7;  // 0.7 m above the floor
  double range_quantile = 0.5;
  int min_pixels_per_ray = 3;
  absl::Status Validate() const;
};

class DepthScanRaySource final : public RaySourceInterface {
 public:
  static absl::StatusOr<std::unique_ptr<DepthScanRaySource>> Create(
      const DepthScanOptions& options);
  std::string name() const override { return "depth-scan"; }
  FrameRequest needs() const override { return {.depth = true, .rgb = false}; }
  absl::StatusOr<core::Rays> RaysFor(const SceneInterface& scene, const EvalFrame& frame) override;

 private:
  explicit DepthScanRaySource(const DepthScanOptions& options) : options_(options) {}
  const DepthScanOptions options_;
};

class ColumnDepthRaySource final : public RaySourceInterface {
 public:
  static absl::StatusOr<std::unique_ptr<ColumnDepthRaySource>> Create(
      const BearingOptions& options);
  std::string name() const override { return "depth40"; }
  absl::StatusOr<core::Rays> RaysFor(const SceneInterface& scene, const EvalFrame& frame) override;

 private:
  explicit ColumnDepthRaySource(const BearingOptions& options) : options_(options) {}
  const BearingOptions options_;
};

class EncoderRaySource final : public RaySourceInterface {
 public:
  // 'encoder' must be non-null; the rays come at 'bearings' (resolved per
  // frame against its intrinsics, as a session's matching fan is).
  // 'model': the observation model to run (unset = the encoder's default);
  // multi-frame models keep one encoder session, restarted by BeginSequence,
  // and are fed the ground-truth relative motion between frames (as F3Loc's
  // evaluation does).
  EncoderRaySource(std::string name, std::shared_ptr<core::RayEncoderInterface> encoder,
                   BearingOptions bearings = {},
                   std::optional<core::ObservationModel> model = std::nullopt);
  std::string name() const override { return name_; }
  FrameRequest needs() const override { return {.depth = false, .rgb = true}; }
  absl::StatusOr<core::Rays> RaysFor(const SceneInterface& scene, const EvalFrame& frame) override;
  void BeginSequence() override;
  int context_frames() const override;
  core::ObservationModel model() const { return model_; }
  // Frames encoded so far by the model that actually ran ("mono", "fused", ...).
  const std::map<std::string, int>& models_used() const { return models_used_; }

 private:
  const std::string name_;
  std::shared_ptr<core::RayEncoderInterface> encoder_;
  const BearingOptions bearings_;
  const core::ObservationModel model_;
  std::unique_ptr<core::EncoderSession> session_;
  std::map<std::string, int> models_used_;
  bool has_previous_ = false;
  core::Pose2 previous_pose_;
};

// Source kinds by name, for the CLI and suite files.
enum class SourceKind { kOracle, kDepthImage, kDepthScan, kColumnDepth, kEncoder };
// oracle | depth | depth-scan | depth40 | encoder
absl::StatusOr<SourceKind> ParseSourceKind(const std::string& name);
const char* SourceKindName(SourceKind kind);

}  // namespace floc::eval

#endif  // FLOC_EVAL_SOURCES_H_
