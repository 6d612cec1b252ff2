#include "server/auth.h"

#include <openssl/sha.h>

#include <vector>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/strings/string_view.h"
#include "core/file_util.h"

namespace floc::server {
namespace {

constexpr char kAuthorization[] = "authorization";
constexpr absl::string_view kBearer = "Bearer ";

const char* RoleName(Role r) {
  switch (r) {
    case Role::kRead:
      return "read";
    case Role::kLocalize:
      return "localize";
    case Role::kAdmin:
      return "admin";
  }
  return "?";
}

bool ParseRole(absl::string_view name, uint8_t* bits) {
  if (name == "admin") {
    *bits |= static_cast<uint8_t>(Role::kAdmin) | static_cast<uint8_t>(Role::kLocalize) |
             static_cast<uint8_t>(Role::kRead);
  } else if (name == "localize") {
    *bits |= static_cast<uint8_t>(Role::kLocalize) | static_cast<uint8_t>(Role::kRead);
  } else if (name == "read") {
    *bits |= static_cast<uint8_t>(Role::kRead);
  } else {
    return false;
  }
  return true;
}

bool IsHexDigest(absl::string_view s) {
  if (s.size() != 64) return false;
  for (char c : s) {
    if (!absl::ascii_isxdigit(static_cast<unsigned char>(c))) return false;
  }
  return true;
}

}  // namespace

std::string TokenHash(const std::string& token) {
  unsigned char digest[SHA256_DIGEST_LENGTH];
  SHA256(reinterpret_cast<const unsigned char*>(token.data()), token.size(), digest);
  static const char kHex[] = "0123456789abcdef";
  std::string out(2 * SHA256_DIGEST_LENGTH, '0');
  for (int i = 0; i < SHA256_DIGEST_LENGTH; ++i) {
    out[2 * i] = kHex[digest[i] >> 4];
    out[2 * i + 1] = kHex[digest[i] & 15];
  }
  return out;
}

absl::StatusOr<std::unique_ptr<TokenAuthenticator>> TokenAuthenticator::Load(
    const std::string& path) {
  absl::StatusOr<std::string> text = core::ReadFile(path, 16 << 20);
  if (!text.ok()) {
    return absl::Status(text.status().code(),
                        absl::StrCat("auth.token_file: ", text.status().message()));
  }
  return Parse(*text, path);
}

absl::StatusOr<std::unique_ptr<TokenAuthenticator>> TokenAuthenticator::Parse(
    const std::string& text, const std::string& origin) {
  auto auth = std::unique_ptr<TokenAuthenticator>(new TokenAuthenticator());
  int line_no = 0;
  for (absl::string_view line : absl::StrSplit(text, '\n')) {
    ++line_no;
    line = absl::StripAsciiWhitespace(line);
    if (line.empty() || line.front() == '#') continue;
    const std::vector<absl::string_view> f = absl::StrSplit(line, ' ', absl::SkipWhitespace());
    const std::string where = absl::StrCat(origin, ":", line_no, ": ");
    if (f.size() != 3) {
      return absl::InvalidArgumentError(
          absl::StrCat(where, "expected '<sha256 hex> <principal> <role>[,<role>...]'"));
    }
    if (!IsHexDigest(f[0])) {
      return absl::InvalidArgumentError(
          absl::StrCat(where,
                       "the first field must be the token's SHA-256 in 64 hex digits "
                       "(printf %s \"$TOKEN\" | sha256sum), not the token"));
    }
    Principal p;
    p.name = std::string(f[1]);
    for (absl::string_view role : absl::StrSplit(f[2], ',')) {
      if (!ParseRole(role, &p.roles)) {
        return absl::InvalidArgumentError(
            absl::StrCat(where, "unknown role '", role, "' (admin, localize or read)"));
      }
    }
    if (!auth->by_hash_.emplace(absl::AsciiStrToLower(f[0]), std::move(p)).second) {
      return absl::InvalidArgumentError(absl::StrCat(where, "the same token hash appears twice"));
    }
  }
  return auth;
}

const Principal* TokenAuthenticator::Find(
    const std::multimap<grpc::string_ref, grpc::string_ref>& metadata, const char* method,
    grpc::Status* why) const {
  auto it = metadata.find(kAuthorization);
  if (it == metadata.end()) {
    *why = grpc::Status(grpc::StatusCode::UNAUTHENTICATED,
                        absl::StrCat(method, " needs an 'authorization: Bearer <token>' header"));
    return nullptr;
  }
  const absl::string_view value(it->second.data(), it->second.size());
  if (!absl::StartsWith(value, kBearer)) {
    *why = grpc::Status(grpc::StatusCode::UNAUTHENTICATED,
                        "the authorization header must be 'Bearer <token>'");
    return nullptr;
  }
  auto found = by_hash_.find(TokenHash(std::string(value.substr(kBearer.size()))));
  if (found == by_hash_.end()) {
    *why = grpc::Status(grpc::StatusCode::UNAUTHENTICATED, "unknown or revoked token");
    return nullptr;
  }
  return &found->second;
}

std::string TokenAuthenticator::PrincipalName(
    const std::multimap<grpc::string_ref, grpc::string_ref>& metadata) const {
  grpc::Status ignored;
  const Principal* p = Find(metadata, "", &ignored);
  return p == nullptr ? "" : p->name;
}

grpc::Status TokenAuthenticator::Authorize(
    const std::multimap<grpc::string_ref, grpc::string_ref>& metadata, Role needed,
    const char* method, Principal* out) const {
  grpc::Status why;
  const Principal* p = Find(metadata, method, &why);
  if (p == nullptr) return why;
  if (!p->Has(needed)) {
    return grpc::Status(grpc::StatusCode::PERMISSION_DENIED,
                        absl::StrCat("principal '", p->name, "' lacks the role '", RoleName(needed),
                                     "' that ", method, " needs"));
  }
  *out = *p;
  return grpc::Status::OK;
}

// ---------------------------------------------------------------- TokenStore

TokenStore::TokenStore(std::string path, std::unique_ptr<TokenAuthenticator> tokens)
    : path_(std::move(path)), current_(std::move(tokens)) {}

absl::StatusOr<std::unique_ptr<TokenStore>> TokenStore::Open(const std::string& path) {
  absl::StatusOr<std::unique_ptr<TokenAuthenticator>> tokens = TokenAuthenticator::Load(path);
  if (!tokens.ok()) return tokens.status();
  return std::unique_ptr<TokenStore>(new TokenStore(path, std::move(*tokens)));
}

absl::Status TokenStore::Reload() {
  // Parse outside the lock: calls keep being authorized meanwhile.
  absl::StatusOr<std::unique_ptr<TokenAuthenticator>> tokens = TokenAuthenticator::Load(path_);
  if (!tokens.ok()) return tokens.status();
  absl::MutexLock lock(&mu_);
  current_ = std::move(*tokens);
  ++generation_;
  return absl::OkStatus();
}

std::shared_ptr<const TokenAuthenticator> TokenStore::Current() const {
  absl::MutexLock lock(&mu_);
  return current_;
}

grpc::Status TokenStore::Authorize(
    const std::multimap<grpc::string_ref, grpc::string_ref>& metadata, Role needed,
    const char* method, Principal* out) const {
  return Current()->Authorize(metadata, needed, method, out);
}

std::string TokenStore::PrincipalName(
    const std::multimap<grpc::string_ref, grpc::string_ref>& metadata) const {
  return Current()->PrincipalName(metadata);
}

uint64_t TokenStore::generation() const {
  absl::MutexLock lock(&mu_);
  return generation_;
}

size_t TokenStore::size() const { return Current()->size(); }

}  // namespace floc::server
