#include "core/parallel.h"

#include <gtest/gtest.h>

#include <atomic>
#include <condition_variable>
#include <mutex>
#include <vector>

namespace floc::core {
namespace {

TEST(ParallelTest, CoversEveryIndexExactlyOnce) {
  ThreadPool pool(2);
  for (int64_t n : {0, 1, 7, 1000, 12345}) {
    std::vector<std::atomic<int>> hits(n);
    ParallelFor(&pool, n, 3, [&](int64_t b, int64_t e) {
      for (int64_t i = b; i < e; ++i) hits[i]++;
    });
    for (int64_t i = 0; i < n; ++i) ASSERT_EQ(hits[i].load(), 1) << n << " " << i;
  }
}

TEST(ParallelTest, ConcurrentCallersShareOnePool) {
  ThreadPool pool(2);
  std::atomic<int64_t> total{0};
  std::vector<std::thread> callers;
  for (int t = 0; t < 4; ++t) {
    callers.emplace_back([&] {
      for (int rep = 0; rep < 50; ++rep) {
        ParallelFor(&pool, 100, 10, [&](int64_t b, int64_t e) { total += e - b; });
      }
    });
  }
  for (auto& c : callers) c.join();
  EXPECT_EQ(total.load(), 4 * 50 * 100);
}

TEST(ParallelTest, NullPoolRunsInline) {
  int64_t covered = 0;
  ParallelFor(nullptr, 10, 1, [&](int64_t b, int64_t e) { covered += e - b; });
  EXPECT_EQ(covered, 10);
}

TEST(ThreadPoolTest, RefusesBeyondCapacityAndRunsEverythingAccepted) {
  ThreadPool pool(1, 2);
  std::mutex mu;
  std::condition_variable cv;
  bool release = false, started = false;
  std::atomic<int> ran{0};
  ASSERT_TRUE(pool.TrySchedule([&] {
    std::unique_lock<std::mutex> l(mu);
    started = true;
    cv.notify_all();
    cv.wait(l, [&] { return release; });
    ++ran;
  }));
  {
    std::unique_lock<std::mutex> l(mu);
    cv.wait(l, [&] { return started; });
  }
  EXPECT_EQ(pool.running(), 1);
  EXPECT_TRUE(pool.TrySchedule([&] { ++ran; }));
  EXPECT_TRUE(pool.TrySchedule([&] { ++ran; }));
  EXPECT_FALSE(pool.TrySchedule([&] { ++ran; }));  // queue full
  EXPECT_EQ(pool.queued(), 2);
  {
    std::lock_guard<std::mutex> l(mu);
    release = true;
  }
  cv.notify_all();
  pool.Shutdown();
  pool.Shutdown();  // idempotent
  EXPECT_EQ(ran.load(), 3);
  EXPECT_FALSE(pool.TrySchedule([] {}));  // shut down
  // Data-parallel work still completes (on the caller) after a shutdown.
  std::atomic<int64_t> sum{0};
  ParallelFor(&pool, 1000, 10, [&](int64_t b, int64_t e) {
    for (int64_t i = b; i < e; ++i) sum += i;
  });
  EXPECT_EQ(sum.load(), 999 * 1000 / 2);
}

TEST(ThreadPoolTest, UnboundedPoolAcceptsEverything) {
  ThreadPool pool(1);
  EXPECT_EQ(pool.capacity(), ThreadPool::kUnbounded);
  std::atomic<int> ran{0};
  for (int i = 0; i < 100; ++i) EXPECT_TRUE(pool.TrySchedule([&] { ++ran; }));
  pool.Shutdown();
  EXPECT_EQ(ran.load(), 100);
}

}  // namespace
}  // namespace floc::core
