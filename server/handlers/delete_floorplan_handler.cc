#include "server/handlers/delete_floorplan_handler.h"

#include "absl/strings/str_cat.h"
#include "server/status_util.h"

namespace floc::server {

grpc::ServerUnaryReactor* HandleDeleteFloorplan(const HandlerContext& ctx,
                                                grpc::CallbackServerContext* context,
                                                const v1::DeleteFloorplanRequest* request,
                                                v1::DeleteFloorplanResponse* response) {
  grpc::ServerUnaryReactor* reactor = context->DefaultReactor();
  grpc::Status status = ToGrpcStatus(ctx.registry->Get(request->id()).status());
  if (status.ok()) {
    const int active = ActiveSessions(ctx, request->id());
    if (active > 0 && !request->force()) {
      status = grpc::Status(grpc::StatusCode::FAILED_PRECONDITION,
                            absl::StrCat("floorplan '", request->id(), "' is used by ", active,
                                         " session(s); close them or set force"));
    } else {
      status = ToGrpcStatus(ctx.registry->Delete(request->id()));
      if (status.ok() && ctx.sessions != nullptr) {
        response->set_closed_sessions(ctx.sessions->CloseSessionsUsing(request->id()));
      }
      if (ctx.metrics != nullptr) ctx.metrics->SetFloorplans(ctx.registry->size());
    }
  }
  FinishUnary(ctx, reactor, "DeleteFloorplan", status);
  return reactor;
}

}  // namespace floc::server
