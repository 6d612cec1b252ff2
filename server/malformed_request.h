// Requests that do not parse as their method's protobuf get INVALID_ARGUMENT
// with a message, not gRPC's bare UNIMPLEMENTED (unary) or a silent end of
// stream (Localize, which reads raw bytes and parses them itself:
// server/handlers/localize_handler.cc).
//
// For unary methods gRPC's callback server answers a request it cannot
// deserialize with UNIMPLEMENTED and an empty message before any handler
// runs. Every method of floc's services is implemented, so that status on one
// of them can only mean a malformed request: this interceptor rewrites it.
// Thread-safety: the factory is immutable after construction.
#ifndef FLOC_SERVER_MALFORMED_REQUEST_H_
#define FLOC_SERVER_MALFORMED_REQUEST_H_

#include <grpcpp/grpcpp.h>
#include <grpcpp/support/server_interceptor.h>

#include <memory>
#include <string>
#include <vector>

#include "absl/container/flat_hash_set.h"

namespace floc::server {

class MalformedRequestInterceptorFactory
    : public grpc::experimental::ServerInterceptorFactoryInterface {
 public:
  // 'services': full service names ("floc.v1.Localization"); their unary
  // methods are found in the generated descriptor pool.
  explicit MalformedRequestInterceptorFactory(const std::vector<std::string>& services);
  grpc::experimental::Interceptor* CreateServerInterceptor(
      grpc::experimental::ServerRpcInfo* info) override;

 private:
  absl::flat_hash_set<std::string> methods_;  // "/floc.v1.Localization/CreateSession"
};

// The interceptor factories every floc server installs (flocd and the
// handler tests' loopback servers): today the malformed-request rewrite for
// floc.v1.Localization and floc.v1.FloorplanAdmin.
std::vector<std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface>>
FlocInterceptors();

}  // namespace floc::server

#endif  // FLOC_SERVER_MALFORMED_REQUEST_H_
