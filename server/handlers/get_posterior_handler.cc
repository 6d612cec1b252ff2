#include "server/handlers/get_posterior_handler.h"

#include "server/conversions.h"
#include "server/status_util.h"

namespace floc::server {

grpc::ServerUnaryReactor* HandleGetPosterior(const HandlerContext& ctx,
                                             grpc::CallbackServerContext* context,
                                             const v1::GetPosteriorRequest* request,
                                             v1::GetPosteriorResponse* response) {
  static constexpr char kMethod[] = "GetPosterior";
  grpc::ServerUnaryReactor* reactor = context->DefaultReactor();
  grpc::Status status = RequireSessionId(request->session_id());
  if (status.ok()) status = RequireOwner(ctx, context, request->session_id());
  const uint32_t side = request->max_side_px();
  if (status.ok() && side != 0 && (side < 16 || side > 4096)) {
    status =
        grpc::Status(grpc::StatusCode::INVALID_ARGUMENT, "max_side_px must be 0 or in [16, 4096]");
  }
  if (!status.ok()) {
    FinishUnary(ctx, reactor, kMethod, status);
    return reactor;
  }
  const HandlerContext* c = &ctx;
  RunOnPool(ctx, reactor, kMethod, [c, id = request->session_id(), side, response] {
    absl::StatusOr<PosteriorImage> img =
        c->sessions->RenderPosterior(id, side == 0 ? 1024 : static_cast<int>(side));
    if (!img.ok()) return ToGrpcStatus(img.status());
    response->set_png(std::move(img->png));
    response->set_width_px(static_cast<uint32_t>(img->width_px));
    response->set_height_px(static_cast<uint32_t>(img->height_px));
    response->set_metres_per_pixel(img->metres_per_pixel);
    ToProto(img->world_from_image_bottom_left, response->mutable_world_from_image_bottom_left());
    return grpc::Status::OK;
  });
  return reactor;
}

}  // namespace floc::server
