// Localization.GetSession: the session's state and counters (cheap; answered on the gRPC thread).
// Thread-safety: reentrant.
#ifndef FLOC_SERVER_HANDLERS_GET_SESSION_HANDLER_H_
#define FLOC_SERVER_HANDLERS_GET_SESSION_HANDLER_H_

#include "server/handlers/handler_context.h"

namespace floc::server {

grpc::ServerUnaryReactor* HandleGetSession(const HandlerContext& ctx,
                                           grpc::CallbackServerContext* context,
                                           const v1::GetSessionRequest* request,
                                           v1::SessionInfo* response);

}  // namespace floc::server

#endif  // FLOC_SERVER_HANDLERS_GET_SESSION_HANDLER_H_
