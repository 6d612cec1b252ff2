// What every RPC handler may use, and the helpers they share. A handler
// (one per RPC, in this directory) validates and converts the request, calls
// the session manager or registry (on the worker pool when the work is
// heavy), converts the result back and finishes with ToGrpcStatus.
// Thread-safety: HandlerContext is immutable after construction and the
// objects it points to are thread-safe.
#ifndef FLOC_SERVER_HANDLERS_HANDLER_CONTEXT_H_
#define FLOC_SERVER_HANDLERS_HANDLER_CONTEXT_H_

#include <grpcpp/grpcpp.h>

#include <string>

#include "core/parallel.h"
#include "floc/v1/localization.pb.h"
#include "floc/v1/options.pb.h"
#include "server/auth.h"
#include "server/floorplan_registry.h"
#include "server/metrics.h"
#include "server/resume_token.h"
#include "server/session_manager.h"
#include "server/stream_registry.h"

namespace floc::server {

struct HandlerContext {
  SessionManagerInterface* sessions = nullptr;
  FloorplanRegistry* registry = nullptr;  // null in localization-only tests
  core::ThreadPool* pool = nullptr;
  // Floorplan commits (decode + ray-table precompute); null = 'pool'.
  core::ThreadPool* precompute_pool = nullptr;
  Metrics* metrics = nullptr;         // optional
  StreamRegistry* streams = nullptr;  // open Localize streams, for draining; optional
  // Bearer-token auth (server/auth.h); null = off (every caller allowed, and
  // sessions have no owner).
  const TokenStore* auth = nullptr;
  // Signs Estimate.resume_token and verifies CreateSessionRequest's
  // (server/resume_token.h); null = resume off.
  const ResumeSigner* resume = nullptr;
  v1::ServerOptions options;
};

// Records the RPC's outcome in the metrics and logs failures, then finishes.
void FinishUnary(const HandlerContext& ctx, grpc::ServerUnaryReactor* reactor, const char* method,
                 const grpc::Status& status);
void RecordRpc(const HandlerContext& ctx, const char* method, const grpc::Status& status);

// Runs 'work' on the worker pool, or finishes 'reactor' with
// RESOURCE_EXHAUSTED when the pool's queue is full.
void RunOnPool(const HandlerContext& ctx, grpc::ServerUnaryReactor* reactor, const char* method,
               std::function<grpc::Status()> work);

grpc::Status PoolFullStatus();

// The caller's principal ("" with auth off); services.cc has authorized it.
std::string PrincipalOf(const HandlerContext& ctx, const grpc::CallbackServerContext* context);
// With auth on: NOT_FOUND (as for an unknown id) unless the caller created
// 'session_id'. OK with auth off.
grpc::Status RequireOwner(const HandlerContext& ctx, const grpc::CallbackServerContext* context,
                          const std::string& session_id);

// INVALID_ARGUMENT when 'session_id' is empty.
grpc::Status RequireSessionId(const std::string& session_id);
// Sessions using 'floorplan_id' (0 without a session manager).
int ActiveSessions(const HandlerContext& ctx, const std::string& floorplan_id);

void ToProto(const SessionSnapshot& s, double idle_timeout_s, v1::SessionInfo* out);

}  // namespace floc::server

#endif  // FLOC_SERVER_HANDLERS_HANDLER_CONTEXT_H_
