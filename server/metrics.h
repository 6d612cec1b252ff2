// Prometheus metrics (Debian's prometheus-cpp), served over HTTP at
// /metrics on ServerOptions.metrics_address. Names:
//   floc_sessions_active                  gauge
//   floc_sessions_created_total           counter
//   floc_sessions_resumed_total           counter: created from a resume token (of the above)
//   floc_sessions_resumed_onto_new_version_total
//                                         counter: of those, onto a newer version of the
//                                         floorplan in the same world frame
//   floc_sessions_closed_total{reason}    counter (client | idle | floorplan_deleted)
//   floc_frames_total{kind}               counter (depth | rays | rgb)
//   floc_stage_latency_seconds{stage}     histogram (queue, decode, rays, likelihood,
//                                         predict, update, estimate, total)
//   floc_rpc_total{method,code}           counter: every finished RPC by gRPC code
//   floc_worker_rejections_total          counter: RESOURCE_EXHAUSTED from a full queue
//   floc_floorplans                       gauge
// Thread-safety: all methods are thread-safe (prometheus-cpp metrics are).
#ifndef FLOC_SERVER_METRICS_H_
#define FLOC_SERVER_METRICS_H_

#include <grpcpp/support/status.h>
#include <prometheus/counter.h>
#include <prometheus/exposer.h>
#include <prometheus/family.h>
#include <prometheus/gauge.h>
#include <prometheus/histogram.h>
#include <prometheus/registry.h>

#include <memory>
#include <string>

#include "absl/status/statusor.h"

namespace floc::server {

struct FrameResult;

class Metrics {
 public:
  // Metrics without an HTTP endpoint (tests, benchmarks).
  Metrics();
  ~Metrics();
  Metrics(const Metrics&) = delete;
  Metrics& operator=(const Metrics&) = delete;

  // Starts the HTTP endpoint on 'address' (host:port; port 0 = any free).
  absl::Status Serve(const std::string& address);
  // The Prometheus text exposition of every metric (what /metrics serves).
  std::string Text() const;
  int port() const;  // bound port, 0 when not serving

  void RecordRpc(const std::string& method, grpc::StatusCode code);
  void RecordFrame(const std::string& kind, const FrameResult& result);
  void SessionCreated();
  void SessionResumed(bool onto_new_version);
  void SessionClosed(const std::string& reason);
  void SetActiveSessions(int n);
  void WorkerRejected();
  void SetFloorplans(int n);
  // One sync from the shared registry: 'listed' false when the store could
  // not be read, 'failed' versions that did not fetch or verify.
  void RecordRegistrySync(bool listed, int failed);

  prometheus::Registry& registry() { return *registry_; }

 private:
  std::shared_ptr<prometheus::Registry> registry_;
  std::unique_ptr<prometheus::Exposer> exposer_;
  prometheus::Family<prometheus::Counter>& rpc_;
  prometheus::Family<prometheus::Counter>& frames_;
  prometheus::Family<prometheus::Histogram>& stage_;
  prometheus::Family<prometheus::Counter>& sessions_closed_;
  prometheus::Counter& sessions_created_;
  prometheus::Counter& sessions_resumed_;
  prometheus::Counter& sessions_resumed_new_version_;
  prometheus::Gauge& sessions_active_;
  prometheus::Counter& rejections_;
  prometheus::Gauge& floorplans_;
  prometheus::Family<prometheus::Counter>& registry_syncs_;
};

}  // namespace floc::server

#endif  // FLOC_SERVER_METRICS_H_
