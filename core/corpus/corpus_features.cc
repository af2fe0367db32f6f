// Running the features step over an existing corpus.
#include "core/corpus/corpus_features.h"

#include <chrono>
#include <mutex>
#include <vector>

#include "core/common/parallel_for.h"
#include "core/common/status_macros.h"

namespace bailando::corpus {

absl::Status ComputeCorpusFeatures(const std::string& corpus_dir, bool recompute, int threads,
                                   const FeatureProgress& progress) {
  ASSIGN_OR_RETURN(CorpusIndex index, ReadCorpusIndex(corpus_dir));
  std::vector<int> todo;
  for (size_t i = 0; i < index.clips.size(); ++i) {
    if (recompute || !index.clips[i].has_features) todo.push_back(static_cast<int>(i));
  }
  std::mutex mutex;
  absl::Status first_error;
  int done = 0;
  const auto job = [&](int k) {
    ClipRecord clip = index.clips[todo[k]];
    const auto start = std::chrono::steady_clock::now();
    absl::Status status = ComputeClipFeatures(ClipDir(corpus_dir, clip), &clip);
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    std::lock_guard<std::mutex> lock(mutex);
    if (!status.ok()) {
      if (first_error.ok()) first_error = status;
      return;
    }
    index.clips[todo[k]] = clip;
    ++done;
    if (progress) progress(clip, seconds, done, static_cast<int>(todo.size()));
  };
  ParallelFor(0, static_cast<int>(todo.size()), threads, 1, [&](int64_t begin, int64_t end) {
    for (int64_t k = begin; k < end; ++k) job(static_cast<int>(k));
  });
  // Clips that succeeded are recorded even when another failed, so a rerun only does the rest.
  index.features_front_end = kFeatureFrontEndName;
  RETURN_IF_ERROR(WriteCorpusIndex(corpus_dir, index));
  return first_error;
}

}  // namespace bailando::corpus
