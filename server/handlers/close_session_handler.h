// Localization.CloseSession: removes the session; a frame still in work finishes.
// Thread-safety: reentrant.
#ifndef FLOC_SERVER_HANDLERS_CLOSE_SESSION_HANDLER_H_
#define FLOC_SERVER_HANDLERS_CLOSE_SESSION_HANDLER_H_

#include "server/handlers/handler_context.h"

namespace floc::server {

grpc::ServerUnaryReactor* HandleCloseSession(const HandlerContext& ctx,
                                             grpc::CallbackServerContext* context,
                                             const v1::CloseSessionRequest* request,
                                             v1::CloseSessionResponse* response);

}  // namespace floc::server

#endif  // FLOC_SERVER_HANDLERS_CLOSE_SESSION_HANDLER_H_
