// Starts a gRPC server with one service on 127.0.0.1:0 (an ephemeral port)
// for handler tests, with flocd's interceptors, and returns it with a channel
// to it.
// Thread-safety: the returned server and channel are gRPC's (thread-safe).
#ifndef FLOC_SERVER_TESTING_LOOPBACK_SERVER_H_
#define FLOC_SERVER_TESTING_LOOPBACK_SERVER_H_

#include <grpcpp/grpcpp.h>

#include <memory>
#include <string>

#include "server/malformed_request.h"

namespace floc::server {

struct LoopbackServer {
  std::unique_ptr<grpc::Server> server;  // null if it failed to start
  std::shared_ptr<grpc::Channel> channel;
};

inline LoopbackServer StartLoopbackServer(grpc::Service* service) {
  grpc::ServerBuilder builder;
  int port = 0;
  builder.AddListeningPort("127.0.0.1:0", grpc::InsecureServerCredentials(), &port);
  builder.experimental().SetInterceptorCreators(FlocInterceptors());  // as flocd
  builder.RegisterService(service);
  LoopbackServer out;
  out.server = builder.BuildAndStart();
  if (out.server == nullptr || port == 0) {
    out.server.reset();
    return out;
  }
  out.channel =
      grpc::CreateChannel("127.0.0.1:" + std::to_string(port), grpc::InsecureChannelCredentials());
  return out;
}

}  // namespace floc::server

#endif  // FLOC_SERVER_TESTING_LOOPBACK_SERVER_H_
