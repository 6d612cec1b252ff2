#include "server/handlers/get_session_handler.h"

#include "server/conversions.h"
#include "server/status_util.h"

namespace floc::server {

grpc::ServerUnaryReactor* HandleGetSession(const HandlerContext& ctx,
                                           grpc::CallbackServerContext* context,
                                           const v1::GetSessionRequest* request,
                                           v1::SessionInfo* response) {
  grpc::ServerUnaryReactor* reactor = context->DefaultReactor();
  grpc::Status status = RequireSessionId(request->session_id());
  if (status.ok()) status = RequireOwner(ctx, context, request->session_id());
  if (status.ok()) {
    absl::StatusOr<SessionSnapshot> s = ctx.sessions->GetSession(request->session_id());
    status = ToGrpcStatus(s.status());
    if (s.ok()) ToProto(*s, ctx.options.sessions().idle_timeout_s(), response);
  }
  FinishUnary(ctx, reactor, "GetSession", status);
  return reactor;
}

}  // namespace floc::server
