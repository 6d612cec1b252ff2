#include "server/stream_registry.h"

#include <vector>

namespace floc::server {

bool StreamRegistry::Add(Stream* stream) {
  absl::MutexLock lock(&mu_);
  if (draining_) return false;
  streams_.insert(stream);
  return true;
}

void StreamRegistry::Remove(Stream* stream) {
  absl::MutexLock lock(&mu_);
  streams_.erase(stream);
}

void StreamRegistry::Drain(const grpc::Status& status) {
  std::vector<Stream*> finish_now;
  {
    absl::MutexLock lock(&mu_);
    draining_ = true;
    for (Stream* s : streams_) {
      if (s->BeginDrain(status)) finish_now.push_back(s);
    }
  }
  for (Stream* s : finish_now) s->FinishDrained();
}

bool StreamRegistry::draining() const {
  absl::MutexLock lock(&mu_);
  return draining_;
}

int StreamRegistry::open() const {
  absl::MutexLock lock(&mu_);
  return static_cast<int>(streams_.size());
}

grpc::Status DrainingStatus() {
  return grpc::Status(
      grpc::StatusCode::UNAVAILABLE,
      "server draining: this flocd is shutting down. Reconnect (another replica or this one "
      "after restart) and resume: CreateSession with resume_token = the last Estimate's "
      "resume_token (or, without one, initial_pose = its pose, sigma_xy_m = its "
      "horizontal_radius_68_m, at least 0.3), then stream the frame after its sequence");
}

}  // namespace floc::server
