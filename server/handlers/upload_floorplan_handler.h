// FloorplanAdmin.UploadFloorplan: a client-streaming reactor. The first
// message must be metadata, then chunks in order; bytes go straight to the
// registry's temporary directory (nothing large is held in memory). When the
// client half-closes, parsing, precomputation and publication run on the
// worker pool and the reactor finishes from there. A cancelled or failed
// upload leaves no entry (the registry's Upload removes its temp dir).
// Thread-safety: gRPC serialises the read callbacks; the worker runs only
// after the last read, so the reactor's state needs no lock.
#ifndef FLOC_SERVER_HANDLERS_UPLOAD_FLOORPLAN_HANDLER_H_
#define FLOC_SERVER_HANDLERS_UPLOAD_FLOORPLAN_HANDLER_H_

#include "server/handlers/handler_context.h"

namespace floc::server {

grpc::ServerReadReactor<v1::UploadFloorplanRequest>* HandleUploadFloorplan(
    const HandlerContext& ctx, grpc::CallbackServerContext* context,
    v1::UploadFloorplanResponse* response);

}  // namespace floc::server

#endif  // FLOC_SERVER_HANDLERS_UPLOAD_FLOORPLAN_HANDLER_H_
