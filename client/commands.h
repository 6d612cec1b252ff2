// The `floc` CLI's subcommands that talk to flocd: each is an argument struct
// filled by CLI11 (Add*Options) and a Run* function that returns the
// process exit code. main.cc only wires them together.
//
// Exit codes: 0 ok, 1 RPC or data error (printed to stderr), 2 bad arguments,
// 3 `localize` did not converge.
// Frames and units: metres, radians; world x right, y up, yaw CCW from +x.
// Thread-safety: none needed (CLI).
#ifndef FLOC_CLIENT_COMMANDS_H_
#define FLOC_CLIENT_COMMANDS_H_

#include <CLI/CLI.hpp>
#include <string>

#include "absl/status/statusor.h"
#include "client/floorplan_import.h"
#include "core/geometry.h"
#include "floc/v1/localization.pb.h"
#include "sdk/floc_client.h"
#include "sim/dataset_f3loc.h"

namespace floc::client {

// Prints "floc: error: CODE: message" and returns 1.
int Fail(const absl::Status& status);

// A dataset's scene ('*scene' empty: the first test scene, set on return).
absl::StatusOr<sim::F3LocScene> LoadScene(const std::string& dataset, std::string* scene);
// "depth" | "rays" | "rgb"; UNSPECIFIED for anything else.
v1::ObservationKind ParseObservationKind(const std::string& kind);

// floorplan upload
struct UploadArgs {
  std::string id, name;
  std::string ros_yaml, f3loc_png, image, drawing;  // exactly one
  double resolution_m = 0;
  std::string origin = "0,0,0";
  bool row0_bottom = false;
  bool approximate = false;  // UploadMetadata.approximate
  DrawingFlags drawing_flags;
};
void AddUploadOptions(CLI::App* cmd, UploadArgs* args);
int RunUpload(sdk::FlocClient& client, const UploadArgs& args);

// floorplan list | get ID | delete ID [--force]
int RunListFloorplans(sdk::FlocClient& client);
int RunGetFloorplan(sdk::FlocClient& client, const std::string& id);
int RunDeleteFloorplan(sdk::FlocClient& client, const std::string& id, bool force);

// The session settings `session create` and `localize` share.
struct SessionFlags {
  std::string floorplan;
  std::string kind = "depth";   // depth | rays | rgb
  std::string model;            // "" = the server model's default
  double likelihood_scale = 0;  // 0 = the server's default
  std::string cost;             // "" = the server's default
  double truncation_m = 0;      // robust cost cap, metres; 0 = the server's default
  double wall_crossing = 0;     // [0, 1]; 0 = the server's default (plan walls impassable)
  // The plan-tolerant preset (docs/plans.md): scale 1/m, truncated L1 capped
  // at 1 m, wall crossing 0.3, for a plan that may differ from the building.
  // A value given explicitly (non-zero scale, truncation or crossing; a cost)
  // wins over the preset's.
  bool plan_tolerant = false;
  void AddTo(CLI::App* cmd);
};
// The request for 'flags' and the camera 'k'; InvalidArgument naming the
// flag for an unknown kind, model or cost or a negative scale.
absl::StatusOr<v1::CreateSessionRequest> MakeSessionRequest(const SessionFlags& flags,
                                                            const core::PinholeIntrinsics& k);

// session create (prints the id) | get ID | close ID; posterior
struct SessionCreateArgs {
  SessionFlags session;
  std::string intrinsics;  // "fx,fy,cx,cy,width,height"
  std::string dataset, scene;
};
void AddSessionCreateOptions(CLI::App* cmd, SessionCreateArgs* args);
int RunSessionCreate(sdk::FlocClient& client, SessionCreateArgs args);
int RunSessionGet(sdk::FlocClient& client, const std::string& id);
int RunSessionClose(sdk::FlocClient& client, const std::string& id);
int RunPosterior(sdk::FlocClient& client, const std::string& session, const std::string& out);

// localize: streams a dataset scene through a session and scores it.
struct LocalizeArgs {
  SessionFlags session_flags;  // with floorplan: a new session
  std::string session;         // or an existing one
  std::string dataset, scene;
  double rate_hz = 0;  // 0 = as fast as possible
  int max_frames = 0;  // 0 = all
  std::string png, posterior;
  bool no_odometry = false, quiet = false, keep_session = false, calibrate_scale = false;
  int max_resumes = 5;  // broken streams reattached/resumed before giving up
};
void AddLocalizeOptions(CLI::App* cmd, LocalizeArgs* args);
// 'timeout_s': the per-call deadline, which also sizes the stream's.
int RunLocalize(sdk::FlocClient& client, LocalizeArgs args, double timeout_s);

}  // namespace floc::client

#endif  // FLOC_CLIENT_COMMANDS_H_
