// ComputeClipFeatures for builds without core/audio (compiled instead of clip_features.cc).
#include "core/corpus/corpus_features.h"

namespace bailando::corpus {

bool FeatureFrontEndLinked() { return false; }

absl::Status ComputeClipFeatures(const std::string& clip_dir, ClipRecord* clip) {
  return absl::FailedPreconditionError(
      "built without the music front end (no bailando_audio target); features for " + clip_dir +
      " cannot be computed: rebuild once core/audio exists, then run `bailando synth-corpus "
      "--features-only`");
}

}  // namespace bailando::corpus
