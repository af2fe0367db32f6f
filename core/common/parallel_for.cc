// Fork-join over contiguous chunks (see parallel_for.h).
#include "core/common/parallel_for.h"

#include <algorithm>
#include <system_error>
#include <thread>
#include <vector>

namespace bailando {

int DefaultThreadCount() {
  const unsigned hw = std::thread::hardware_concurrency();
  return static_cast<int>(std::clamp(hw, 1u, 8u));
}

ChunkPlan PlanChunks(int64_t begin, int64_t end, int num_threads, int64_t min_chunk) {
  ChunkPlan plan{begin, end, 0};
  const int64_t n = end - begin;
  if (n <= 0) return plan;
  const int64_t max_chunks = std::max<int64_t>(1, n / std::max<int64_t>(min_chunk, 1));
  plan.chunks = static_cast<int>(std::clamp<int64_t>(num_threads, 1, max_chunks));
  return plan;
}

void RunChunks(const ChunkPlan& plan, const std::function<void(int, int64_t, int64_t)>& fn) {
  if (plan.chunks <= 0) return;
  std::vector<std::thread> threads;
  threads.reserve(plan.chunks - 1);
  for (int c = 1; c < plan.chunks; ++c) {
    try {
      threads.emplace_back(fn, c, plan.bound(c), plan.bound(c + 1));
    } catch (const std::system_error&) {
      fn(c, plan.bound(c), plan.bound(c + 1));  // no thread available (resource limits)
    }
  }
  fn(0, plan.bound(0), plan.bound(1));
  for (auto& t : threads) t.join();
}

void ParallelFor(int64_t begin, int64_t end, int num_threads, int64_t min_chunk,
                 const std::function<void(int64_t, int64_t)>& fn) {
  RunChunks(PlanChunks(begin, end, num_threads, min_chunk),
            [&fn](int, int64_t b, int64_t e) { fn(b, e); });
}

}  // namespace bailando
