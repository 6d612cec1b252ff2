#include "server/handlers/list_floorplans_handler.h"

#include "server/status_util.h"

namespace floc::server {

grpc::ServerUnaryReactor* HandleListFloorplans(const HandlerContext& ctx,
                                               grpc::CallbackServerContext* context,
                                               const v1::ListFloorplansRequest* /*request*/,
                                               v1::ListFloorplansResponse* response) {
  grpc::ServerUnaryReactor* reactor = context->DefaultReactor();
  for (const auto& e : ctx.registry->List()) {
    v1::FloorplanInfo* info = response->add_floorplans();
    ToProto(*e, info);
    info->set_active_sessions(ActiveSessions(ctx, e->id));
  }
  FinishUnary(ctx, reactor, "ListFloorplans", grpc::Status::OK);
  return reactor;
}

}  // namespace floc::server
