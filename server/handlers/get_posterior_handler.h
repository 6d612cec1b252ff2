// Localization.GetPosterior: renders the belief as a PNG heatmap on the worker pool.
// Thread-safety: reentrant.
#ifndef FLOC_SERVER_HANDLERS_GET_POSTERIOR_HANDLER_H_
#define FLOC_SERVER_HANDLERS_GET_POSTERIOR_HANDLER_H_

#include "server/handlers/handler_context.h"

namespace floc::server {

grpc::ServerUnaryReactor* HandleGetPosterior(const HandlerContext& ctx,
                                             grpc::CallbackServerContext* context,
                                             const v1::GetPosteriorRequest* request,
                                             v1::GetPosteriorResponse* response);

}  // namespace floc::server

#endif  // FLOC_SERVER_HANDLERS_GET_POSTERIOR_HANDLER_H_
