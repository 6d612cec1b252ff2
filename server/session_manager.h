// The owner of all sessions, behind a mockable interface (handlers only see
// SessionManagerInterface). Sessions live in a map under the manager's mutex;
// a call copies the session's shared_ptr, drops the manager lock and then
// works under the session's own lock, so one slow session never blocks the
// others and check-and-act happens under a single session lock.
// Thread-safety: all methods are thread-safe.
#ifndef FLOC_SERVER_SESSION_MANAGER_H_
#define FLOC_SERVER_SESSION_MANAGER_H_

#include <memory>
#include <string>
#include <thread>

#include "absl/container/flat_hash_map.h"
#include "absl/container/flat_hash_set.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "core/parallel.h"
#include "core/ray_encoder.h"
#include "server/floorplan_registry.h"
#include "server/metrics.h"
#include "server/session.h"

namespace floc::server {

// A fresh session id: "s-" + 32 hex digits, 128 bits from OpenSSL's CSPRNG
// (RAND_bytes, seeded by the OS). Not predictable from earlier ids. Aborts
// the process if the CSPRNG fails (it never degrades to a weaker source).
std::string RandomSessionId();

class SessionManagerInterface {
 public:
  virtual ~SessionManagerInterface() = default;
  // NotFound for an unknown floorplan (or version), ResourceExhausted at the
  // session cap, FailedPrecondition for RGB without a model.
  virtual absl::StatusOr<SessionSnapshot> CreateSession(const SessionSpec& spec) = 0;
  // NotFound for an unknown session; otherwise Session::ProcessFrame.
  virtual absl::StatusOr<FrameResult> ProcessFrame(const std::string& session_id,
                                                   const FrameInput& frame) = 0;
  virtual absl::StatusOr<SessionSnapshot> GetSession(const std::string& session_id) = 0;
  // Returns the final snapshot. NotFound for an unknown session.
  virtual absl::StatusOr<SessionSnapshot> CloseSession(const std::string& session_id) = 0;
  virtual absl::StatusOr<PosteriorImage> RenderPosterior(const std::string& session_id,
                                                         int max_side_px) = 0;
  // NotFound (worded as for an unknown id) unless 'principal' owns the session.
  virtual absl::Status CheckOwner(const std::string& session_id, const std::string& principal) = 0;
  virtual int CountSessionsUsing(const std::string& floorplan_id) = 0;
  // Closes every session on 'floorplan_id'; returns how many.
  virtual int CloseSessionsUsing(const std::string& floorplan_id) = 0;
  virtual int num_sessions() = 0;
};

class SessionManager : public SessionManagerInterface {
 public:
  struct Options {
    int max_sessions = 64;
    int max_sessions_per_principal = 0;  // 0 = only max_sessions
    absl::Duration idle_timeout = absl::Minutes(10);
    absl::Duration sweep_interval = absl::Seconds(5);
    FrameLimits frame_limits;
  };
  // 'registry' must outlive the manager; 'encoder', 'compute' and 'metrics'
  // are optional (nullptr) and must outlive it too. Starts the idle sweeper.
  SessionManager(const Options& options, FloorplanRegistry* registry,
                 core::RayEncoderInterface* encoder, core::ThreadPool* compute, Metrics* metrics);
  ~SessionManager() override;  // stops the sweeper
  SessionManager(const SessionManager&) = delete;
  SessionManager& operator=(const SessionManager&) = delete;

  absl::StatusOr<SessionSnapshot> CreateSession(const SessionSpec& spec) override;
  absl::StatusOr<FrameResult> ProcessFrame(const std::string& session_id,
                                           const FrameInput& frame) override;
  absl::StatusOr<SessionSnapshot> GetSession(const std::string& session_id) override;
  absl::StatusOr<SessionSnapshot> CloseSession(const std::string& session_id) override;
  absl::StatusOr<PosteriorImage> RenderPosterior(const std::string& session_id,
                                                 int max_side_px) override;
  absl::Status CheckOwner(const std::string& session_id, const std::string& principal) override;
  int CountSessionsUsing(const std::string& floorplan_id) override;
  int CloseSessionsUsing(const std::string& floorplan_id) override;
  int num_sessions() override;

  // Closes sessions idle since before 'now - idle_timeout'; returns how many.
  // (The sweeper calls it; tests may call it with a future 'now'.)
  int ExpireIdle(absl::Time now);

 private:
  absl::StatusOr<std::shared_ptr<Session>> Find(const std::string& session_id);
  void SweepLoop();
  std::string NewSessionId() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  // Sessions 'owner' holds, being built ones included.
  int SessionsOf(const std::string& owner) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);

  const Options options_;
  FloorplanRegistry* const registry_;
  core::RayEncoderInterface* const encoder_;
  core::ThreadPool* const compute_;
  Metrics* const metrics_;

  absl::Mutex mu_;
  absl::flat_hash_map<std::string, std::shared_ptr<Session>> sessions_ ABSL_GUARDED_BY(mu_);
  int creating_ ABSL_GUARDED_BY(mu_) = 0;  // reserved slots of sessions being built
  // The same reservations per owner (SessionSpec.owner).
  absl::flat_hash_map<std::string, int> creating_by_owner_ ABSL_GUARDED_BY(mu_);
  // Ids of sessions being built, so two creates cannot take one id.
  absl::flat_hash_set<std::string> creating_ids_ ABSL_GUARDED_BY(mu_);
  bool stopping_ ABSL_GUARDED_BY(mu_) = false;
  std::thread sweeper_;
};

}  // namespace floc::server

#endif  // FLOC_SERVER_SESSION_MANAGER_H_
