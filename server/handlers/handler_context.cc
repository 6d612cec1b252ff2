#include "server/handlers/handler_context.h"

#include <spdlog/spdlog.h>

#include "server/conversions.h"
#include "server/status_util.h"

namespace floc::server {

void RecordRpc(const HandlerContext& ctx, const char* method, const grpc::Status& status) {
  if (ctx.metrics != nullptr) ctx.metrics->RecordRpc(method, status.error_code());
  if (!status.ok()) {
    spdlog::info("event=rpc_error method={} code={} message=\"{}\"", method,
                 GrpcCodeName(status.error_code()), status.error_message());
  }
}

void FinishUnary(const HandlerContext& ctx, grpc::ServerUnaryReactor* reactor, const char* method,
                 const grpc::Status& status) {
  RecordRpc(ctx, method, status);
  reactor->Finish(status);
}

grpc::Status PoolFullStatus() {
  return grpc::Status(
      grpc::StatusCode::RESOURCE_EXHAUSTED,
      "server busy: the worker queue is full (workers.queue_capacity); retry later");
}

std::string PrincipalOf(const HandlerContext& ctx, const grpc::CallbackServerContext* context) {
  return ctx.auth == nullptr ? "" : ctx.auth->PrincipalName(context->client_metadata());
}

grpc::Status RequireOwner(const HandlerContext& ctx, const grpc::CallbackServerContext* context,
                          const std::string& session_id) {
  if (ctx.auth == nullptr) return grpc::Status::OK;
  return ToGrpcStatus(ctx.sessions->CheckOwner(session_id, PrincipalOf(ctx, context)));
}

grpc::Status RequireSessionId(const std::string& session_id) {
  if (session_id.empty()) {
    return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT, "session_id is required");
  }
  return grpc::Status::OK;
}

int ActiveSessions(const HandlerContext& ctx, const std::string& floorplan_id) {
  return ctx.sessions != nullptr ? ctx.sessions->CountSessionsUsing(floorplan_id) : 0;
}

void RunOnPool(const HandlerContext& ctx, grpc::ServerUnaryReactor* reactor, const char* method,
               std::function<grpc::Status()> work) {
  const HandlerContext* c = &ctx;
  const bool accepted = ctx.pool->TrySchedule(
      [c, reactor, method, work = std::move(work)] { FinishUnary(*c, reactor, method, work()); });
  if (!accepted) {
    if (ctx.metrics != nullptr) ctx.metrics->WorkerRejected();
    FinishUnary(ctx, reactor, method, PoolFullStatus());
  }
}

void ToProto(const SessionSnapshot& s, double idle_timeout_s, v1::SessionInfo* out) {
  out->set_session_id(s.session_id);
  out->set_floorplan_id(s.floorplan_id);
  out->set_floorplan_version(s.floorplan_version);
  out->set_observation_kind(ToProto(s.kind));
  out->set_model_version(s.model_version);
  out->set_frames(s.frames);
  out->set_last_sequence(s.last_sequence);
  out->set_status(s.frames > 0 ? ToProto(s.status) : v1::TRACK_STATUS_CONVERGING);
  if (s.last_pose.has_value()) ToProto(*s.last_pose, out->mutable_last_pose());
  out->set_created_unix_ms(absl::ToUnixMillis(s.created));
  out->set_last_active_unix_ms(absl::ToUnixMillis(s.last_active));
  out->set_idle_timeout_s(idle_timeout_s);
  out->set_num_rays(static_cast<uint32_t>(s.num_rays));
  if (s.observation_model.has_value()) out->set_observation_model(ToProto(*s.observation_model));
  out->set_window_frames(static_cast<uint32_t>(s.window_frames));
  out->set_encoder_state_bytes(s.encoder_state_bytes);
  out->set_belief_bytes(s.belief_bytes);
  out->set_belief_windowed(s.belief_windowed);
  out->set_plan_tolerant(s.plan_tolerant);
  if (s.scale.has_value()) {
    v1::ScaleCalibrationStatus* c = out->mutable_scale_calibration();
    c->set_scale(s.scale->scale);
    c->set_interval_low(s.scale->interval_low);
    c->set_interval_high(s.scale->interval_high);
    c->set_resolved(s.scale->resolved);
    c->set_frames(static_cast<uint32_t>(s.scale->frames));
    c->set_travelled_m(s.scale->travelled_m);
    c->set_suggested_resolution_m(s.plan_resolution_m * s.scale->scale);
  }
}

}  // namespace floc::server
