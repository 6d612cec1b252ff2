#include "eval/grpc_backend.h"

#include <cmath>
#include <filesystem>
#include <utility>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "core/file_util.h"
#include "core/gravity.h"
#include "sdk/dataset_frames.h"

namespace floc::eval {
namespace {

core::TrackStatus FromProto(v1::TrackStatus s) {
  switch (s) {
    case v1::TRACK_STATUS_TRACKING:
      return core::TrackStatus::kTracking;
    case v1::TRACK_STATUS_AMBIGUOUS:
      return core::TrackStatus::kAmbiguous;
    case v1::TRACK_STATUS_LOST:
      return core::TrackStatus::kLost;
    default:
      return core::TrackStatus::kConverging;
  }
}

core::Pose2 FromProto(const v1::Pose2& p) { return {p.x_m(), p.y_m(), p.yaw_rad()}; }

class GrpcSession final : public BackendSessionInterface {
 public:
  GrpcSession(sdk::FlocClient* client, v1::CreateSessionRequest request,
              std::chrono::milliseconds stream_timeout)
      : client_(client), request_(std::move(request)), stream_timeout_(stream_timeout) {}
  ~GrpcSession() override { Close().IgnoreError(); }

  absl::Status Reset() override {
    // There is no reset RPC: a segment gets a fresh session (uniform prior).
    if (absl::Status s = Close(); !s.ok()) return s;
    absl::StatusOr<v1::SessionInfo> info = client_->CreateSession(request_);
    if (!info.ok()) return info.status();
    session_id_ = info->session_id();
    absl::StatusOr<std::unique_ptr<sdk::FlocClient::LocalizeStream>> stream =
        client_->OpenLocalize(session_id_, stream_timeout_);
    if (!stream.ok()) return stream.status();
    stream_ = std::move(*stream);
    sequence_ = 0;
    return absl::OkStatus();
  }

  absl::StatusOr<StepOutput> Step(const std::optional<core::Pose2>& relative_motion,
                                  const core::Rays& rays) override {
    if (stream_ == nullptr) {
      if (absl::Status s = Reset(); !s.ok()) return s;
    }
    v1::Frame frame;
    frame.set_session_id(session_id_);
    frame.set_sequence(++sequence_);
    frame.set_timestamp_s(static_cast<double>(sequence_));
    frame.mutable_gravity()->set_y(1.0);
    if (relative_motion.has_value()) {
      *frame.mutable_relative_pose() = GrpcBackend::CameraMotion(*relative_motion);
    }
    v1::RayObservation* r = frame.mutable_rays();
    for (size_t k = 0; k < rays.size(); ++k) {
      r->add_bearings_rad(rays.bearings[k]);
      r->add_ranges_m(rays.ranges[k]);
      if (!rays.weights.empty()) r->add_weights(rays.weights[k]);
      if (!rays.valid.empty()) r->add_valid(rays.valid[k] != 0);
    }
    absl::StatusOr<v1::Estimate> e = stream_->Step(frame);
    if (!e.ok()) return e.status();
    if (e->disposition() != v1::FRAME_DISPOSITION_PROCESSED) {
      // A benchmark scores every frame: a frame the server skipped under
      // overload is a failed run (give the server more workers or queue).
      return absl::ResourceExhaustedError(
          absl::StrCat("frame ", e->sequence(), ": ", e->disposition_detail()));
    }
    StepOutput out;
    out.estimate.pose = FromProto(e->pose());
    out.estimate.argmax_pose =
        e->has_argmax_pose() ? FromProto(e->argmax_pose()) : out.estimate.pose;
    out.estimate.fit_residual_m = e->fit_residual_m();
    out.estimate.status = FromProto(e->status());
    out.estimate.horizontal_radius_68_m = e->horizontal_radius_68_m();
    out.estimate.heading_accuracy_68_rad = e->heading_accuracy_68_rad();
    out.estimate.entropy_nats = e->entropy_nats();
    out.estimate.relocalized = e->relocalized();
    out.estimate.steps = e->filter_steps();
    for (const v1::PoseMode& m : e->modes()) {
      out.estimate.modes.push_back({FromProto(m.pose()), m.mass()});
    }
    out.timings.likelihood_ms = e->timings().likelihood_ms();
    out.timings.predict_ms = e->timings().predict_ms();
    out.timings.update_ms = e->timings().update_ms();
    out.timings.estimate_ms = e->timings().estimate_ms();
    return out;
  }

 private:
  absl::Status Close() {
    if (stream_ != nullptr) {
      stream_->Finish().IgnoreError();  // the session close below reports real errors
      stream_.reset();
    }
    if (!session_id_.empty()) {
      const std::string id = std::move(session_id_);
      session_id_.clear();
      absl::StatusOr<v1::CloseSessionResponse> r = client_->CloseSession(id);
      if (!r.ok() && r.status().code() != absl::StatusCode::kNotFound) return r.status();
    }
    return absl::OkStatus();
  }

  sdk::FlocClient* const client_;
  const v1::CreateSessionRequest request_;
  const std::chrono::milliseconds stream_timeout_;
  std::string session_id_;
  std::unique_ptr<sdk::FlocClient::LocalizeStream> stream_;
  uint64_t sequence_ = 0;
};

}  // namespace

GrpcBackend::GrpcBackend(const GrpcBackendOptions& options)
    : options_(options),
      client_(options.address, options.call_timeout,
              options.credentials != nullptr ? options.credentials
                                             : grpc::InsecureChannelCredentials()) {
  client_.set_token(options.token);
}

v1::Pose3 GrpcBackend::CameraMotion(const core::Pose2& planar) {
  // The frames say the camera is upright (gravity (0, 1, 0)), so the motion
  // is planar in the camera frame too.
  const Eigen::Vector3d up(0, 1, 0);
  v1::Pose3 p;
  sdk::ToProto(core::CameraMotionFromFloor(planar, up, up), &p);
  return p;
}

absl::StatusOr<std::string> GrpcBackend::EnsureUploaded(const core::Floorplan& floorplan) {
  absl::MutexLock lock(&mu_);
  auto it = uploaded_.find(floorplan.content_hash());
  if (it != uploaded_.end()) return it->second;
  const std::string id = absl::StrCat("eval-", floorplan.content_hash().substr(0, 16));
  std::error_code ec;
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path(ec) / absl::StrCat("floc-eval-upload-", id);
  std::filesystem::create_directories(dir, ec);
  if (ec) return absl::InternalError(absl::StrCat("cannot create ", dir.string()));
  const std::string yaml_path = (dir / "map.yaml").string();
  if (absl::Status s = core::WriteRosMap(floorplan, yaml_path, "map.png"); !s.ok()) return s;
  absl::StatusOr<std::string> yaml = core::ReadFile(yaml_path, 1 << 20);
  if (!yaml.ok()) return yaml.status();
  absl::StatusOr<std::string> image = core::ReadFile((dir / "map.png").string(), 1 << 30);
  if (!image.ok()) return image.status();
  std::filesystem::remove_all(dir, ec);
  v1::UploadMetadata meta;
  meta.set_id(id);
  meta.set_display_name("floc-eval floorplan");
  meta.set_format(v1::FLOORPLAN_FORMAT_ROS_YAML);
  absl::StatusOr<v1::UploadFloorplanResponse> r = client_.UploadFloorplan(meta, *image, *yaml);
  if (!r.ok()) return r.status();
  uploaded_.emplace(floorplan.content_hash(), id);
  return id;
}

absl::StatusOr<std::unique_ptr<BackendSessionInterface>> GrpcBackend::CreateSession(
    std::shared_ptr<const core::Floorplan> floorplan) {
  if (floorplan == nullptr) return absl::InvalidArgumentError("null floorplan");
  if (absl::Status s = options_.intrinsics.Validate(); !s.ok()) return s;
  absl::StatusOr<std::string> id = EnsureUploaded(*floorplan);
  if (!id.ok()) return id.status();
  v1::CreateSessionRequest request;
  request.set_floorplan_id(*id);
  request.set_observation_kind(v1::OBSERVATION_KIND_RAYS);
  v1::CameraIntrinsics* k = request.mutable_intrinsics();
  k->set_fx(options_.intrinsics.fx);
  k->set_fy(options_.intrinsics.fy);
  k->set_cx(options_.intrinsics.cx);
  k->set_cy(options_.intrinsics.cy);
  k->set_width(options_.intrinsics.width);
  k->set_height(options_.intrinsics.height);
  return std::unique_ptr<BackendSessionInterface>(
      new GrpcSession(&client_, std::move(request), options_.stream_timeout));
}

}  // namespace floc::eval
