#include "server/session_manager.h"

#include <malloc.h>
#include <openssl/rand.h>
#include <spdlog/spdlog.h>

#include <cstdlib>
#include <utility>
#include <vector>

#include "absl/strings/escaping.h"
#include "absl/strings/str_cat.h"

namespace floc::server {
namespace {

// Returns the pages of freed sessions (beliefs are megabytes each) to the OS.
// glibc keeps freed heap memory, and its dynamic mmap threshold means large
// blocks freed once come from the heap afterwards: without this, flocd's RSS
// stays near its peak after sessions close (floc_service_bench
// --memory_sessions 64: 536-642 MiB after closing, from 112 MiB before). Call
// with no lock held.
void ReleaseFreedMemory() { malloc_trim(0); }

}  // namespace

SessionManager::SessionManager(const Options& options, FloorplanRegistry* registry,
                               core::RayEncoderInterface* encoder, core::ThreadPool* compute,
                               Metrics* metrics)
    : options_(options),
      registry_(registry),
      encoder_(encoder),
      compute_(compute),
      metrics_(metrics),
      sweeper_([this] { SweepLoop(); }) {}

SessionManager::~SessionManager() {
  {
    absl::MutexLock lock(&mu_);
    stopping_ = true;
  }
  sweeper_.join();
}

void SessionManager::SweepLoop() {
  for (;;) {
    {
      absl::MutexLock lock(&mu_);
      auto stop = [this]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) { return stopping_; };
      mu_.AwaitWithTimeout(absl::Condition(&stop), options_.sweep_interval);
      if (stopping_) return;
    }
    ExpireIdle(absl::Now());
  }
}

std::string RandomSessionId() {
  // The id is the only thing that protects a session, so it must not be
  // predictable from earlier ids: never a PRNG whose state can be
  // reconstructed from its output (std::mt19937_64 was, from ~150 ids).
  unsigned char bytes[16];
  if (RAND_bytes(bytes, sizeof(bytes)) != 1) {
    // Only fails when the OS entropy source does; never fall back to
    // anything weaker.
    spdlog::critical("event=csprng_failure what=RAND_bytes");
    std::abort();
  }
  return absl::StrCat("s-", absl::BytesToHexString(absl::string_view(
                                reinterpret_cast<const char*>(bytes), sizeof(bytes))));
}

std::string SessionManager::NewSessionId() {
  std::string id;
  do {
    id = RandomSessionId();
  } while (sessions_.contains(id) || creating_ids_.contains(id));
  return id;
}

absl::StatusOr<SessionSnapshot> SessionManager::CreateSession(const SessionSpec& spec) {
  absl::StatusOr<std::shared_ptr<const FloorplanEntry>> entry = registry_->Get(spec.floorplan_id);
  if (!entry.ok()) return entry.status();
  // A resume onto a newer version: the token's pose is a world pose, so it
  // carries over exactly when the world frame did.
  bool onto_new_version = false;
  if (!spec.floorplan_version.empty() && spec.floorplan_version != (*entry)->version) {
    const bool same_frame =
        spec.resume.has_value() && spec.resume->follow_frame.has_value() &&
        core::SameWorldFrame(*spec.resume->follow_frame, (*entry)->floorplan->world_frame());
    if (!same_frame) {
      const bool resuming = spec.resume.has_value();
      return absl::NotFoundError(absl::StrCat(
          "floorplan '", spec.floorplan_id, "' version ", spec.floorplan_version,
          " is not loaded (current is ", (*entry)->version, ")",
          resuming && spec.resume->follow_frame.has_value()
              ? "; the current version has another world frame (resolution or origin), so the "
                "token's pose does not carry over: create a fresh session"
              : ""));
    }
    onto_new_version = true;
  }
  std::string id;
  {
    absl::MutexLock lock(&mu_);
    if (static_cast<int>(sessions_.size()) + creating_ >= options_.max_sessions) {
      return absl::ResourceExhaustedError(
          absl::StrCat("session cap reached (sessions.max_sessions = ", options_.max_sessions,
                       "); close a session or wait for idle ones to expire"));
    }
    if (options_.max_sessions_per_principal > 0 &&
        SessionsOf(spec.owner) >= options_.max_sessions_per_principal) {
      return absl::ResourceExhaustedError(absl::StrCat(
          "this principal holds ", options_.max_sessions_per_principal,
          " sessions (sessions.max_sessions_per_principal); close one or wait for idle ones to "
          "expire"));
    }
    if (!spec.session_id.empty()) {
      if (sessions_.contains(spec.session_id) || creating_ids_.contains(spec.session_id)) {
        return absl::AlreadyExistsError(absl::StrCat(
            "session '", spec.session_id.substr(0, 80),
            "' exists on this server: reopen its Localize stream (to resume it) or choose "
            "another id"));
      }
      id = spec.session_id;
    } else {
      id = NewSessionId();
    }
    ++creating_;
    ++creating_by_owner_[spec.owner];
    creating_ids_.insert(id);
  }
  // Building the filter allocates the belief; do it outside the manager lock.
  absl::StatusOr<std::unique_ptr<Session>> session =
      Session::Create(id, spec, *entry, encoder_, compute_, options_.frame_limits);
  std::shared_ptr<Session> shared;
  {
    absl::MutexLock lock(&mu_);
    --creating_;
    if (--creating_by_owner_[spec.owner] == 0) creating_by_owner_.erase(spec.owner);
    creating_ids_.erase(id);
    if (!session.ok()) return session.status();
    shared = std::move(*session);
    sessions_[id] = shared;
    if (metrics_ != nullptr) {
      metrics_->SessionCreated();
      if (spec.resume.has_value()) metrics_->SessionResumed(onto_new_version);
      metrics_->SetActiveSessions(static_cast<int>(sessions_.size()));
    }
  }
  spdlog::info(
      "event=session_created session={} floorplan={} version={} kind={} resumed={} "
      "from_version={}",
      id, spec.floorplan_id, (*entry)->version.substr(0, 12), ObservationKindName(spec.kind),
      spec.resume.has_value(), onto_new_version ? spec.floorplan_version.substr(0, 12) : "-");
  return shared->Snapshot();
}

int SessionManager::SessionsOf(const std::string& owner) {
  // Linear in the sessions (at most max_sessions), on CreateSession only.
  int n = 0;
  for (const auto& [id, session] : sessions_) n += session->owner() == owner;
  auto it = creating_by_owner_.find(owner);
  return n + (it == creating_by_owner_.end() ? 0 : it->second);
}

absl::StatusOr<std::shared_ptr<Session>> SessionManager::Find(const std::string& session_id) {
  absl::MutexLock lock(&mu_);
  auto it = sessions_.find(session_id);
  if (it == sessions_.end()) {
    return absl::NotFoundError(absl::StrCat("session '", session_id.substr(0, 80), "' not found"));
  }
  return it->second;
}

absl::StatusOr<FrameResult> SessionManager::ProcessFrame(const std::string& session_id,
                                                         const FrameInput& frame) {
  absl::StatusOr<std::shared_ptr<Session>> s = Find(session_id);
  if (!s.ok()) return s.status();
  return (*s)->ProcessFrame(frame);
}

absl::StatusOr<SessionSnapshot> SessionManager::GetSession(const std::string& session_id) {
  absl::StatusOr<std::shared_ptr<Session>> s = Find(session_id);
  if (!s.ok()) return s.status();
  return (*s)->Snapshot();
}

absl::StatusOr<SessionSnapshot> SessionManager::CloseSession(const std::string& session_id) {
  std::shared_ptr<Session> session;
  {
    absl::MutexLock lock(&mu_);
    auto it = sessions_.find(session_id);
    if (it == sessions_.end()) {
      return absl::NotFoundError(
          absl::StrCat("session '", session_id.substr(0, 80), "' not found"));
    }
    session = std::move(it->second);
    sessions_.erase(it);
    if (metrics_ != nullptr) {
      metrics_->SessionClosed("client");
      metrics_->SetActiveSessions(static_cast<int>(sessions_.size()));
    }
  }
  spdlog::info("event=session_closed session={} reason=client", session_id);
  // A frame still running holds its own reference; it finishes normally (and
  // the session's memory goes when it does).
  SessionSnapshot snapshot = session->Snapshot();
  session.reset();
  ReleaseFreedMemory();
  return snapshot;
}

absl::StatusOr<PosteriorImage> SessionManager::RenderPosterior(const std::string& session_id,
                                                               int max_side_px) {
  absl::StatusOr<std::shared_ptr<Session>> s = Find(session_id);
  if (!s.ok()) return s.status();
  return (*s)->RenderPosterior(max_side_px);
}

absl::Status SessionManager::CheckOwner(const std::string& session_id,
                                        const std::string& principal) {
  absl::StatusOr<std::shared_ptr<Session>> s = Find(session_id);
  if (!s.ok()) return s.status();
  if ((*s)->owner() != principal) {
    // Worded as Find's: another principal cannot tell a session exists.
    return absl::NotFoundError(absl::StrCat("session '", session_id.substr(0, 80), "' not found"));
  }
  return absl::OkStatus();
}

int SessionManager::CountSessionsUsing(const std::string& floorplan_id) {
  absl::MutexLock lock(&mu_);
  int n = 0;
  for (const auto& [id, s] : sessions_) n += s->floorplan_id() == floorplan_id ? 1 : 0;
  return n;
}

int SessionManager::CloseSessionsUsing(const std::string& floorplan_id) {
  std::vector<std::shared_ptr<Session>> closed;  // destroyed outside the lock
  absl::ReleasableMutexLock lock(&mu_);
  int n = 0;
  for (auto it = sessions_.begin(); it != sessions_.end();) {
    if (it->second->floorplan_id() == floorplan_id) {
      spdlog::info("event=session_closed session={} reason=floorplan_deleted", it->first);
      closed.push_back(std::move(it->second));
      sessions_.erase(it++);
      ++n;
      if (metrics_ != nullptr) metrics_->SessionClosed("floorplan_deleted");
    } else {
      ++it;
    }
  }
  if (metrics_ != nullptr) metrics_->SetActiveSessions(static_cast<int>(sessions_.size()));
  lock.Release();
  closed.clear();
  if (n > 0) ReleaseFreedMemory();
  return n;
}

int SessionManager::num_sessions() {
  absl::MutexLock lock(&mu_);
  return static_cast<int>(sessions_.size());
}

int SessionManager::ExpireIdle(absl::Time now) {
  std::vector<std::shared_ptr<Session>> candidates;
  {
    absl::MutexLock lock(&mu_);
    for (const auto& [id, s] : sessions_) candidates.push_back(s);
  }
  // last_active() takes each session's lock: never under the manager lock.
  std::vector<std::string> expired;
  for (const auto& s : candidates) {
    if (now - s->last_active() > options_.idle_timeout) expired.push_back(s->id());
  }
  if (expired.empty()) return 0;
  int n = 0;
  {
    absl::MutexLock lock(&mu_);
    for (const std::string& id : expired) {
      if (sessions_.erase(id) > 0) {
        ++n;
        spdlog::info("event=session_closed session={} reason=idle", id);
        if (metrics_ != nullptr) metrics_->SessionClosed("idle");
      }
    }
    if (metrics_ != nullptr) metrics_->SetActiveSessions(static_cast<int>(sessions_.size()));
  }
  candidates.clear();  // the last references of the expired sessions
  if (n > 0) ReleaseFreedMemory();
  return n;
}

}  // namespace floc::server
