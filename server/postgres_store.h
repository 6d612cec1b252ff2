// SharedFloorplanStore on PostgreSQL (libpq), for several flocd replicas.
//
// Schema (created on first connect, under an advisory lock so replicas
// starting together do not race):
//   floc_floorplan_versions(id, version, metadata, image bytea, yaml bytea)
//   floc_floorplans(id PK, version -> versions, owner, stored_bytes,
//                   created_unix_ms, generation)
//   sequence floc_generation: one value per change, store-wide
// A publish is one transaction: per-owner advisory lock, quota check, the
// version row, the current row with a new generation, removal of the id's
// other versions, and NOTIFY floc_floorplans '<id>' (delivered at commit).
// Listeners reconcile against floc_floorplans (ListHeads), so a missed
// notification is repaired by the next periodic reconciliation.
//
// Connections: one for requests (guarded by a mutex; reset and retried once
// when it broke) and one for LISTEN, used only by WaitForChange's thread.
// Thread-safety: thread-safe.
#ifndef FLOC_SERVER_POSTGRES_STORE_H_
#define FLOC_SERVER_POSTGRES_STORE_H_

#include <memory>
#include <string>

#include "absl/functional/function_ref.h"
#include "absl/synchronization/mutex.h"
#include "server/shared_store.h"

struct pg_conn;

namespace floc::server {

// True for "postgres://..." and "postgresql://..." URLs.
bool IsPostgresUrl(const std::string& url);
// 'url' with any password replaced by "***", for logs and errors.
std::string RedactPostgresUrl(const std::string& url);

class PostgresFloorplanStore : public SharedFloorplanStore {
 public:
  // Connects both connections (within 'connect_timeout'), creates the
  // schema if needed and starts listening. Unavailable (with libpq's
  // reason, password redacted) when the server cannot be reached;
  // InvalidArgument for a URL that is not postgres:// or postgresql://.
  static absl::StatusOr<std::unique_ptr<PostgresFloorplanStore>> Connect(
      const std::string& url, absl::Duration connect_timeout);
  ~PostgresFloorplanStore() override;

  absl::StatusOr<int64_t> Publish(const StoredFloorplan& fp, const OwnerQuota& quota) override;
  absl::Status Delete(const std::string& id) override;
  absl::StatusOr<std::vector<StoredHead>> ListHeads() override;
  absl::StatusOr<StoredFloorplan> Fetch(const std::string& id) override;
  absl::StatusOr<bool> WaitForChange(absl::Duration timeout) override;
  std::string description() const override { return RedactPostgresUrl(url_); }

 private:
  PostgresFloorplanStore(std::string url, absl::Duration connect_timeout);
  // Opens a connection; Unavailable with libpq's message on failure.
  absl::StatusOr<pg_conn*> Open() const;
  // Keeps '*slot' a working connection: returns at once when it is one,
  // else closes it and opens a new one (LISTENing when 'listen').
  absl::Status Reopen(pg_conn** slot, bool listen) const;
  absl::Status EnsureConnected() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  absl::Status EnsureListening();
  // Runs 'fn' on the request connection, inside BEGIN/COMMIT when
  // 'transaction' (rolled back when fn or COMMIT fails). When the
  // connection had broken (Unavailable), runs it once more on a fresh one:
  // a server restart or an idle connection a proxy cut costs no request.
  // Every caller's statements are idempotent, so the retry is safe.
  absl::Status WithRetry(bool transaction, absl::FunctionRef<absl::Status(pg_conn*)> fn)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);

  const std::string url_;
  const absl::Duration connect_timeout_;
  absl::Mutex mu_;
  pg_conn* conn_ ABSL_GUARDED_BY(mu_) = nullptr;
  pg_conn* listen_conn_ = nullptr;  // WaitForChange's thread only
};

}  // namespace floc::server

#endif  // FLOC_SERVER_POSTGRES_STORE_H_
