// Localization.CreateSession: validates the request (floorplan id, camera,
// observation kind, pose hint, filter options), then builds the session on
// the worker pool (allocating the belief is not free).
// Thread-safety: reentrant.
#ifndef FLOC_SERVER_HANDLERS_CREATE_SESSION_HANDLER_H_
#define FLOC_SERVER_HANDLERS_CREATE_SESSION_HANDLER_H_

#include "absl/status/statusor.h"
#include "server/handlers/handler_context.h"

namespace floc::server {

// InvalidArgument / ResourceExhausted naming the field.
absl::StatusOr<SessionSpec> SessionSpecFromProto(const v1::CreateSessionRequest& request,
                                                 const v1::ServerOptions& options);

grpc::ServerUnaryReactor* HandleCreateSession(const HandlerContext& ctx,
                                              grpc::CallbackServerContext* context,
                                              const v1::CreateSessionRequest* request,
                                              v1::SessionInfo* response);

}  // namespace floc::server

#endif  // FLOC_SERVER_HANDLERS_CREATE_SESSION_HANDLER_H_
