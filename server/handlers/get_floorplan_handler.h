// FloorplanAdmin.GetFloorplan: the current version of an id (registry lookup).
// Thread-safety: reentrant.
#ifndef FLOC_SERVER_HANDLERS_GET_FLOORPLAN_HANDLER_H_
#define FLOC_SERVER_HANDLERS_GET_FLOORPLAN_HANDLER_H_

#include "floc/v1/floorplan_admin.pb.h"
#include "server/handlers/handler_context.h"

namespace floc::server {

grpc::ServerUnaryReactor* HandleGetFloorplan(const HandlerContext& ctx,
                                             grpc::CallbackServerContext* context,
                                             const v1::GetFloorplanRequest* request,
                                             v1::FloorplanInfo* response);

}  // namespace floc::server

#endif  // FLOC_SERVER_HANDLERS_GET_FLOORPLAN_HANDLER_H_
