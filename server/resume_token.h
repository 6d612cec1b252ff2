// Session resume tokens: a compact, server-signed summary of a session after
// a processed frame (floc.v1.ResumeState), handed to the client in every
// Estimate, so that a session whose replica died can continue on any replica
// that holds the same key (CreateSessionRequest.resume_token).
//
// Token bytes: 1 format byte (1), the serialized ResumeState, then the
// HMAC-SHA256 of everything before it under a 32-byte key. Signed, not
// encrypted: the pose inside is the client's own. Verification is
// constant-time in the tag and refuses tokens older than the server's
// resume.max_age_s.
//
// Frames and units: pose in the floorplan world frame (metres, radians, yaw
// CCW from +x); gravity in the OpenCV camera frame.
// Thread-safety: a ResumeSigner is immutable after construction (thread-safe).
#ifndef FLOC_SERVER_RESUME_TOKEN_H_
#define FLOC_SERVER_RESUME_TOKEN_H_

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "absl/time/time.h"
#include "core/filter.h"
#include "server/session.h"

namespace floc::server {

struct ResumeState {
  std::string session_id;
  std::string owner;  // principal ("" with auth off)
  std::string floorplan_id;
  std::string floorplan_version;
  // That version's world frame; unset in tokens from older servers.
  std::optional<core::WorldFrame> floorplan_frame;
  std::optional<PoseHintSpec> hint;  // set when the frame was tracking
  uint64_t sequence = 0;             // the last processed frame's
  absl::Time issued;
  Eigen::Vector3d gravity{0, 1, 0};  // the last processed frame's, normalised
};

// The state to resume from after 'frame' (a processed frame of session 'id',
// owned by 'owner'). The prior is the estimate's pose with a 1-sigma of its
// 68 % radius and heading accuracy (floored at 0.3 m and 0.1 rad: the
// client moves while it reconnects), and only when the frame was TRACKING.
ResumeState ResumeStateAfter(const std::string& id, const std::string& owner,
                             const FrameResult& frame, absl::Time now);

class ResumeSigner {
 public:
  static constexpr size_t kKeyBytes = 32;
  static constexpr size_t kMaxTokenBytes = 1024;

  // 'key' is kKeyBytes raw bytes (InvalidArgument otherwise).
  static absl::StatusOr<std::unique_ptr<ResumeSigner>> FromKey(std::string key);
  // Reads a key file: 64 hex digits on one line. With 'create_if_missing'
  // and no file, writes a fresh random key there first (mode 0600, atomic).
  static absl::StatusOr<std::unique_ptr<ResumeSigner>> FromKeyFile(const std::string& path,
                                                                   bool create_if_missing);

  std::string Sign(const ResumeState& state) const;
  // A token around an already serialized floc.v1.ResumeState (what Sign()
  // does after serializing; for tests and fuzzing of Verify's parsing).
  std::string SignSerialized(const std::string& serialized_state) const;
  // InvalidArgument naming what is wrong: malformed, forged (bad tag),
  // issued in the future, or older than 'max_age'.
  absl::StatusOr<ResumeState> Verify(absl::string_view token, absl::Time now,
                                     absl::Duration max_age) const;

 private:
  explicit ResumeSigner(std::string key) : key_(std::move(key)) {}
  std::string Tag(absl::string_view signed_bytes) const;

  const std::string key_;
};

}  // namespace floc::server

#endif  // FLOC_SERVER_RESUME_TOKEN_H_
