// Bearer-token authentication and role-based authorization for every floc
// RPC, checked in one place (server/services.cc) before a handler runs.
//
// Clients send "authorization: Bearer <token>" metadata. The token file maps
// the SHA-256 of each token (hex, so the file holds no secret) to a principal
// and its roles; one line per token:
//   # comment
//   <64 hex digits> <principal> <role>[,<role>...]
// Roles: admin (floorplan upload/delete, and everything below), localize
// (sessions and Localize, and read), read (list/get floorplans). Health is
// exempt (a separate service). A session belongs to the principal that
// created it; other principals get NOT_FOUND for it, as for an unknown id.
// Make a line with: printf %s "$TOKEN" | sha256sum
//
// The token file is re-read without a restart (TokenStore::Reload: SIGHUP
// in flocd): new calls see the new tokens at once, and an open Localize
// stream is re-authorized on its next frame, so a revoked token loses its
// streams too. A file that fails to load leaves the previous tokens in force.
//
// Thread-safety: a loaded TokenAuthenticator is immutable (thread-safe);
// TokenStore is thread-safe.
#ifndef FLOC_SERVER_AUTH_H_
#define FLOC_SERVER_AUTH_H_

#include <grpcpp/grpcpp.h>

#include <cstdint>
#include <map>
#include <memory>
#include <string>

#include "absl/container/flat_hash_map.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"

namespace floc::server {

enum class Role : uint8_t { kRead = 1, kLocalize = 2, kAdmin = 4 };

struct Principal {
  std::string name;
  uint8_t roles = 0;  // Role bits, implications applied (admin > localize > read)
  bool Has(Role r) const { return (roles & static_cast<uint8_t>(r)) != 0; }
};

class TokenAuthenticator {
 public:
  // InvalidArgument naming the line for a malformed entry, a duplicate hash
  // or an unknown role; NotFound for a missing file.
  static absl::StatusOr<std::unique_ptr<TokenAuthenticator>> Load(const std::string& path);
  static absl::StatusOr<std::unique_ptr<TokenAuthenticator>> Parse(const std::string& text,
                                                                   const std::string& origin);

  // The caller's principal if its token is known and has 'needed':
  // UNAUTHENTICATED without a bearer token or with an unknown one,
  // PERMISSION_DENIED naming the role 'method' needs.
  grpc::Status Authorize(const std::multimap<grpc::string_ref, grpc::string_ref>& metadata,
                         Role needed, const char* method, Principal* out) const;

  // The principal of a token that Authorize() accepted ("" otherwise).
  std::string PrincipalName(
      const std::multimap<grpc::string_ref, grpc::string_ref>& metadata) const;

  size_t size() const { return by_hash_.size(); }

 private:
  // The principal of the metadata's bearer token, or null with '*why' set to
  // the UNAUTHENTICATED status.
  const Principal* Find(const std::multimap<grpc::string_ref, grpc::string_ref>& metadata,
                        const char* method, grpc::Status* why) const;

  absl::flat_hash_map<std::string, Principal> by_hash_;  // lower-case hex SHA-256
};

// The token file's current contents, reloadable.
class TokenStore {
 public:
  // Loads 'path' (errors as TokenAuthenticator::Load).
  static absl::StatusOr<std::unique_ptr<TokenStore>> Open(const std::string& path);

  // Re-reads the file. On error the previous tokens stay in force and the
  // error (naming the line) is returned; on success generation() grows.
  absl::Status Reload() ABSL_LOCKS_EXCLUDED(mu_);

  // As TokenAuthenticator's, against the tokens current at the call.
  grpc::Status Authorize(const std::multimap<grpc::string_ref, grpc::string_ref>& metadata,
                         Role needed, const char* method, Principal* out) const
      ABSL_LOCKS_EXCLUDED(mu_);
  std::string PrincipalName(const std::multimap<grpc::string_ref, grpc::string_ref>& metadata) const
      ABSL_LOCKS_EXCLUDED(mu_);

  // Counts successful loads; a caller holding an authorization re-checks it
  // when this changes.
  uint64_t generation() const ABSL_LOCKS_EXCLUDED(mu_);
  size_t size() const ABSL_LOCKS_EXCLUDED(mu_);

 private:
  TokenStore(std::string path, std::unique_ptr<TokenAuthenticator> tokens);
  std::shared_ptr<const TokenAuthenticator> Current() const ABSL_LOCKS_EXCLUDED(mu_);

  const std::string path_;
  mutable absl::Mutex mu_;
  std::shared_ptr<const TokenAuthenticator> current_ ABSL_GUARDED_BY(mu_);
  uint64_t generation_ ABSL_GUARDED_BY(mu_) = 1;
};

// Lower-case hex SHA-256 of 'token'.
std::string TokenHash(const std::string& token);

}  // namespace floc::server

#endif  // FLOC_SERVER_AUTH_H_
