#include "server/handlers/get_floorplan_handler.h"

#include "server/status_util.h"

namespace floc::server {

grpc::ServerUnaryReactor* HandleGetFloorplan(const HandlerContext& ctx,
                                             grpc::CallbackServerContext* context,
                                             const v1::GetFloorplanRequest* request,
                                             v1::FloorplanInfo* response) {
  grpc::ServerUnaryReactor* reactor = context->DefaultReactor();
  absl::StatusOr<std::shared_ptr<const FloorplanEntry>> e = ctx.registry->Get(request->id());
  if (e.ok()) {
    ToProto(**e, response);
    response->set_active_sessions(ActiveSessions(ctx, request->id()));
  }
  FinishUnary(ctx, reactor, "GetFloorplan", ToGrpcStatus(e.status()));
  return reactor;
}

}  // namespace floc::server
