// A thread-safe free list of float buffers that per-frame work borrows
// instead of allocating: multi-megabyte buffers allocated and freed every
// frame come back from malloc as fresh pages that must be faulted in again.
// With fresh buffers per frame (8 MB), the plane sweep took ~18 ms longer on
// each flocd worker thread's first multi-view frames on the 2-core
// development machine; reusing the volume (2.7 MB) removed that.
//
// Memory: at most one buffer per concurrent borrower stays alive (the pool
// never frees while it lives); each keeps the largest size it was resized to.
//
// Thread-safety: Borrow and a Lease's destruction may run on any thread; a
// Lease itself is used by one thread.
#ifndef FLOC_CORE_SCRATCH_POOL_H_
#define FLOC_CORE_SCRATCH_POOL_H_

#include <cstddef>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"

namespace floc::core {

class ScratchPool {
 public:
  // A borrowed buffer, returned to the pool when the lease is destroyed. Its
  // contents are whatever the last borrower left: callers overwrite them.
  class Lease {
   public:
    Lease(Lease&& other) noexcept : pool_(other.pool_), buffer_(std::move(other.buffer_)) {
      other.pool_ = nullptr;
    }
    Lease(const Lease&) = delete;
    Lease& operator=(const Lease&) = delete;
    Lease& operator=(Lease&&) = delete;
    ~Lease() {
      if (pool_ != nullptr) pool_->Return(std::move(buffer_));
    }
    std::vector<float>& buffer() { return buffer_; }

   private:
    friend class ScratchPool;
    Lease(ScratchPool* pool, std::vector<float> buffer) : pool_(pool), buffer_(std::move(buffer)) {}
    ScratchPool* pool_;
    std::vector<float> buffer_;
  };

  ScratchPool() = default;
  ScratchPool(const ScratchPool&) = delete;
  ScratchPool& operator=(const ScratchPool&) = delete;

  // Every Lease must be destroyed before the pool.
  Lease Borrow() {
    absl::MutexLock lock(&mu_);
    if (free_.empty()) return Lease(this, {});
    std::vector<float> b = std::move(free_.back());
    free_.pop_back();
    return Lease(this, std::move(b));
  }

  // Buffers waiting to be borrowed, and the floats they hold in all.
  size_t idle_buffers() const {
    absl::MutexLock lock(&mu_);
    return free_.size();
  }
  size_t idle_floats() const {
    absl::MutexLock lock(&mu_);
    size_t n = 0;
    for (const auto& b : free_) n += b.capacity();
    return n;
  }

 private:
  void Return(std::vector<float> b) {
    absl::MutexLock lock(&mu_);
    free_.push_back(std::move(b));
  }

  mutable absl::Mutex mu_;
  std::vector<std::vector<float>> free_ ABSL_GUARDED_BY(mu_);
};

}  // namespace floc::core

#endif  // FLOC_CORE_SCRATCH_POOL_H_
