#include "server/handlers/upload_floorplan_handler.h"

#include <spdlog/spdlog.h>

#include <atomic>
#include <memory>

#include "absl/strings/str_cat.h"
#include "server/status_util.h"

namespace floc::server {
namespace {

constexpr char kMethod[] = "UploadFloorplan";

class UploadReactor : public grpc::ServerReadReactor<v1::UploadFloorplanRequest> {
 public:
  UploadReactor(const HandlerContext& ctx, grpc::CallbackServerContext* context,
                v1::UploadFloorplanResponse* response)
      : ctx_(ctx), context_(context), response_(response) {
    if (ctx_.registry == nullptr) {
      Done(grpc::Status(grpc::StatusCode::UNIMPLEMENTED, "no floorplan registry"));
      return;
    }
    StartRead(&request_);
  }

  void OnReadDone(bool ok) override {
    if (!ok) {
      if (context_->IsCancelled()) {
        upload_.reset();
        Done(grpc::Status::CANCELLED);
        return;
      }
      if (upload_ == nullptr) {
        Done(grpc::Status(grpc::StatusCode::INVALID_ARGUMENT, "upload ended before any metadata"));
        return;
      }
      Commit();
      return;
    }
    absl::Status status;
    if (request_.has_metadata()) {
      if (upload_ != nullptr) {
        status =
            absl::InvalidArgumentError("metadata sent twice: only the first message may carry it");
      } else {
        absl::StatusOr<std::unique_ptr<FloorplanRegistry::Upload>> u =
            ctx_.registry->BeginUpload(request_.metadata(), PrincipalOf(ctx_, context_));
        status = u.status();
        if (u.ok()) upload_ = std::move(*u);
      }
    } else if (request_.has_chunk()) {
      if (upload_ == nullptr) {
        status = absl::InvalidArgumentError("the first message must carry metadata, not a chunk");
      } else {
        const v1::Chunk& c = request_.chunk();
        status = upload_->Append(c.part(), c.offset(), c.data());
      }
    } else {
      status = absl::InvalidArgumentError("empty UploadFloorplanRequest (set metadata or chunk)");
    }
    if (!status.ok()) {
      upload_.reset();  // removes the temporary directory
      Done(ToGrpcStatus(status));
      return;
    }
    StartRead(&request_);
  }

  void OnDone() override { delete this; }

 private:
  // On the precompute pool: a big ray table must not hold a request worker.
  void Commit() {
    core::ThreadPool* pool = ctx_.precompute_pool != nullptr ? ctx_.precompute_pool : ctx_.pool;
    const bool accepted = pool->TrySchedule([this] {
      bool unchanged = false;
      const std::string id = upload_->metadata().id();
      absl::StatusOr<std::shared_ptr<const FloorplanEntry>> entry =
          ctx_.registry->Commit(std::move(upload_), &unchanged);
      if (!entry.ok()) {
        Done(ToGrpcStatus(entry.status()));
        return;
      }
      ToProto(**entry, response_->mutable_floorplan());
      response_->mutable_floorplan()->set_active_sessions(
          ctx_.sessions != nullptr ? ctx_.sessions->CountSessionsUsing(id) : 0);
      response_->set_unchanged(unchanged);
      if (ctx_.metrics != nullptr) ctx_.metrics->SetFloorplans(ctx_.registry->size());
      spdlog::info(
          "event=floorplan_uploaded id={} version={} size_m={:.1f}x{:.1f} build_ms={:.1f} "
          "cached={}",
          id, (*entry)->version.substr(0, 12), (*entry)->floorplan->width_m(),
          (*entry)->floorplan->height_m(), (*entry)->precompute.build_ms(),
          (*entry)->precompute.loaded_from_cache());
      Done(grpc::Status::OK);
    });
    if (!accepted) {
      upload_.reset();
      if (ctx_.metrics != nullptr) ctx_.metrics->WorkerRejected();
      Done(ctx_.precompute_pool != nullptr
               ? grpc::Status(grpc::StatusCode::RESOURCE_EXHAUSTED,
                              "server busy: other floorplan commits are being precomputed "
                              "(workers.precompute_queue is full); retry later")
               : PoolFullStatus());
    }
  }

  void Done(const grpc::Status& status) {
    RecordRpc(ctx_, kMethod, status);
    Finish(status);
  }

  const HandlerContext& ctx_;
  grpc::CallbackServerContext* const context_;
  v1::UploadFloorplanResponse* const response_;
  v1::UploadFloorplanRequest request_;
  std::unique_ptr<FloorplanRegistry::Upload> upload_;
};

}  // namespace

grpc::ServerReadReactor<v1::UploadFloorplanRequest>* HandleUploadFloorplan(
    const HandlerContext& ctx, grpc::CallbackServerContext* context,
    v1::UploadFloorplanResponse* response) {
  return new UploadReactor(ctx, context, response);
}

}  // namespace floc::server
