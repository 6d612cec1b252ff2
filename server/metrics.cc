#include "server/metrics.h"

#include <prometheus/text_serializer.h>

#include <exception>

#include "absl/strings/str_cat.h"
#include "server/session.h"
#include "server/status_util.h"

namespace floc::server {
namespace {

const prometheus::Histogram::BucketBoundaries& LatencyBuckets() {
  static const auto* b = new prometheus::Histogram::BucketBoundaries{
      0.0005, 0.001, 0.002, 0.005, 0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0, 2.0, 5.0};
  return *b;
}

}  // namespace

Metrics::Metrics()
    : registry_(std::make_shared<prometheus::Registry>()),
      rpc_(prometheus::BuildCounter()
               .Name("floc_rpc_total")
               .Help("Finished RPCs by method and gRPC code")
               .Register(*registry_)),
      frames_(prometheus::BuildCounter()
                  .Name("floc_frames_total")
                  .Help("Frames localized")
                  .Register(*registry_)),
      stage_(prometheus::BuildHistogram()
                 .Name("floc_stage_latency_seconds")
                 .Help("Per-stage server latency of a frame")
                 .Register(*registry_)),
      sessions_closed_(prometheus::BuildCounter()
                           .Name("floc_sessions_closed_total")
                           .Help("Sessions closed by reason")
                           .Register(*registry_)),
      sessions_created_(prometheus::BuildCounter()
                            .Name("floc_sessions_created_total")
                            .Help("Sessions created")
                            .Register(*registry_)
                            .Add({})),
      sessions_resumed_(prometheus::BuildCounter()
                            .Name("floc_sessions_resumed_total")
                            .Help("Sessions created from a resume token (counted in created too)")
                            .Register(*registry_)
                            .Add({})),
      sessions_resumed_new_version_(
          prometheus::BuildCounter()
              .Name("floc_sessions_resumed_onto_new_version_total")
              .Help("Resumed sessions whose token's floorplan version had been replaced by one "
                    "in the same world frame (counted in resumed too)")
              .Register(*registry_)
              .Add({})),
      sessions_active_(prometheus::BuildGauge()
                           .Name("floc_sessions_active")
                           .Help("Open sessions")
                           .Register(*registry_)
                           .Add({})),
      rejections_(prometheus::BuildCounter()
                      .Name("floc_worker_rejections_total")
                      .Help("Requests refused because the worker queue was full")
                      .Register(*registry_)
                      .Add({})),
      floorplans_(prometheus::BuildGauge()
                      .Name("floc_floorplans")
                      .Help("Floorplans in the registry")
                      .Register(*registry_)
                      .Add({})),
      registry_syncs_(prometheus::BuildCounter()
                          .Name("floc_registry_syncs_total")
                          .Help("Syncs from the shared registry, by result (ok | error: the "
                                "store could not be listed | partial: a version failed)")
                          .Register(*registry_)) {}

Metrics::~Metrics() = default;

absl::Status Metrics::Serve(const std::string& address) {
  try {
    exposer_ = std::make_unique<prometheus::Exposer>(address);
  } catch (const std::exception& e) {
    return absl::UnavailableError(absl::StrCat("metrics endpoint ", address, ": ", e.what()));
  }
  exposer_->RegisterCollectable(registry_);
  return absl::OkStatus();
}

int Metrics::port() const {
  if (!exposer_) return 0;
  const auto ports = exposer_->GetListeningPorts();
  return ports.empty() ? 0 : ports.front();
}

void Metrics::RecordRpc(const std::string& method, grpc::StatusCode code) {
  rpc_.Add({{"method", method}, {"code", GrpcCodeName(code)}}).Increment();
}

void Metrics::RecordFrame(const std::string& kind, const FrameResult& r) {
  frames_.Add({{"kind", kind}}).Increment();
  const auto& t = r.result.timings;
  for (auto [stage, ms] : {std::pair<const char*, double>{"queue", r.queue_ms},
                           {"decode", r.decode_ms},
                           {"rays", r.rays_ms},
                           {"likelihood", t.likelihood_ms},
                           {"predict", t.predict_ms},
                           {"update", t.update_ms},
                           {"estimate", t.estimate_ms},
                           {"total", r.total_ms}}) {
    stage_.Add({{"stage", stage}}, LatencyBuckets()).Observe(ms / 1000.0);
  }
}

void Metrics::SessionCreated() { sessions_created_.Increment(); }
void Metrics::SessionResumed(bool onto_new_version) {
  sessions_resumed_.Increment();
  if (onto_new_version) sessions_resumed_new_version_.Increment();
}

void Metrics::RecordRegistrySync(bool listed, int failed) {
  registry_syncs_.Add({{"result", !listed ? "error" : failed > 0 ? "partial" : "ok"}}).Increment();
}

std::string Metrics::Text() const {
  return prometheus::TextSerializer().Serialize(registry_->Collect());
}
void Metrics::SessionClosed(const std::string& reason) {
  sessions_closed_.Add({{"reason", reason}}).Increment();
}
void Metrics::SetActiveSessions(int n) { sessions_active_.Set(n); }
void Metrics::WorkerRejected() { rejections_.Increment(); }
void Metrics::SetFloorplans(int n) { floorplans_.Set(n); }

}  // namespace floc::server
