// The generated callback services. Each method only delegates to its
// handler in server/handlers/ (one per RPC), in the style of Cartographer's
// handler registration list.
// Thread-safety: the services are stateless beyond the shared context.
#ifndef FLOC_SERVER_SERVICES_H_
#define FLOC_SERVER_SERVICES_H_

#include "floc/v1/floorplan_admin.grpc.pb.h"
#include "floc/v1/localization.grpc.pb.h"
#include "server/handlers/handler_context.h"

namespace floc::server {

class FloorplanAdminService final : public v1::FloorplanAdmin::CallbackService {
 public:
  explicit FloorplanAdminService(const HandlerContext* ctx) : ctx_(*ctx) {}
  grpc::ServerReadReactor<v1::UploadFloorplanRequest>* UploadFloorplan(
      grpc::CallbackServerContext* context, v1::UploadFloorplanResponse* response) override;
  grpc::ServerUnaryReactor* GetFloorplan(grpc::CallbackServerContext* context,
                                         const v1::GetFloorplanRequest* request,
                                         v1::FloorplanInfo* response) override;
  grpc::ServerUnaryReactor* ListFloorplans(grpc::CallbackServerContext* context,
                                           const v1::ListFloorplansRequest* request,
                                           v1::ListFloorplansResponse* response) override;
  grpc::ServerUnaryReactor* DeleteFloorplan(grpc::CallbackServerContext* context,
                                            const v1::DeleteFloorplanRequest* request,
                                            v1::DeleteFloorplanResponse* response) override;

 private:
  const HandlerContext& ctx_;
};

// Localize is a raw (byte) callback method so that its handler can answer a
// malformed Frame with INVALID_ARGUMENT (localize_handler.cc); the wire
// format is the generated one, so clients use the generated stubs.
using LocalizationServiceBase = v1::Localization::WithCallbackMethod_CreateSession<
    v1::Localization::WithRawCallbackMethod_Localize<
        v1::Localization::WithCallbackMethod_GetSession<
            v1::Localization::WithCallbackMethod_CloseSession<
                v1::Localization::WithCallbackMethod_GetPosterior<v1::Localization::Service>>>>>;

class LocalizationService final : public LocalizationServiceBase {
 public:
  explicit LocalizationService(const HandlerContext* ctx) : ctx_(*ctx) {}
  grpc::ServerUnaryReactor* CreateSession(grpc::CallbackServerContext* context,
                                          const v1::CreateSessionRequest* request,
                                          v1::SessionInfo* response) override;
  grpc::ServerBidiReactor<grpc::ByteBuffer, grpc::ByteBuffer>* Localize(
      grpc::CallbackServerContext* context) override;
  grpc::ServerUnaryReactor* GetSession(grpc::CallbackServerContext* context,
                                       const v1::GetSessionRequest* request,
                                       v1::SessionInfo* response) override;
  grpc::ServerUnaryReactor* CloseSession(grpc::CallbackServerContext* context,
                                         const v1::CloseSessionRequest* request,
                                         v1::CloseSessionResponse* response) override;
  grpc::ServerUnaryReactor* GetPosterior(grpc::CallbackServerContext* context,
                                         const v1::GetPosteriorRequest* request,
                                         v1::GetPosteriorResponse* response) override;

 private:
  const HandlerContext& ctx_;
};

}  // namespace floc::server

#endif  // FLOC_SERVER_SERVICES_H_
