// The project's one fork-join helper: an index range cut into contiguous chunks, each run on its
// own std::thread. The feature pipeline's stages are data-parallel over frames, bins or samples
// and the corpus over clips; this is all they need, and it keeps the libraries free of a
// thread-pool dependency. Chunk boundaries depend only on the range and the thread count, so a
// caller that combines per-chunk results in chunk order gets the same bits for any split.
#pragma once

#include <cstdint>
#include <functional>

namespace bailando {

// Threads a stage uses when the caller does not say: hardware concurrency, at most 8.
int DefaultThreadCount();

// [begin, end) cut into `chunks` contiguous, non-empty pieces of near-equal length.
struct ChunkPlan {
  int64_t begin = 0, end = 0;
  int chunks = 0;
  int64_t bound(int c) const { return begin + (end - begin) * c / chunks; }  // start of chunk c
};

// At most num_threads chunks, each at least min_chunk long (fewer for small ranges); 0 chunks for
// an empty range.
ChunkPlan PlanChunks(int64_t begin, int64_t end, int num_threads, int64_t min_chunk);

// Calls fn(c, bound(c), bound(c + 1)) for every chunk, chunk 0 on the calling thread, the others on
// new threads (inline if a thread cannot be created). Returns when all are done. fn must not throw.
void RunChunks(const ChunkPlan& plan, const std::function<void(int, int64_t, int64_t)>& fn);

// RunChunks(PlanChunks(...)) for callers that do not need the chunk index.
void ParallelFor(int64_t begin, int64_t end, int num_threads, int64_t min_chunk,
                 const std::function<void(int64_t, int64_t)>& fn);

}  // namespace bailando
