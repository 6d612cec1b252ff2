// Localization.Localize: a bidirectional stream reactor. Frames are read one
// at a time; each is validated on the gRPC thread (cheap checks), then
// decoded and localized on the worker pool, and its Estimate is written from
// the worker. While a frame is being processed the next one is read ahead
// (at most one frame waits), so there is at most one read, one frame in
// work and one write at any time: memory per stream is bounded. When the
// worker queue is full that frame is answered DROPPED_BUSY and the stream
// goes on.
// Thread-safety: the reactor's state is guarded by its own mutex; gRPC
// callbacks and the worker may run concurrently.
#ifndef FLOC_SERVER_HANDLERS_LOCALIZE_HANDLER_H_
#define FLOC_SERVER_HANDLERS_LOCALIZE_HANDLER_H_

#include <string>

#include "absl/status/statusor.h"
#include "server/handlers/handler_context.h"

namespace floc::server {

inline constexpr char kSessionMetadataKey[] = "x-floc-session";

// Validates one frame and resolves its session id against the stream's
// ('bound_session': from metadata or the first frame; empty = none yet).
// Moves the payload out of 'frame'.
absl::StatusOr<FrameInput> FrameFromProto(v1::Frame* frame, const std::string& bound_session,
                                          const v1::ServerOptions& options,
                                          std::string* session_id);

grpc::ServerBidiReactor<grpc::ByteBuffer, grpc::ByteBuffer>* HandleLocalize(
    const HandlerContext& ctx, grpc::CallbackServerContext* context);

}  // namespace floc::server

#endif  // FLOC_SERVER_HANDLERS_LOCALIZE_HANDLER_H_
