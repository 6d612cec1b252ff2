// One localization session: a core::Localizer (histogram filter) over one
// floorplan version, plus what the stream protocol needs (last sequence
// number, last gravity for projecting VIO motion, counters).
//
// Frames: poses in the floorplan WORLD frame (metres, x right, y up, yaw CCW
// from +x); gravity in the OpenCV camera frame (x right, y down, z forward);
// VIO motion T_prev_curr between camera frames (see conversions.h).
// Thread-safety: thread-safe; every call takes the session's own mutex, so
// frames of one session are processed one at a time while different
// sessions run in parallel.
#ifndef FLOC_SERVER_SESSION_H_
#define FLOC_SERVER_SESSION_H_

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"
#include "core/gravity.h"
#include "core/localizer.h"
#include "core/parallel.h"
#include "core/ray_encoder.h"
#include "core/scale_calibration.h"
#include "server/floorplan_registry.h"
#include "server/frame.h"
#include "server/posterior.h"

namespace floc::server {

struct PoseHintSpec {
  core::Pose2 pose;  // world frame
  double sigma_m = 0;
  double sigma_rad = 0;
};

// A validated CreateSession request.
struct SessionSpec {
  std::string floorplan_id;
  std::string floorplan_version;  // empty = current
  core::PinholeIntrinsics intrinsics;
  ObservationKind kind = ObservationKind::kDepth;
  std::optional<PoseHintSpec> hint;
  core::LocalizerOptions localizer;
  // Whether a client or the operator set the likelihood scale (then a model's
  // calibrated scale does not replace it).
  bool likelihood_scale_set = false;
  bool likelihood_cost_set = false;  // likewise for the robust cost
  // Likewise for the cost cap and wall crossing (an approximate floorplan's
  // plan-tolerant preset keeps what was set).
  bool truncation_set = false;
  bool wall_crossing_set = false;
  // Resolved in Session::Create: the floorplan is approximate, so the
  // plan-tolerant preset applies (SessionInfo.plan_tolerant).
  bool plan_tolerant = false;
  // Matching-fan spacing, radians; unset = core::DefaultMatchingBearings' 10 deg.
  std::optional<double> ray_spacing_rad;
  // RGB sessions: the observation model asked for; unset = the encoder's default.
  std::optional<core::ObservationModel> observation_model;
  // The principal that created the session (server/auth.h); "" with auth off.
  std::string owner;
  // Plan-scale calibration (CreateSessionRequest.scale_calibration).
  std::optional<core::ScaleCalibrationOptions> scale_calibration;
  // The id to use (client-chosen or a resumed session's); empty = drawn.
  std::string session_id;
  // Resuming (CreateSessionRequest.resume_token): frames continue above
  // 'last_sequence', and the first frame's relative_pose is projected with
  // the old session's last gravity.
  struct Resume {
    uint64_t last_sequence = 0;
    Eigen::Vector3d last_gravity{0, 1, 0};
    // Set when the session may start on a newer version of the floorplan
    // than floorplan_version: the token's world frame, which that version
    // must share (options resume.follow_new_versions).
    std::optional<core::WorldFrame> follow_frame;
  };
  std::optional<Resume> resume;
};

// An RGB session's spec with the encoder's calibrated matching applied: its
// cost, its scale unless likelihood_scale_set, its fan spacing.
SessionSpec WithEncoderMatching(const SessionSpec& spec, const core::EncoderMatching& matching);
// 'spec' with the plan-tolerant preset applied where nothing was set
// explicitly, and plan_tolerant set (an approximate floorplan's sessions;
// after WithEncoderMatching, whose cost and scale it replaces).
SessionSpec WithPlanTolerance(const SessionSpec& spec);

struct FrameResult {
  std::string floorplan_id;
  uint64_t sequence = 0;
  Eigen::Vector3d gravity{0, 1, 0};  // the frame's (camera frame, normalised)
  double timestamp_s = 0;
  core::LocalizationResult result;  // world frame
  double queue_ms = 0, decode_ms = 0, rays_ms = 0, total_ms = 0;
  std::string floorplan_version;
  core::WorldFrame floorplan_frame;  // the version's
  std::string model_version;
  // RGB sessions: what produced the rays and why it is not the session's model.
  std::optional<core::ObservationModel> observation_model;
  std::string observation_fallback;
};

struct SessionSnapshot {
  std::string session_id;
  std::string floorplan_id;
  std::string floorplan_version;
  ObservationKind kind = ObservationKind::kDepth;
  std::string model_version;
  uint64_t frames = 0;
  uint64_t last_sequence = 0;
  core::TrackStatus status = core::TrackStatus::kConverging;
  std::optional<core::Pose2> last_pose;
  absl::Time created, last_active;
  int num_rays = 0;
  std::optional<core::ObservationModel> observation_model;  // RGB sessions
  int window_frames = 0;                                    // multi-frame window now
  size_t encoder_state_bytes = 0;
  size_t belief_bytes = 0;  // the histogram filter's state now
  bool belief_windowed = false;
  bool plan_tolerant = false;                // SessionSpec::plan_tolerant
  std::optional<core::ScaleEstimate> scale;  // calibration sessions
  double plan_resolution_m = 0;
};

// Frame sequence numbers: strictly increasing, at most kMaxSequence, and no
// more than kMaxSequenceStep past the session's last accepted one.
inline constexpr uint64_t kMaxSequence = (uint64_t{1} << 63) - 1;
inline constexpr uint64_t kMaxSequenceStep = uint64_t{1} << 48;

class Session {
 public:
  // 'encoder' (nullable, not owned, must outlive the session) is required for
  // RGB sessions; 'compute' (nullable) parallelises the kernels.
  static absl::StatusOr<std::unique_ptr<Session>> Create(
      std::string id, const SessionSpec& spec, std::shared_ptr<const FloorplanEntry> floorplan,
      core::RayEncoderInterface* encoder, core::ThreadPool* compute, FrameLimits limits);
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;

  // Decodes the observation, projects the motion, runs one filter step.
  // InvalidArgument / ResourceExhausted / FailedPrecondition as documented
  // in localization.proto; the session state is unchanged on error.
  absl::StatusOr<FrameResult> ProcessFrame(const FrameInput& frame) ABSL_LOCKS_EXCLUDED(mu_);
  SessionSnapshot Snapshot() const ABSL_LOCKS_EXCLUDED(mu_);
  // The belief (max over headings) as a colour PNG over the floorplan;
  // longest side at most 'max_side_px'. Copies the belief under the lock and
  // draws it outside (server/posterior.h).
  absl::StatusOr<PosteriorImage> RenderPosterior(int max_side_px) const ABSL_LOCKS_EXCLUDED(mu_);

  const std::string& id() const { return id_; }
  const std::string& floorplan_id() const { return floorplan_->id; }
  const std::string& owner() const { return spec_.owner; }
  absl::Time last_active() const ABSL_LOCKS_EXCLUDED(mu_);

 private:
  Session(std::string id, const SessionSpec& spec, std::shared_ptr<const FloorplanEntry> floorplan,
          core::RayEncoderInterface* encoder, FrameLimits limits, core::ObservationModel model);
  // 'motion': the frame's planar motion since the last accepted frame (unset
  // on the first frame or without relative_pose); 'after_rejection': the
  // previous frame was rejected. '*out' receives the decode / ray timings and
  // the observation model and fallback of RGB frames.
  absl::StatusOr<core::Rays> ObservationToRays(const FrameInput& frame, const Eigen::Vector3d& g,
                                               const std::optional<core::Pose2>& motion,
                                               bool after_rejection, FrameResult* out)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  // Restarts the multi-frame window where the frames before this one cannot
  // be placed relative to it (see CreateSessionRequest.observation_model).
  void MaybeResetWindow(const FrameInput& frame, bool after_rejection)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);

  // Constant after construction.
  const std::string id_;
  const SessionSpec spec_;
  const std::shared_ptr<const FloorplanEntry> floorplan_;
  core::RayEncoderInterface* const encoder_;
  const FrameLimits limits_;
  const std::vector<double> bearings_;  // rays matched for depth frames
  const std::string model_version_;
  const absl::Time created_;
  // RGB sessions: the resolved observation model (kMono for other kinds).
  const core::ObservationModel observation_model_;

  mutable absl::Mutex mu_;
  std::unique_ptr<core::Localizer> localizer_ ABSL_GUARDED_BY(mu_);
  std::unique_ptr<core::ScaleCalibrator> calibrator_ ABSL_GUARDED_BY(mu_);  // or null
  uint64_t frames_ ABSL_GUARDED_BY(mu_) = 0;
  uint64_t last_sequence_ ABSL_GUARDED_BY(mu_) = 0;
  Eigen::Vector3d last_gravity_ ABSL_GUARDED_BY(mu_){0, 1, 0};
  // A frame precedes the next one (an accepted frame, or the resumed
  // session's last), so its relative_pose moves the belief from there.
  bool has_previous_ ABSL_GUARDED_BY(mu_) = false;
  std::optional<core::PoseEstimate> last_estimate_ ABSL_GUARDED_BY(mu_);  // world frame
  absl::Time last_active_ ABSL_GUARDED_BY(mu_);
  // The encoder's per-session state (multi-frame models), dropped with the session.
  std::unique_ptr<core::EncoderSession> encoder_session_ ABSL_GUARDED_BY(mu_);
  // A frame was rejected since the last accepted one: its motion is lost.
  bool frame_rejected_ ABSL_GUARDED_BY(mu_) = false;
  // The step between the first two accepted sequence numbers (0 before the
  // second frame): 1 marks a client that numbers frames consecutively.
  uint64_t first_step_ ABSL_GUARDED_BY(mu_) = 0;
};

}  // namespace floc::server

#endif  // FLOC_SERVER_SESSION_H_
