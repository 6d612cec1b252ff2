// FloorplanAdmin.ListFloorplans: every id's current version, sorted by id.
// Thread-safety: reentrant.
#ifndef FLOC_SERVER_HANDLERS_LIST_FLOORPLANS_HANDLER_H_
#define FLOC_SERVER_HANDLERS_LIST_FLOORPLANS_HANDLER_H_

#include "floc/v1/floorplan_admin.pb.h"
#include "server/handlers/handler_context.h"

namespace floc::server {

grpc::ServerUnaryReactor* HandleListFloorplans(const HandlerContext& ctx,
                                               grpc::CallbackServerContext* context,
                                               const v1::ListFloorplansRequest* /*request*/,
                                               v1::ListFloorplansResponse* response);

}  // namespace floc::server

#endif  // FLOC_SERVER_HANDLERS_LIST_FLOORPLANS_HANDLER_H_
