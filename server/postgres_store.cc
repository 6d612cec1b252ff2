#include "server/postgres_store.h"

#include <libpq-fe.h>
#include <poll.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <charconv>
#include <memory>
#include <vector>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"

namespace floc::server {
namespace {

// Advisory locks use the namespace 1718382435 ('floc' as an int4): key 0
// for the schema, hashtext(owner) for one owner's publishes. Notifications
// go to channel floc_floorplans with the id as payload.

constexpr char kSchema[] = R"sql(
BEGIN;
SELECT pg_advisory_xact_lock(1718382435, 0);
CREATE TABLE IF NOT EXISTS floc_floorplan_versions (
  id text NOT NULL,
  version text NOT NULL,
  metadata text NOT NULL,
  image bytea NOT NULL,
  yaml bytea NOT NULL,
  PRIMARY KEY (id, version));
CREATE TABLE IF NOT EXISTS floc_floorplans (
  id text PRIMARY KEY,
  version text NOT NULL,
  owner text NOT NULL,
  stored_bytes bigint NOT NULL,
  created_unix_ms bigint NOT NULL,
  generation bigint NOT NULL,
  FOREIGN KEY (id, version) REFERENCES floc_floorplan_versions (id, version));
CREATE SEQUENCE IF NOT EXISTS floc_generation;
COMMIT;
)sql";

using ResultPtr = std::unique_ptr<PGresult, decltype(&PQclear)>;

// One query parameter: text (NUL-terminated) or binary (bytea) bytes.
struct Param {
  const std::string* value;
  bool binary = false;
};

std::string ConnError(PGconn* conn) {
  std::string msg = conn != nullptr ? PQerrorMessage(conn) : "out of memory";
  while (!msg.empty() && (msg.back() == '\n' || msg.back() == ' ')) msg.pop_back();
  return msg;
}

// Unavailable when the connection is gone (the caller may retry on a fresh
// one), Internal for a statement the server refused.
absl::Status QueryError(PGconn* conn, PGresult* res, const char* what) {
  std::string msg = res != nullptr ? PQresultErrorMessage(res) : ConnError(conn);
  while (!msg.empty() && (msg.back() == '\n' || msg.back() == ' ')) msg.pop_back();
  if (PQstatus(conn) != CONNECTION_OK) {
    return absl::UnavailableError(absl::StrCat("shared registry: ", what, ": ", msg));
  }
  return absl::InternalError(absl::StrCat("shared registry: ", what, ": ", msg));
}

absl::StatusOr<ResultPtr> Exec(PGconn* conn, const char* what, const char* sql,
                               const std::vector<Param>& params = {}, bool binary_result = false) {
  std::vector<const char*> values;
  std::vector<int> lengths, formats;
  for (const Param& p : params) {
    values.push_back(p.value->c_str());
    lengths.push_back(static_cast<int>(p.value->size()));
    formats.push_back(p.binary ? 1 : 0);
  }
  ResultPtr res(PQexecParams(conn, sql, static_cast<int>(params.size()), nullptr, values.data(),
                             lengths.data(), formats.data(), binary_result ? 1 : 0),
                &PQclear);
  const ExecStatusType st = res != nullptr ? PQresultStatus(res.get()) : PGRES_FATAL_ERROR;
  if (st != PGRES_COMMAND_OK && st != PGRES_TUPLES_OK) return QueryError(conn, res.get(), what);
  return res;
}

std::string Field(PGresult* res, int row, int col) {
  return std::string(PQgetvalue(res, row, col), static_cast<size_t>(PQgetlength(res, row, col)));
}

int64_t Int64Field(PGresult* res, int row, int col) {
  const std::string s = Field(res, row, col);
  int64_t v = 0;
  std::from_chars(s.data(), s.data() + s.size(), v);
  return v;
}

void Rollback(PGconn* conn) { ResultPtr r(PQexec(conn, "ROLLBACK"), &PQclear); }

}  // namespace

bool IsPostgresUrl(const std::string& url) {
  return absl::StartsWith(url, "postgres://") || absl::StartsWith(url, "postgresql://");
}

std::string RedactPostgresUrl(const std::string& url) {
  // scheme://user:password@host/... -> scheme://user:***@host/...
  const size_t scheme = url.find("://");
  if (scheme == std::string::npos) return url;
  const size_t at = url.find('@', scheme + 3);
  if (at == std::string::npos) return url;
  const size_t colon = url.find(':', scheme + 3);
  if (colon == std::string::npos || colon > at) return url;
  return absl::StrCat(url.substr(0, colon + 1), "***", url.substr(at));
}

PostgresFloorplanStore::PostgresFloorplanStore(std::string url, absl::Duration connect_timeout)
    : url_(std::move(url)), connect_timeout_(connect_timeout) {}

PostgresFloorplanStore::~PostgresFloorplanStore() {
  absl::MutexLock lock(&mu_);
  if (conn_ != nullptr) PQfinish(conn_);
  if (listen_conn_ != nullptr) PQfinish(listen_conn_);
}

absl::StatusOr<pg_conn*> PostgresFloorplanStore::Open() const {
  const std::string timeout =
      absl::StrCat(std::max<int64_t>(1, absl::ToInt64Seconds(connect_timeout_)));
  // dbname is expanded as the URL; the keywords before it are defaults the
  // URL may override.
  const char* keys[] = {"connect_timeout", "application_name", "dbname", nullptr};
  const char* values[] = {timeout.c_str(), "flocd", url_.c_str(), nullptr};
  PGconn* conn = PQconnectdbParams(keys, values, /*expand_dbname=*/1);
  if (conn == nullptr || PQstatus(conn) != CONNECTION_OK) {
    const std::string why = ConnError(conn);
    if (conn != nullptr) PQfinish(conn);
    return absl::UnavailableError(
        absl::StrCat("shared registry ", description(), " unreachable: ", why));
  }
  // Server notices ("relation already exists, skipping") are not errors;
  // libpq would print them to stderr.
  PQsetNoticeProcessor(
      conn, [](void*, const char*) {}, nullptr);
  return conn;
}

absl::StatusOr<std::unique_ptr<PostgresFloorplanStore>> PostgresFloorplanStore::Connect(
    const std::string& url, absl::Duration connect_timeout) {
  if (!IsPostgresUrl(url)) {
    return absl::InvalidArgumentError(absl::StrCat("registry '", RedactPostgresUrl(url),
                                                   "' must be a postgres:// or postgresql:// URL"));
  }
  auto store =
      std::unique_ptr<PostgresFloorplanStore>(new PostgresFloorplanStore(url, connect_timeout));
  {
    absl::MutexLock lock(&store->mu_);
    if (absl::Status s = store->EnsureConnected(); !s.ok()) return s;
    ResultPtr res(PQexec(store->conn_, kSchema), &PQclear);
    if (res == nullptr || PQresultStatus(res.get()) != PGRES_COMMAND_OK) {
      absl::Status s = QueryError(store->conn_, res.get(), "creating the schema");
      Rollback(store->conn_);
      return s;
    }
  }
  if (absl::Status s = store->EnsureListening(); !s.ok()) return s;
  return store;
}

absl::Status PostgresFloorplanStore::Reopen(pg_conn** slot, bool listen) const {
  if (*slot != nullptr && PQstatus(*slot) == CONNECTION_OK) return absl::OkStatus();
  if (*slot != nullptr) {
    PQfinish(*slot);
    *slot = nullptr;
  }
  absl::StatusOr<pg_conn*> conn = Open();
  if (!conn.ok()) return conn.status();
  if (listen) {
    absl::StatusOr<ResultPtr> res = Exec(*conn, "LISTEN", "LISTEN floc_floorplans");
    if (!res.ok()) {
      PQfinish(*conn);
      return res.status();
    }
  }
  *slot = *conn;
  return absl::OkStatus();
}

absl::Status PostgresFloorplanStore::EnsureConnected() { return Reopen(&conn_, false); }

absl::Status PostgresFloorplanStore::EnsureListening() { return Reopen(&listen_conn_, true); }

absl::Status PostgresFloorplanStore::WithRetry(bool transaction,
                                               absl::FunctionRef<absl::Status(pg_conn*)> fn) {
  absl::Status last;
  for (int attempt = 0; attempt < 2; ++attempt) {
    if (absl::Status s = EnsureConnected(); !s.ok()) return s;
    PGconn* const conn = conn_;  // this attempt's connection (mu_ held throughout)
    absl::Status s = [&]() -> absl::Status {
      if (!transaction) return fn(conn);
      if (absl::StatusOr<ResultPtr> r = Exec(conn, "BEGIN", "BEGIN"); !r.ok()) return r.status();
      if (absl::Status body = fn(conn); !body.ok()) return body;
      return Exec(conn, "COMMIT", "COMMIT").status();
    }();
    if (s.ok()) return s;
    if (transaction && PQstatus(conn) == CONNECTION_OK) Rollback(conn);
    last = s;
    if (!absl::IsUnavailable(last)) return last;
  }
  return last;
}

absl::StatusOr<int64_t> PostgresFloorplanStore::Publish(const StoredFloorplan& fp,
                                                        const OwnerQuota& quota) {
  absl::MutexLock lock(&mu_);
  int64_t generation = 0;
  absl::Status s = WithRetry(/*transaction=*/true, [&](PGconn* conn) -> absl::Status {
    if (quota.max_floorplans > 0 || quota.max_bytes > 0) {
      // Serialises one owner's publishes store-wide, so two replicas
      // cannot both pass the check against the state before the other.
      absl::StatusOr<ResultPtr> locked =
          Exec(conn, "locking the owner", "SELECT pg_advisory_xact_lock(1718382435, hashtext($1))",
               {{&fp.owner}});
      if (!locked.ok()) return locked.status();
      absl::StatusOr<ResultPtr> held =
          Exec(conn, "reading the owner's floorplans",
               "SELECT id, stored_bytes FROM floc_floorplans WHERE owner = $1", {{&fp.owner}});
      if (!held.ok()) return held.status();
      std::vector<OwnerHolding> holdings;
      for (int i = 0; i < PQntuples(held->get()); ++i) {
        holdings.push_back({Field(held->get(), i, 0), Int64Field(held->get(), i, 1)});
      }
      if (absl::Status q = CheckOwnerQuota(holdings, fp.id, fp.stored_bytes, quota); !q.ok()) {
        return q;
      }
    }
    absl::StatusOr<ResultPtr> v =
        Exec(conn, "storing the version",
             "INSERT INTO floc_floorplan_versions (id, version, metadata, image, yaml) "
             "VALUES ($1, $2, $3, $4, $5) "
             "ON CONFLICT (id, version) DO UPDATE SET metadata = EXCLUDED.metadata",
             {{&fp.id}, {&fp.version}, {&fp.metadata_json}, {&fp.image, true}, {&fp.yaml, true}});
    if (!v.ok()) return v.status();
    const std::string stored = absl::StrCat(fp.stored_bytes);
    const std::string created = absl::StrCat(fp.created_unix_ms);
    absl::StatusOr<ResultPtr> head =
        Exec(conn, "making the version current",
             "INSERT INTO floc_floorplans (id, version, owner, stored_bytes, created_unix_ms, "
             "generation) VALUES ($1, $2, $3, $4::bigint, $5::bigint, nextval('floc_generation')) "
             "ON CONFLICT (id) DO UPDATE SET version = EXCLUDED.version, owner = EXCLUDED.owner, "
             "stored_bytes = EXCLUDED.stored_bytes, created_unix_ms = EXCLUDED.created_unix_ms, "
             "generation = EXCLUDED.generation RETURNING generation",
             {{&fp.id}, {&fp.version}, {&fp.owner}, {&stored}, {&created}});
    if (!head.ok()) return head.status();
    generation = Int64Field(head->get(), 0, 0);
    absl::StatusOr<ResultPtr> old =
        Exec(conn, "removing replaced versions",
             "DELETE FROM floc_floorplan_versions WHERE id = $1 AND version <> $2",
             {{&fp.id}, {&fp.version}});
    if (!old.ok()) return old.status();
    return Exec(conn, "notifying", "SELECT pg_notify('floc_floorplans', $1)", {{&fp.id}}).status();
  });
  if (!s.ok()) return s;
  return generation;
}

absl::Status PostgresFloorplanStore::Delete(const std::string& id) {
  absl::MutexLock lock(&mu_);
  return WithRetry(/*transaction=*/true, [&](PGconn* conn) -> absl::Status {
    absl::StatusOr<ResultPtr> head =
        Exec(conn, "deleting the floorplan", "DELETE FROM floc_floorplans WHERE id = $1", {{&id}});
    if (!head.ok()) return head.status();
    if (std::string(PQcmdTuples(head->get())) == "0") {
      return absl::NotFoundError(
          absl::StrCat("floorplan '", id, "' not found in the shared registry"));
    }
    absl::StatusOr<ResultPtr> versions =
        Exec(conn, "deleting its versions", "DELETE FROM floc_floorplan_versions WHERE id = $1",
             {{&id}});
    if (!versions.ok()) return versions.status();
    return Exec(conn, "notifying", "SELECT pg_notify('floc_floorplans', $1)", {{&id}}).status();
  });
}

absl::StatusOr<std::vector<StoredHead>> PostgresFloorplanStore::ListHeads() {
  absl::MutexLock lock(&mu_);
  std::vector<StoredHead> heads;
  absl::Status s = WithRetry(/*transaction=*/false, [&](PGconn* conn) -> absl::Status {
    absl::StatusOr<ResultPtr> res =
        Exec(conn, "listing floorplans",
             "SELECT id, version, generation FROM floc_floorplans ORDER BY id");
    if (!res.ok()) return res.status();
    heads.clear();
    for (int i = 0; i < PQntuples(res->get()); ++i) {
      heads.push_back(
          {Field(res->get(), i, 0), Field(res->get(), i, 1), Int64Field(res->get(), i, 2)});
    }
    return absl::OkStatus();
  });
  if (!s.ok()) return s;
  return heads;
}

absl::StatusOr<StoredFloorplan> PostgresFloorplanStore::Fetch(const std::string& id) {
  absl::MutexLock lock(&mu_);
  StoredFloorplan fp;
  absl::Status s = WithRetry(/*transaction=*/false, [&](PGconn* conn) -> absl::Status {
    // Binary results (the bytea columns come as raw bytes); the integers are
    // cast to text so they need no binary decoding.
    absl::StatusOr<ResultPtr> res = Exec(
        conn, "fetching the floorplan",
        "SELECT f.version, v.metadata, v.image, v.yaml, f.owner, f.stored_bytes::text, "
        "f.created_unix_ms::text, f.generation::text FROM floc_floorplans f "
        "JOIN floc_floorplan_versions v ON v.id = f.id AND v.version = f.version WHERE f.id = $1",
        {{&id}}, /*binary_result=*/true);
    if (!res.ok()) return res.status();
    PGresult* r = res->get();
    if (PQntuples(r) == 0) {
      return absl::NotFoundError(
          absl::StrCat("floorplan '", id, "' not found in the shared registry"));
    }
    fp.id = id;
    fp.version = Field(r, 0, 0);
    fp.metadata_json = Field(r, 0, 1);
    fp.image = Field(r, 0, 2);
    fp.yaml = Field(r, 0, 3);
    fp.owner = Field(r, 0, 4);
    fp.stored_bytes = Int64Field(r, 0, 5);
    fp.created_unix_ms = Int64Field(r, 0, 6);
    fp.generation = Int64Field(r, 0, 7);
    return absl::OkStatus();
  });
  if (!s.ok()) return s;
  return fp;
}

absl::StatusOr<bool> PostgresFloorplanStore::WaitForChange(absl::Duration timeout) {
  const absl::Time deadline = absl::Now() + timeout;
  auto fail_after_timeout = [&](absl::Status s) -> absl::StatusOr<bool> {
    absl::SleepFor(std::max(absl::ZeroDuration(), deadline - absl::Now()));
    return s;
  };
  if (absl::Status s = EnsureListening(); !s.ok()) return fail_after_timeout(s);
  bool changed = false;
  for (;;) {
    while (PGnotify* n = PQnotifies(listen_conn_)) {
      changed = true;
      PQfreemem(n);
    }
    if (changed) return true;
    const int64_t ms = absl::ToInt64Milliseconds(deadline - absl::Now());
    if (ms <= 0) return false;
    pollfd fd{.fd = PQsocket(listen_conn_), .events = POLLIN, .revents = 0};
    const int ready = poll(&fd, 1, static_cast<int>(std::min<int64_t>(ms, 1 << 30)));
    if (ready < 0 && errno != EINTR) {
      return fail_after_timeout(absl::UnavailableError("shared registry: poll failed"));
    }
    if (ready > 0 && PQconsumeInput(listen_conn_) == 0) {
      const std::string why = ConnError(listen_conn_);
      PQfinish(listen_conn_);
      listen_conn_ = nullptr;
      return fail_after_timeout(
          absl::UnavailableError(absl::StrCat("shared registry: notifications lost: ", why)));
    }
  }
}

}  // namespace floc::server
