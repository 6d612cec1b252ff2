// Conversions between absl::Status (used by core and the server's internals)
// and grpc::Status (the wire). The canonical codes have the same numbers.
// Thread-safety: free functions, reentrant.
#ifndef FLOC_SERVER_STATUS_UTIL_H_
#define FLOC_SERVER_STATUS_UTIL_H_

#include <grpcpp/support/status.h>

#include "absl/status/status.h"

namespace floc::server {

grpc::Status ToGrpcStatus(const absl::Status& status);
// Name of a gRPC code, e.g. "INVALID_ARGUMENT" (for logs and metric labels).
const char* GrpcCodeName(grpc::StatusCode code);

}  // namespace floc::server

#endif  // FLOC_SERVER_STATUS_UTIL_H_
