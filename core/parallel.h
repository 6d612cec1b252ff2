// A fixed-size thread pool and a blocking ParallelFor over index ranges.
//
// The numeric kernels take an optional ThreadPool*; with nullptr they run on
// the calling thread. ParallelFor may be called from several threads at once
// (each call waits for its own chunks only), but NOT from inside a task of the
// same pool (that could deadlock when every worker waits).
// Thread-safety: all methods are thread-safe.
#ifndef FLOC_CORE_PARALLEL_H_
#define FLOC_CORE_PARALLEL_H_

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace floc::core {

class ThreadPool {
 public:
  // 'num_threads' workers; 0 means std::thread::hardware_concurrency().
  explicit ThreadPool(int num_threads = 0);
  ~ThreadPool();
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  int num_threads() const { return static_cast<int>(workers_.size()); }
  void Schedule(std::function<void()> task);

 private:
  void WorkerLoop();

  std::mutex mu_;
  std::condition_variable cv_;
  std::deque<std::function<void()>> tasks_;
  bool stopping_ = false;
  std::vector<std::thread> workers_;
};

// Calls fn(begin, end) over [0, n) split into contiguous chunks of at least
// 'min_chunk' items; the calling thread takes part. Blocks until all are done.
void ParallelFor(ThreadPool* pool, int64_t n, int64_t min_chunk,
                 const std::function<void(int64_t, int64_t)>& fn);

}  // namespace floc::core

#endif  // FLOC_CORE_PARALLEL_H_
