// StreamRegistry: the open Localize streams, so that a shutting-down server
// can tell each of them to go (drain) instead of cutting them off.
//
// Drain protocol: Drain(status) makes Add() refuse and calls BeginDrain() on
// every open stream with the registry's lock held; a stream whose Finish can
// be decided at once returns true and gets FinishDrained() after the lock is
// released (gRPC may run reactions inline, so no gRPC call happens under the
// lock). A stream with a frame in work finishes with 'status' once that
// frame is answered. A stream's OnDone removes it (Remove) before it is
// deleted; since a drained stream cannot finish before FinishDrained(),
// every pointer Drain() collects stays valid until it is used.
//
// Thread-safety: all methods are thread-safe. Lock order: the registry's
// lock before a stream's own.
#ifndef FLOC_SERVER_STREAM_REGISTRY_H_
#define FLOC_SERVER_STREAM_REGISTRY_H_

#include <grpcpp/grpcpp.h>

#include "absl/container/flat_hash_set.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"

namespace floc::server {

class StreamRegistry {
 public:
  class Stream {
   public:
    virtual ~Stream() = default;
    // Called with the registry's lock held: must not call into the registry
    // or gRPC. Returns true when the caller must call FinishDrained().
    virtual bool BeginDrain(const grpc::Status& status) = 0;
    virtual void FinishDrained() = 0;
  };

  // Registers an open stream; false (and not registered) while draining.
  bool Add(Stream* stream);
  void Remove(Stream* stream);
  // From now on Add() refuses; every open stream is told to end with
  // 'status' (an UNAVAILABLE saying how to resume). Idempotent.
  void Drain(const grpc::Status& status);
  bool draining() const;
  int open() const;

 private:
  mutable absl::Mutex mu_;
  absl::flat_hash_set<Stream*> streams_ ABSL_GUARDED_BY(mu_);
  bool draining_ ABSL_GUARDED_BY(mu_) = false;
};

// What a draining server answers new sessions and open streams: UNAVAILABLE,
// saying that the replica is shutting down and how a client resumes.
grpc::Status DrainingStatus();

}  // namespace floc::server

#endif  // FLOC_SERVER_STREAM_REGISTRY_H_
