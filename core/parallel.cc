#include "core/parallel.h"

#include <algorithm>
#include <atomic>
#include <latch>

namespace floc::core {

namespace {
int ResolveThreads(int n) {
  return n > 0 ? n : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
}
}  // namespace

ThreadPool::ThreadPool(int num_threads, int queue_capacity)
    : num_threads_(ResolveThreads(num_threads)),
      capacity_(queue_capacity < 0 ? kUnbounded : queue_capacity) {
  workers_.reserve(num_threads_);
  for (int i = 0; i < num_threads_; ++i) workers_.emplace_back([this] { WorkerLoop(); });
}

ThreadPool::~ThreadPool() { Shutdown(); }

void ThreadPool::Schedule(std::function<void()> task) {
  {
    absl::MutexLock lock(&mu_);
    if (!stopping_) {
      tasks_.push_back(std::move(task));
      return;
    }
  }
  task();  // shut down: run here, so whoever waits on it is not stranded
}

bool ThreadPool::TrySchedule(std::function<void()> task) {
  absl::MutexLock lock(&mu_);
  if (stopping_) return false;
  if (capacity_ != kUnbounded) {
    // A free worker takes the task at once, so only tasks beyond the idle
    // workers count against the capacity.
    const int idle = num_threads_ - running_ - static_cast<int>(tasks_.size());
    if (idle <= 0 && static_cast<int>(tasks_.size()) >= capacity_) return false;
  }
  tasks_.push_back(std::move(task));
  return true;
}

void ThreadPool::Shutdown() {
  {
    absl::MutexLock lock(&mu_);
    stopping_ = true;
  }
  absl::MutexLock join(&join_mu_);
  for (std::thread& t : workers_) {
    if (t.joinable()) t.join();
  }
  workers_.clear();
}

bool ThreadPool::HasWorkOrStopping() const { return stopping_ || !tasks_.empty(); }

int ThreadPool::queued() const {
  absl::MutexLock lock(&mu_);
  return static_cast<int>(tasks_.size());
}

int ThreadPool::running() const {
  absl::MutexLock lock(&mu_);
  return running_;
}

void ThreadPool::WorkerLoop() {
  for (;;) {
    std::function<void()> task;
    {
      absl::MutexLock lock(&mu_);
      mu_.Await(absl::Condition(this, &ThreadPool::HasWorkOrStopping));
      if (tasks_.empty()) return;  // stopping and drained
      task = std::move(tasks_.front());
      tasks_.pop_front();
      ++running_;
    }
    task();
    absl::MutexLock lock(&mu_);
    --running_;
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
