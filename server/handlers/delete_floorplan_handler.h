// FloorplanAdmin.DeleteFloorplan: FAILED_PRECONDITION while sessions use the id, unless
// request.force (which closes them).
// Thread-safety: reentrant.
#ifndef FLOC_SERVER_HANDLERS_DELETE_FLOORPLAN_HANDLER_H_
#define FLOC_SERVER_HANDLERS_DELETE_FLOORPLAN_HANDLER_H_

#include "floc/v1/floorplan_admin.pb.h"
#include "server/handlers/handler_context.h"

namespace floc::server {

grpc::ServerUnaryReactor* HandleDeleteFloorplan(const HandlerContext& ctx,
                                                grpc::CallbackServerContext* context,
                                                const v1::DeleteFloorplanRequest* request,
                                                v1::DeleteFloorplanResponse* response);

}  // namespace floc::server

#endif  // FLOC_SERVER_HANDLERS_DELETE_FLOORPLAN_HANDLER_H_
