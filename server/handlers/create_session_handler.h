// Localization.CreateSession: validates the request (floorplan id, camera,
// observation kind, pose hint, filter options, a client-chosen id, a resume
// token), then builds the session on the worker pool (allocating the belief
// is not free).
// Thread-safety: reentrant.
#ifndef FLOC_SERVER_HANDLERS_CREATE_SESSION_HANDLER_H_
#define FLOC_SERVER_HANDLERS_CREATE_SESSION_HANDLER_H_

#include "absl/status/statusor.h"
#include "server/handlers/handler_context.h"

namespace floc::server {

// InvalidArgument / ResourceExhausted naming the field.
absl::StatusOr<SessionSpec> SessionSpecFromProto(const v1::CreateSessionRequest& request,
                                                 const v1::ServerOptions& options);

// InvalidArgument unless 'id' is a well-formed client-chosen session id
// (CreateSessionRequest.session_id).
absl::Status ValidateClientSessionId(const std::string& id);

// The spec of a session resumed from request.resume_token, for the caller
// 'principal', judging the token's age at 'now'; 'signer' null = resume
// off. Errors as documented on CreateSessionRequest.resume_token.
absl::StatusOr<SessionSpec> ResumedSessionSpec(const v1::CreateSessionRequest& request,
                                               const ResumeSigner* signer,
                                               const std::string& principal,
                                               const v1::ServerOptions& options, absl::Time now);

grpc::ServerUnaryReactor* HandleCreateSession(const HandlerContext& ctx,
                                              grpc::CallbackServerContext* context,
                                              const v1::CreateSessionRequest* request,
                                              v1::SessionInfo* response);

}  // namespace floc::server

#endif  // FLOC_SERVER_HANDLERS_CREATE_SESSION_HANDLER_H_
