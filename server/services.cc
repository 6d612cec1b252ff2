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

grpc::ServerReadReactor<v1::UploadFloorplanRequest>* FloorplanAdminService::UploadFloorplan(
    grpc::CallbackServerContext* context, v1::UploadFloorplanResponse* response) {
  return HandleUploadFloorplan(ctx_, context, response);
}
grpc::ServerUnaryReactor* FloorplanAdminService::GetFloorplan(
    grpc::CallbackServerContext* context, const v1::GetFloorplanRequest* request,
    v1::FloorplanInfo* response) {
  return HandleGetFloorplan(ctx_, context, request, response);
}
grpc::ServerUnaryReactor* FloorplanAdminService::ListFloorplans(
    grpc::CallbackServerContext* context, const v1::ListFloorplansRequest* request,
    v1::ListFloorplansResponse* response) {
  return HandleListFloorplans(ctx_, context, request, response);
}
grpc::ServerUnaryReactor* FloorplanAdminService::DeleteFloorplan(
    grpc::CallbackServerContext* context, const v1::DeleteFloorplanRequest* request,
    v1::DeleteFloorplanResponse* response) {
  return HandleDeleteFloorplan(ctx_, context, request, response);
}

grpc::ServerUnaryReactor* LocalizationService::CreateSession(
    grpc::CallbackServerContext* context, const v1::CreateSessionRequest* request,
    v1::SessionInfo* response) {
  return HandleCreateSession(ctx_, context, request, response);
}
grpc::ServerBidiReactor<grpc::ByteBuffer, grpc::ByteBuffer>* LocalizationService::Localize(
    grpc::CallbackServerContext* context) {
  return HandleLocalize(ctx_, context);
}
grpc::ServerUnaryReactor* LocalizationService::GetSession(grpc::CallbackServerContext* context,
                                                          const v1::GetSessionRequest* request,
                                                          v1::SessionInfo* response) {
  return HandleGetSession(ctx_, context, request, response);
}
grpc::ServerUnaryReactor* LocalizationService::CloseSession(grpc::CallbackServerContext* context,
                                                            const v1::CloseSessionRequest* request,
                                                            v1::CloseSessionResponse* response) {
  return HandleCloseSession(ctx_, context, request, response);
}
grpc::ServerUnaryReactor* LocalizationService::GetPosterior(grpc::CallbackServerContext* context,
                                                            const v1::GetPosteriorRequest* request,
                                                            v1::GetPosteriorResponse* response) {
  return HandleGetPosterior(ctx_, context, request, response);
}

}  // namespace floc::server
