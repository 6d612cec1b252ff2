// Camera trajectories through synthetic buildings in the styles of F3Loc's
// Gibson datasets, with hand-held jitter and visual-inertial odometry drift.
//  * kForward (Gibson(f)): independent 4-frame chunks of forward motion.
//  * kGeneral (Gibson(g)): 4-frame chunks of general motion including
//    turning in place and sideways steps.
//  * kTour (Gibson(t)): one long walk (hundreds to thousands of frames)
//    through doors and corridors between random rooms, planned with A* on
//    the walkable grid and shortened by line-of-sight.
// Every camera position lies on walkable cells (clear of walls and
// furniture by the scene's clearance).
// Frames and units: world frame, metres, radians (yaw CCW from +x). The
// odometry is a separate frame that starts at the identity at frame 0;
// compare consecutive odometry poses (core::RelativePose) with the ground
// truth's to see the drift.
// Thread-safety: pure functions.
#ifndef FLOC_SIM_TRAJECTORY_H_
#define FLOC_SIM_TRAJECTORY_H_

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/geometry.h"
#include "sim/camera.h"
#include "sim/scene.h"

namespace floc::sim {

enum class TrajectoryKind { kForward, kGeneral, kTour };
const char* TrajectoryKindName(TrajectoryKind kind);  // "f", "g", "t"
absl::StatusOr<TrajectoryKind> ParseTrajectoryKind(const std::string& name);

struct JitterOptions {
  double height_mean_m = 1.4;  // camera height, per-sequence mean drawn around it
  double height_sequence_sigma_m = 0.1;
  double height_sigma_m = 0.015;      // frame-to-frame wobble (AR(1)) plus a 1 cm step bob
  double tilt_sigma_rad = 0.04;       // roll / pitch wobble (AR(1), stationary sigma)
  double tilt_bias_sigma_rad = 0.03;  // per-sequence roll / pitch offset
  double max_tilt_rad = 0.35;
  absl::Status Validate() const;
};

struct DriftOptions {
  bool enabled = true;
  double scale_bias_sigma = 0.02;            // per-sequence scale error (fraction)
  double scale_walk_sigma = 0.002;           // random walk of the scale per frame
  double yaw_bias_per_m_sigma = 0.005;       // rad of heading error per metre walked
  double yaw_bias_per_frame_sigma = 0.0005;  // gyro bias, rad per frame
  double yaw_noise_sigma = 0.002;            // rad per frame
  double translation_noise = 0.02;           // sigma as a fraction of the step length
  absl::Status Validate() const;
};

struct TrajectoryOptions {
  TrajectoryKind kind = TrajectoryKind::kTour;
  int frames = 300;           // multiple of 4 for kForward / kGeneral; [4, 200000]
  double step_m = 0.2;        // kTour: mean distance per frame, (0, 1]
  double max_turn_rad = 0.3;  // kTour: largest heading change per frame
  JitterOptions jitter;
  DriftOptions drift;
  absl::Status Validate() const;
};

struct TrajectoryFrame {
  std::string name;      // "<chunk 05d>-<view>" (f, g) or "<step 05d>" (t)
  int chunk = 0;         // f, g: chunk; t: step
  int view = -1;         // f, g: 0..3; t: -1
  CameraPose camera;     // ground truth
  core::Pose2 odometry;  // drifted VIO pose (odometry frame)
};

absl::StatusOr<std::vector<TrajectoryFrame>> GenerateTrajectory(const Scene& scene,
                                                                const WalkGrid& grid, uint64_t seed,
                                                                const TrajectoryOptions& options);

// Grid path from 'a' to 'b' (8-connected A*), shortened by line of sight;
// empty when unreachable. Exposed for tests.
std::vector<Eigen::Vector2d> PlanPath(const WalkGrid& grid, const Eigen::Vector2d& a,
                                      const Eigen::Vector2d& b);

}  // namespace floc::sim

#endif  // FLOC_SIM_TRAJECTORY_H_
