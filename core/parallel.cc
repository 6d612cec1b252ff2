#include "core/parallel.h"

#include <algorithm>
#include <atomic>
#include <latch>

namespace floc::core {

ThreadPool::ThreadPool(int num_threads) {
  if (num_threads <= 0) num_threads = std::max(1u, std::thread::hardware_concurrency());
  workers_.reserve(num_threads);
  for (int i = 0; i < num_threads; ++i) workers_.emplace_back([this] { WorkerLoop(); });
}

ThreadPool::~ThreadPool() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stopping_ = true;
  }
  cv_.notify_all();
  for (auto& t : workers_) t.join();
}

void ThreadPool::Schedule(std::function<void()> task) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    tasks_.push_back(std::move(task));
  }
  cv_.notify_one();
}

void ThreadPool::WorkerLoop() {
  for (;;) {
    std::function<void()> task;
    {
      std::unique_lock<std::mutex> lock(mu_);
      cv_.wait(lock, [this] { return stopping_ || !tasks_.empty(); });
      if (tasks_.empty()) return;  // stopping and drained
      task = std::move(tasks_.front());
      tasks_.pop_front();
    }
    task();
  }
}

void ParallelFor(ThreadPool* pool, int64_t n, int64_t min_chunk,
                 const std::function<void(int64_t, int64_t)>& fn) {
  if (n <= 0) return;
  min_chunk = std::max<int64_t>(1, min_chunk);
  const int64_t workers = pool == nullptr ? 1 : pool->num_threads() + 1;
  const int64_t chunks = std::clamp<int64_t>(n / min_chunk, 1, workers);
  if (chunks == 1) {
    fn(0, n);
    return;
  }
  // Chunks are claimed dynamically so that a slow worker does not hold the
  // others up; the caller claims too, so progress never depends on the pool.
  std::atomic<int64_t> next{0};
  const int64_t chunk_size = (n + chunks - 1) / chunks;
  auto run = [&] {
    for (;;) {
      const int64_t c = next.fetch_add(1);
      if (c >= chunks) return;
      const int64_t b = c * chunk_size;
      const int64_t e = std::min(n, b + chunk_size);
      if (b < e) fn(b, e);
    }
  };
  std::latch done(chunks - 1);
  for (int64_t i = 0; i < chunks - 1; ++i) {
    pool->Schedule([&] {
      run();
      done.count_down();
    });
  }
  run();
  done.wait();
}

}  // namespace floc::core
