// One thread pool for the whole codebase, and a blocking ParallelFor over
// index ranges.
//
// The numeric kernels take an optional ThreadPool*; with nullptr they run on
// the calling thread. ParallelFor may be called from several threads at once
// (each call waits for its own chunks only), but NOT from inside a task of the
// same pool (that could deadlock when every worker waits).
// flocd runs whole requests on pools built with a queue capacity: TrySchedule
// refuses work beyond it instead of queueing without limit, so that the
// server answers RESOURCE_EXHAUSTED under overload rather than letting
// latency grow.
// Thread-safety: all methods are thread-safe.
#ifndef FLOC_CORE_PARALLEL_H_
#define FLOC_CORE_PARALLEL_H_

#include <cstdint>
#include <deque>
#include <functional>
#include <thread>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"

namespace floc::core {

class ThreadPool {
 public:
  static constexpr int kUnbounded = -1;
  // 'num_threads' workers (0 = std::thread::hardware_concurrency()). With
  // 'queue_capacity' >= 0, TrySchedule accepts a task only while a worker is
  // idle or fewer than that many tasks wait.
  explicit ThreadPool(int num_threads = 0, int queue_capacity = kUnbounded);
  ~ThreadPool();  // Shutdown()
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  int num_threads() const { return num_threads_; }
  int capacity() const { return capacity_; }  // kUnbounded or >= 0

  // Queues 'task' whatever the capacity (data-parallel chunks, whose caller
  // blocks on them). After Shutdown the task runs on the calling thread, so a
  // caller waiting on it never hangs.
  void Schedule(std::function<void()> task);
  // Queues 'task' unless the capacity is reached or the pool is shut down;
  // returns whether it was accepted. An accepted task runs exactly once.
  bool TrySchedule(std::function<void()> task);
  // Stops accepting work, runs every task already accepted, joins the
  // workers. Idempotent.
  void Shutdown();

  int queued() const;   // tasks waiting
  int running() const;  // tasks being run

 private:
  void WorkerLoop();
  bool HasWorkOrStopping() const ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);

  const int num_threads_;
  const int capacity_;
  mutable absl::Mutex mu_;
  std::deque<std::function<void()>> tasks_ ABSL_GUARDED_BY(mu_);
  int running_ ABSL_GUARDED_BY(mu_) = 0;
  bool stopping_ ABSL_GUARDED_BY(mu_) = false;
  std::vector<std::thread> workers_;  // joined by the first Shutdown (under join_mu_)
  absl::Mutex join_mu_;
};

// Calls fn(begin, end) over [0, n) split into contiguous chunks of at least
// 'min_chunk' items; the calling thread takes part. Blocks until all are done.
void ParallelFor(ThreadPool* pool, int64_t n, int64_t min_chunk,
                 const std::function<void(int64_t, int64_t)>& fn);

}  // namespace floc::core

#endif  // FLOC_CORE_PARALLEL_H_
