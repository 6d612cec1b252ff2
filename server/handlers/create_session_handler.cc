#include "server/handlers/create_session_handler.h"

#include <cmath>

#include "absl/strings/str_cat.h"
#include "server/conversions.h"
#include "server/options.h"
#include "server/status_util.h"

namespace floc::server {

absl::StatusOr<SessionSpec> SessionSpecFromProto(const v1::CreateSessionRequest& request,
                                                 const v1::ServerOptions& options) {
  SessionSpec spec;
  if (absl::Status s = ValidateFloorplanId(request.floorplan_id()); !s.ok()) {
    return absl::InvalidArgumentError(absl::StrCat("floorplan_id: ", s.message()));
  }
  spec.floorplan_id = request.floorplan_id();
  spec.floorplan_version = request.floorplan_version();
  if (!request.has_intrinsics()) return absl::InvalidArgumentError("intrinsics is required");
  absl::StatusOr<core::PinholeIntrinsics> k =
      IntrinsicsFromProto(request.intrinsics(), options.limits().max_image_dimension());
  if (!k.ok()) return k.status();
  spec.intrinsics = *k;
  absl::StatusOr<ObservationKind> kind = ObservationKindFromProto(request.observation_kind());
  if (!kind.ok()) return kind.status();
  spec.kind = *kind;
  absl::StatusOr<std::optional<core::ObservationModel>> model =
      ObservationModelFromProto(request.observation_model());
  if (!model.ok()) return model.status();
  if (model->has_value() && spec.kind != ObservationKind::kRgb) {
    return absl::InvalidArgumentError(
        "observation_model applies to RGB sessions only (leave it UNSPECIFIED for DEPTH and RAYS)");
  }
  spec.observation_model = *model;
  if (request.has_initial_pose()) {
    const v1::PoseHint& hint = request.initial_pose();
    absl::StatusOr<core::Pose2> pose = Pose2FromProto(hint.pose(), "initial_pose.pose");
    if (!pose.ok()) return pose.status();
    if (!std::isfinite(hint.sigma_xy_m()) || hint.sigma_xy_m() <= 0 ||
        !std::isfinite(hint.sigma_yaw_rad()) || hint.sigma_yaw_rad() <= 0) {
      return absl::InvalidArgumentError(
          "initial_pose.sigma_xy_m and initial_pose.sigma_yaw_rad must be finite and > 0");
    }
    spec.hint = PoseHintSpec{*pose, hint.sigma_xy_m(), hint.sigma_yaw_rad()};
  }
  if (absl::Status s = ValidateFilterOptions(request.filter(), "filter."); !s.ok()) return s;
  absl::StatusOr<core::LocalizerOptions> lo =
      ToCoreLocalizerOptions(options.default_filter(), request.filter());
  if (!lo.ok()) return lo.status();
  spec.localizer = *lo;
  // The operator's bound on a session's memory, never the client's.
  spec.localizer.filter.window.max_belief_bytes = options.sessions().max_belief_bytes();
  // RGB sessions take the model's calibrated matching (Session::Create); an
  // explicit scale from the request or the operator's defaults wins over it.
  spec.likelihood_scale_set =
      request.filter().likelihood_scale() > 0 || options.default_filter().likelihood_scale() > 0;
  spec.likelihood_cost_set = request.filter().cost() != v1::ROBUST_COST_UNSPECIFIED ||
                             options.default_filter().cost() != v1::ROBUST_COST_UNSPECIFIED;
  spec.truncation_set =
      request.filter().truncation_m() > 0 || options.default_filter().truncation_m() > 0;
  spec.wall_crossing_set = request.filter().wall_crossing_probability() > 0 ||
                           options.default_filter().wall_crossing_probability() > 0;
  if (request.has_scale_calibration() && request.scale_calibration().enabled()) {
    const v1::ScaleCalibrationRequest& c = request.scale_calibration();
    core::ScaleCalibrationOptions co;
    if (c.min_scale() != 0) co.min_scale = c.min_scale();
    if (c.max_scale() != 0) co.max_scale = c.max_scale();
    if (c.hypotheses() != 0)
      co.hypotheses = static_cast<int>(std::min<uint32_t>(c.hypotheses(), 1000));
    if (c.max_ray_range_m() != 0) co.max_ray_range_m = c.max_ray_range_m();
    if (co.hypotheses > 32) {
      return absl::InvalidArgumentError("scale_calibration.hypotheses must be at most 32");
    }
    if (absl::Status s = co.Validate(); !s.ok()) {
      return absl::InvalidArgumentError(absl::StrCat("scale_calibration: ", s.message()));
    }
    spec.scale_calibration = co;
  }
  if (!request.session_id().empty()) {
    if (absl::Status s = ValidateClientSessionId(request.session_id()); !s.ok()) return s;
    spec.session_id = request.session_id();
  }
  return spec;
}

absl::Status ValidateClientSessionId(const std::string& id) {
  bool ok = id.size() >= 22 && id.size() <= 64;
  for (char c : id) {
    ok = ok && ((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                c == '_' || c == '-');
  }
  if (ok) return absl::OkStatus();
  return absl::InvalidArgumentError(
      "session_id must be 22-64 characters of [A-Za-z0-9_-] (at least 128 random bits), or "
      "empty for one the server draws");
}

absl::StatusOr<SessionSpec> ResumedSessionSpec(const v1::CreateSessionRequest& request,
                                               const ResumeSigner* signer,
                                               const std::string& principal,
                                               const v1::ServerOptions& options, absl::Time now) {
  if (signer == nullptr) {
    return absl::FailedPreconditionError(
        "resume is off on this server (resume.enabled: false); create a fresh session with "
        "initial_pose = the last pose");
  }
  if (request.has_initial_pose() || request.scale_calibration().enabled()) {
    return absl::InvalidArgumentError(
        "resume_token cannot be combined with initial_pose or scale_calibration");
  }
  absl::StatusOr<ResumeState> state =
      signer->Verify(request.resume_token(), now, absl::Seconds(options.resume().max_age_s()));
  if (!state.ok()) return state.status();
  if (state->owner != principal) {
    return absl::PermissionDeniedError("resume_token was issued to another principal");
  }
  if (!request.floorplan_id().empty() && request.floorplan_id() != state->floorplan_id) {
    return absl::InvalidArgumentError(absl::StrCat(
        "floorplan_id '", request.floorplan_id().substr(0, 80),
        "' differs from the resume_token's '", state->floorplan_id, "' (leave it empty)"));
  }
  if (!request.floorplan_version().empty() &&
      request.floorplan_version() != state->floorplan_version) {
    return absl::InvalidArgumentError("floorplan_version differs from the resume_token's");
  }
  v1::CreateSessionRequest fresh = request;
  fresh.set_floorplan_id(state->floorplan_id);
  fresh.set_floorplan_version(state->floorplan_version);
  fresh.clear_resume_token();
  absl::StatusOr<SessionSpec> spec = SessionSpecFromProto(fresh, options);
  if (!spec.ok()) return spec.status();
  spec->hint = state->hint;
  spec->resume = SessionSpec::Resume{state->sequence, state->gravity, std::nullopt};
  // A request that names the version keeps it, as a fresh session would.
  if (options.resume().follow_new_versions() && request.floorplan_version().empty()) {
    spec->resume->follow_frame = state->floorplan_frame;
  }
  if (spec->session_id.empty()) spec->session_id = state->session_id;
  return spec;
}

grpc::ServerUnaryReactor* HandleCreateSession(const HandlerContext& ctx,
                                              grpc::CallbackServerContext* context,
                                              const v1::CreateSessionRequest* request,
                                              v1::SessionInfo* response) {
  static constexpr char kMethod[] = "CreateSession";
  grpc::ServerUnaryReactor* reactor = context->DefaultReactor();
  if (ctx.streams != nullptr && ctx.streams->draining()) {
    FinishUnary(ctx, reactor, kMethod, DrainingStatus());
    return reactor;
  }
  const std::string principal = PrincipalOf(ctx, context);
  absl::StatusOr<SessionSpec> spec =
      request->resume_token().empty()
          ? SessionSpecFromProto(*request, ctx.options)
          : ResumedSessionSpec(*request, ctx.resume, principal, ctx.options, absl::Now());
  if (!spec.ok()) {
    FinishUnary(ctx, reactor, kMethod, ToGrpcStatus(spec.status()));
    return reactor;
  }
  spec->owner = principal;
  const HandlerContext* c = &ctx;
  RunOnPool(ctx, reactor, kMethod, [c, spec = std::move(*spec), response] {
    absl::StatusOr<SessionSnapshot> snapshot = c->sessions->CreateSession(spec);
    if (!snapshot.ok()) return ToGrpcStatus(snapshot.status());
    ToProto(*snapshot, c->options.sessions().idle_timeout_s(), response);
    return grpc::Status::OK;
  });
  return reactor;
}

}  // namespace floc::server
