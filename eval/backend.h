// The seam between the evaluation and the engine it measures: a
// LocalizationBackend creates sessions on a floorplan, and a session turns
// (odometry, rays) frames into pose estimates. InProcessBackend runs
// core::Localizer in this process; a gRPC backend (against a running flocd)
// implements the same two interfaces in a separate target, so floc_eval
// itself never links gRPC.
//
// Frames: poses and relative motions as in core/localizer.h (WORLD frame of
// the floorplan; relative motion in the previous body frame).
// Thread-safety: a backend's CreateSession is thread-safe; each session is
// used by one thread at a time.
#ifndef FLOC_EVAL_BACKEND_H_
#define FLOC_EVAL_BACKEND_H_

#include <map>
#include <memory>
#include <opencv2/core/mat.hpp>
#include <optional>
#include <string>

#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "core/filter.h"
#include "core/localizer.h"
#include "core/observation.h"
#include "core/parallel.h"
#include "core/ray_caster.h"
#include "core/raymap.h"

namespace floc::eval {

struct StepOutput {
  core::PoseEstimate estimate;  // WORLD frame
  core::StageTimings timings;   // engine-reported (zero where a backend cannot tell)
  double round_trip_ms = 0;     // measured by the caller around Step()
};

class BackendSessionInterface {
 public:
  virtual ~BackendSessionInterface() = default;
  // Restart from a uniform prior (a new Gibson(t) segment).
  virtual absl::Status Reset() = 0;
  // One frame; 'relative_motion' is ignored on the first frame after Reset.
  virtual absl::StatusOr<StepOutput> Step(const std::optional<core::Pose2>& relative_motion,
                                          const core::Rays& rays) = 0;
  // The current posterior, max-pooled over heading, as a CV_32F image of the
  // ray-table grid (row 0 = the BOTTOM row of cells, cy = 0), or an empty Mat
  // when the backend cannot expose it (remote engines).
  virtual cv::Mat PosteriorImage() const { return cv::Mat(); }
  // Cell size of PosteriorImage in metres (0 when unavailable).
  virtual double posterior_cell_size() const { return 0.0; }
};

class LocalizationBackendInterface {
 public:
  virtual ~LocalizationBackendInterface() = default;
  virtual std::string name() const = 0;
  // A session on 'floorplan' (the remote backend uploads it).
  virtual absl::StatusOr<std::unique_ptr<BackendSessionInterface>> CreateSession(
      std::shared_ptr<const core::Floorplan> floorplan) = 0;
};

// What the engine precomputes per floorplan, shared by its sessions.
struct FloorplanAssets {
  std::shared_ptr<const core::RayTable> table;
  std::shared_ptr<const core::RayCaster> caster;
};

// Builds (and caches per floorplan) ray tables and casters, and runs
// core::Localizer.
class InProcessBackend final : public LocalizationBackendInterface {
 public:
  // 'pool' may be null and must outlive the backend. 'table_cache_dir' (may be
  // empty) is passed to RayTable::LoadOrBuild.
  InProcessBackend(const core::LocalizerOptions& localizer, const core::RayTableOptions& table,
                   core::ThreadPool* pool, std::string table_cache_dir = "");

  std::string name() const override { return "in-process"; }
  absl::StatusOr<std::unique_ptr<BackendSessionInterface>> CreateSession(
      std::shared_ptr<const core::Floorplan> floorplan) override;

  // The (cached) ray table and caster for 'floorplan'; also used by
  // single-frame eval.
  absl::StatusOr<FloorplanAssets> Assets(const core::Floorplan& floorplan);
  // Milliseconds spent building (or loading) ray tables so far.
  double table_build_ms() const;

  core::ThreadPool* pool() const { return pool_; }

 private:
  const core::LocalizerOptions localizer_;
  const core::RayTableOptions table_options_;
  core::ThreadPool* const pool_;
  const std::string cache_dir_;
  mutable absl::Mutex mu_;
  std::map<std::string, FloorplanAssets> assets_ ABSL_GUARDED_BY(mu_);  // by floorplan hash
  double table_build_ms_ ABSL_GUARDED_BY(mu_) = 0;
};

}  // namespace floc::eval

#endif  // FLOC_EVAL_BACKEND_H_
