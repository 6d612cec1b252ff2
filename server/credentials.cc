#include "server/credentials.h"

#include <grpcpp/security/server_credentials.h>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "core/file_util.h"

namespace floc::server {

bool IsLoopbackAddress(const std::string& host_port) {
  const size_t colon = host_port.rfind(':');
  std::string host = host_port.substr(0, colon == std::string::npos ? host_port.size() : colon);
  if (host.size() >= 2 && host.front() == '[' && host.back() == ']') {
    host = host.substr(1, host.size() - 2);
  }
  return host == "localhost" || host == "::1" || absl::StartsWith(host, "127.");
}

absl::Status ValidateTransport(const v1::ServerOptions& o) {
  if (o.has_tls()) {
    if (o.tls().cert_file().empty() || o.tls().key_file().empty()) {
      return absl::InvalidArgumentError(
          "tls: both tls.cert_file and tls.key_file are required (tls.client_ca_file adds mTLS)");
    }
    return absl::OkStatus();
  }
  if (!IsLoopbackAddress(o.listen_address()) && !o.allow_plaintext()) {
    return absl::InvalidArgumentError(absl::StrCat(
        "listen_address: ", o.listen_address(),
        " is not loopback, so it needs tls { cert_file key_file } or, behind a TLS-terminating "
        "proxy, allow_plaintext: true"));
  }
  return absl::OkStatus();
}

absl::StatusOr<std::shared_ptr<grpc::ServerCredentials>> ServerCredentialsFor(
    const v1::ServerOptions& o) {
  if (absl::Status s = ValidateTransport(o); !s.ok()) return s;
  if (!o.has_tls()) return grpc::InsecureServerCredentials();
  absl::StatusOr<std::string> cert = core::ReadPemFile(o.tls().cert_file(), "tls.cert_file");
  if (!cert.ok()) return cert.status();
  absl::StatusOr<std::string> key = core::ReadPemFile(o.tls().key_file(), "tls.key_file");
  if (!key.ok()) return key.status();
  const bool mutual = !o.tls().client_ca_file().empty();
  grpc::SslServerCredentialsOptions ssl(
      mutual ? GRPC_SSL_REQUEST_AND_REQUIRE_CLIENT_CERTIFICATE_AND_VERIFY
             : GRPC_SSL_DONT_REQUEST_CLIENT_CERTIFICATE);
  if (mutual) {
    absl::StatusOr<std::string> ca =
        core::ReadPemFile(o.tls().client_ca_file(), "tls.client_ca_file");
    if (!ca.ok()) return ca.status();
    ssl.pem_root_certs = *ca;
  }
  ssl.pem_key_cert_pairs.push_back({*key, *cert});
  return grpc::SslServerCredentials(ssl);
}

}  // namespace floc::server
