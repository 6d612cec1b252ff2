#include "core/scratch_pool.h"

#include <thread>
#include <vector>

#include "gtest/gtest.h"

namespace floc::core {
namespace {

TEST(ScratchPoolTest, AReturnedBufferIsLentAgainWithItsMemory) {
  ScratchPool pool;
  const float* first = nullptr;
  {
    ScratchPool::Lease a = pool.Borrow();
    a.buffer().resize(1000);
    first = a.buffer().data();
    EXPECT_EQ(pool.idle_buffers(), 0u);
  }
  EXPECT_EQ(pool.idle_buffers(), 1u);
  EXPECT_GE(pool.idle_floats(), 1000u);
  ScratchPool::Lease b = pool.Borrow();
  EXPECT_EQ(b.buffer().data(), first);  // the same allocation, no new one
  b.buffer().resize(1000);
  EXPECT_EQ(b.buffer().data(), first);
}

TEST(ScratchPoolTest, ConcurrentBorrowersGetDistinctBuffersAndAllComeBack) {
  ScratchPool pool;
  {
    ScratchPool::Lease a = pool.Borrow();
    ScratchPool::Lease b = pool.Borrow();
    a.buffer().assign(10, 1.0f);
    b.buffer().assign(10, 2.0f);
    EXPECT_NE(a.buffer().data(), b.buffer().data());
    ScratchPool::Lease moved = std::move(a);
    EXPECT_EQ(moved.buffer()[0], 1.0f);
  }
  EXPECT_EQ(pool.idle_buffers(), 2u);  // the moved-from lease returned nothing twice

  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&pool, t] {
      for (int i = 0; i < 200; ++i) {
        ScratchPool::Lease l = pool.Borrow();
        l.buffer().assign(64, static_cast<float>(t));
        for (float v : l.buffer()) ASSERT_EQ(v, static_cast<float>(t));  // nobody else wrote
      }
    });
  }
  for (auto& th : threads) th.join();
  EXPECT_GE(pool.idle_buffers(), 2u);
  EXPECT_LE(pool.idle_buffers(), 6u);  // at most the peak number of concurrent borrowers
}

}  // namespace
}  // namespace floc::core
