// LocalizationBackendInterface over a running flocd (gRPC), so the same
// evaluation measures the deployed service: floorplans are uploaded once per
// content hash (as ROS map YAML + PNG), each segment gets a fresh RAYS
// session, and every frame is one lock-step message on a Localize stream.
// Lives in its own target (floc_eval_grpc); floc_eval never links gRPC.
//
// Frames: poses in the floorplan WORLD frame; the planar relative motion is
// sent as the camera-frame T_prev_curr with gravity (0, 1, 0): camera z =
// body x (forward), camera x = -body y, yaw about camera -y.
// Thread-safety: the backend is thread-safe (FlocClient is); a session is
// used by one thread at a time.
#ifndef FLOC_EVAL_GRPC_BACKEND_H_
#define FLOC_EVAL_GRPC_BACKEND_H_

#include <chrono>
#include <map>
#include <memory>
#include <string>

#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "eval/backend.h"
#include "sdk/floc_client.h"

namespace floc::eval {

struct GrpcBackendOptions {
  std::string address = "localhost:50051";
  std::chrono::milliseconds call_timeout{30000};
  std::chrono::milliseconds stream_timeout{600000};
  core::PinholeIntrinsics intrinsics;  // sent with CreateSession (required by the server)
  // TLS / mTLS (sdk::ChannelCredentialsFor); null = plaintext.
  std::shared_ptr<grpc::ChannelCredentials> credentials;
  std::string token;  // bearer token for servers with auth; "" = none
};

class GrpcBackend final : public LocalizationBackendInterface {
 public:
  explicit GrpcBackend(const GrpcBackendOptions& options);
  std::string name() const override { return "grpc " + options_.address; }
  absl::StatusOr<std::unique_ptr<BackendSessionInterface>> CreateSession(
      std::shared_ptr<const core::Floorplan> floorplan) override;

  // The planar motion as the camera-frame T_prev_curr message (exposed for tests).
  static v1::Pose3 CameraMotion(const core::Pose2& planar);

 private:
  absl::StatusOr<std::string> EnsureUploaded(const core::Floorplan& floorplan);

  const GrpcBackendOptions options_;
  sdk::FlocClient client_;
  absl::Mutex mu_;
  std::map<std::string, std::string> uploaded_
      ABSL_GUARDED_BY(mu_);  // content hash -> floorplan id
};

}  // namespace floc::eval

#endif  // FLOC_EVAL_GRPC_BACKEND_H_
