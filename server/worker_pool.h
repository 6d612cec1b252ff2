// A fixed pool of request workers in front of a BOUNDED queue: TrySchedule
// refuses work instead of queueing without limit, so that the server answers
// RESOURCE_EXHAUSTED under overload rather than letting latency grow. (core's
// ThreadPool is for data-parallel kernels; this pool runs whole requests.)
// Thread-safety: all methods are thread-safe.
#ifndef FLOC_SERVER_WORKER_POOL_H_
#define FLOC_SERVER_WORKER_POOL_H_

#include <condition_variable>
#include <deque>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace floc::server {

class WorkerPool {
 public:
  // 'num_threads' >= 1 workers; at most 'queue_capacity' tasks wait beyond
  // those running.
  WorkerPool(int num_threads, int queue_capacity);
  ~WorkerPool();  // Shutdown()
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  // Queues 'task' unless the queue is full or the pool is shut down; returns
  // whether it was accepted. A task runs exactly once when accepted.
  bool TrySchedule(std::function<void()> task);
  // Stops accepting work, runs every task already accepted, joins. Idempotent.
  void Shutdown();

  int queued() const;   // waiting tasks
  int running() const;  // tasks being run
  int num_threads() const { return static_cast<int>(threads_.size()); }
  int capacity() const { return capacity_; }

 private:
  void Loop();

  const int capacity_;
  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::deque<std::function<void()>> queue_;  // guarded by mu_
  int running_ = 0;                          // guarded by mu_
  bool stopping_ = false;                    // guarded by mu_
  std::vector<std::thread> threads_;
};

}  // namespace floc::server

#endif  // FLOC_SERVER_WORKER_POOL_H_
