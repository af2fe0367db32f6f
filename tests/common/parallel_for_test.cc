// ParallelFor: every index exactly once, chunk bounds independent of which thread runs them.
#include "core/common/parallel_for.h"

#include <atomic>
#include <mutex>
#include <set>
#include <vector>

#include "gtest/gtest.h"

namespace bailando {
namespace {

TEST(ParallelForTest, VisitsEveryIndexOnce) {
  for (int threads : {1, 2, 3, 8}) {
    std::vector<std::atomic<int>> seen(1000);
    ParallelFor(0, 1000, threads, 7, [&](int64_t begin, int64_t end) {
      for (int64_t i = begin; i < end; ++i) seen[i]++;
    });
    for (int i = 0; i < 1000; ++i) ASSERT_EQ(seen[i].load(), 1) << i << " with " << threads;
  }
}

TEST(ParallelForTest, ChunksAreContiguousAndRespectTheMinimum) {
  const ChunkPlan plan = PlanChunks(10, 110, 8, 30);
  EXPECT_EQ(plan.chunks, 3);  // 100 / 30
  EXPECT_EQ(plan.bound(0), 10);
  EXPECT_EQ(plan.bound(plan.chunks), 110);
  std::mutex mutex;
  std::set<std::pair<int64_t, int64_t>> ranges;
  RunChunks(plan, [&](int chunk, int64_t begin, int64_t end) {
    EXPECT_EQ(begin, plan.bound(chunk));
    EXPECT_EQ(end, plan.bound(chunk + 1));
    std::lock_guard<std::mutex> lock(mutex);
    ranges.insert({begin, end});
  });
  EXPECT_EQ(ranges.size(), 3u);
  EXPECT_EQ(PlanChunks(5, 5, 4, 1).chunks, 0);
  int calls = 0;
  ParallelFor(5, 5, 4, 1, [&](int64_t, int64_t) { ++calls; });
  EXPECT_EQ(calls, 0);
}

}  // namespace
}  // namespace bailando
