#include "server/services.h"

#include "server/handlers/close_session_handler.h"
#include "server/handlers/create_session_handler.h"
#include "server/handlers/delete_floorplan_handler.h"
#include "server/handlers/get_floorplan_handler.h"
#include "server/handlers/get_posterior_handler.h"
#include "server/handlers/get_session_handler.h"
#include "server/handlers/list_floorplans_handler.h"
#include "server/handlers/localize_handler.h"
#include "server/handlers/upload_floorplan_handler.h"

namespace floc::server {
namespace {

// Every RPC is authorized here, before its handler runs (server/auth.h):
// with auth on, the caller's token must carry the method's role.
grpc::Status Authorize(const HandlerContext& ctx, grpc::CallbackServerContext* context, Role role,
                       const char* method) {
  if (ctx.auth == nullptr) return grpc::Status::OK;
  Principal principal;
  grpc::Status status = ctx.auth->Authorize(context->client_metadata(), role, method, &principal);
  if (!status.ok()) RecordRpc(ctx, method, status);
  return status;
}

grpc::ServerUnaryReactor* Refuse(grpc::CallbackServerContext* context, const grpc::Status& status) {
  grpc::ServerUnaryReactor* reactor = context->DefaultReactor();
  reactor->Finish(status);
  return reactor;
}

// A stream refused before it starts: finishes at once.
template <typename Base>
class RefusedStream : public Base {
 public:
  explicit RefusedStream(const grpc::Status& status) { this->Finish(status); }
  void OnDone() override { delete this; }
};

}  // namespace

grpc::ServerReadReactor<v1::UploadFloorplanRequest>* FloorplanAdminService::UploadFloorplan(
    grpc::CallbackServerContext* context, v1::UploadFloorplanResponse* response) {
  if (grpc::Status a = Authorize(ctx_, context, Role::kAdmin, "UploadFloorplan"); !a.ok())
    return new RefusedStream<grpc::ServerReadReactor<v1::UploadFloorplanRequest>>(a);
  return HandleUploadFloorplan(ctx_, context, response);
}
grpc::ServerUnaryReactor* FloorplanAdminService::GetFloorplan(
    grpc::CallbackServerContext* context, const v1::GetFloorplanRequest* request,
    v1::FloorplanInfo* response) {
  if (grpc::Status a = Authorize(ctx_, context, Role::kRead, "GetFloorplan"); !a.ok())
    return Refuse(context, a);
  return HandleGetFloorplan(ctx_, context, request, response);
}
grpc::ServerUnaryReactor* FloorplanAdminService::ListFloorplans(
    grpc::CallbackServerContext* context, const v1::ListFloorplansRequest* request,
    v1::ListFloorplansResponse* response) {
  if (grpc::Status a = Authorize(ctx_, context, Role::kRead, "ListFloorplans"); !a.ok())
    return Refuse(context, a);
  return HandleListFloorplans(ctx_, context, request, response);
}
grpc::ServerUnaryReactor* FloorplanAdminService::DeleteFloorplan(
    grpc::CallbackServerContext* context, const v1::DeleteFloorplanRequest* request,
    v1::DeleteFloorplanResponse* response) {
  if (grpc::Status a = Authorize(ctx_, context, Role::kAdmin, "DeleteFloorplan"); !a.ok())
    return Refuse(context, a);
  return HandleDeleteFloorplan(ctx_, context, request, response);
}

grpc::ServerUnaryReactor* LocalizationService::CreateSession(
    grpc::CallbackServerContext* context, const v1::CreateSessionRequest* request,
    v1::SessionInfo* response) {
  if (grpc::Status a = Authorize(ctx_, context, Role::kLocalize, "CreateSession"); !a.ok())
    return Refuse(context, a);
  return HandleCreateSession(ctx_, context, request, response);
}
grpc::ServerBidiReactor<grpc::ByteBuffer, grpc::ByteBuffer>* LocalizationService::Localize(
    grpc::CallbackServerContext* context) {
  if (grpc::Status a = Authorize(ctx_, context, Role::kLocalize, "Localize"); !a.ok())
    return new RefusedStream<grpc::ServerBidiReactor<grpc::ByteBuffer, grpc::ByteBuffer>>(a);
  return HandleLocalize(ctx_, context);
}
grpc::ServerUnaryReactor* LocalizationService::GetSession(grpc::CallbackServerContext* context,
                                                          const v1::GetSessionRequest* request,
                                                          v1::SessionInfo* response) {
  if (grpc::Status a = Authorize(ctx_, context, Role::kLocalize, "GetSession"); !a.ok())
    return Refuse(context, a);
  return HandleGetSession(ctx_, context, request, response);
}
grpc::ServerUnaryReactor* LocalizationService::CloseSession(grpc::CallbackServerContext* context,
                                                            const v1::CloseSessionRequest* request,
                                                            v1::CloseSessionResponse* response) {
  if (grpc::Status a = Authorize(ctx_, context, Role::kLocalize, "CloseSession"); !a.ok())
    return Refuse(context, a);
  return HandleCloseSession(ctx_, context, request, response);
}
grpc::ServerUnaryReactor* LocalizationService::GetPosterior(grpc::CallbackServerContext* context,
                                                            const v1::GetPosteriorRequest* request,
                                                            v1::GetPosteriorResponse* response) {
  if (grpc::Status a = Authorize(ctx_, context, Role::kLocalize, "GetPosterior"); !a.ok())
    return Refuse(context, a);
  return HandleGetPosterior(ctx_, context, request, response);
}

}  // namespace floc::server
