// The gRPC port's transport security, from ServerOptions: TLS (tls.cert_file
// + tls.key_file), mutual TLS (plus tls.client_ca_file), or plaintext, which
// is allowed on loopback addresses and elsewhere only with allow_plaintext.
// Thread-safety: free functions without shared state.
#ifndef FLOC_SERVER_CREDENTIALS_H_
#define FLOC_SERVER_CREDENTIALS_H_

#include <grpcpp/security/server_credentials.h>

#include <memory>
#include <string>

#include "absl/status/statusor.h"
#include "floc/v1/options.pb.h"

namespace floc::server {

// True for host:port addresses whose host is loopback: 127.0.0.0/8, ::1
// (bracketed or not) or localhost.
bool IsLoopbackAddress(const std::string& host_port);

// InvalidArgument naming the field when the TLS settings are incomplete, or
// when a non-loopback listen_address would be plaintext without
// allow_plaintext. Reads no files.
absl::Status ValidateTransport(const v1::ServerOptions& options);

// Server credentials for the options (ValidateTransport first). Reads the PEM
// files: InvalidArgument naming a file that cannot be read or holds no PEM
// block.
absl::StatusOr<std::shared_ptr<grpc::ServerCredentials>> ServerCredentialsFor(
    const v1::ServerOptions& options);

}  // namespace floc::server

#endif  // FLOC_SERVER_CREDENTIALS_H_
