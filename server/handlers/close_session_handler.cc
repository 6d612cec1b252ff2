#include "server/handlers/close_session_handler.h"

#include "server/status_util.h"

namespace floc::server {

grpc::ServerUnaryReactor* HandleCloseSession(const HandlerContext& ctx,
                                             grpc::CallbackServerContext* context,
                                             const v1::CloseSessionRequest* request,
                                             v1::CloseSessionResponse* response) {
  grpc::ServerUnaryReactor* reactor = context->DefaultReactor();
  grpc::Status status = RequireSessionId(request->session_id());
  if (status.ok()) status = RequireOwner(ctx, context, request->session_id());
  if (status.ok()) {
    absl::StatusOr<SessionSnapshot> s = ctx.sessions->CloseSession(request->session_id());
    status = ToGrpcStatus(s.status());
    if (s.ok()) response->set_frames(s->frames);
  }
  FinishUnary(ctx, reactor, "CloseSession", status);
  return reactor;
}

}  // namespace floc::server
