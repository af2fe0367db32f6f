// Reads the project's synthetic corpus (docs/corpus.md) into training clips: dance.npy (world
// joints), features.npy (7.5 fps) and beat60.npy (60 fps beat column) of every clip of a split.
#pragma once

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/train/dance_clip.h"

namespace bailando::train {

// split: "train", "heldout" or "all". Fails (naming the clip) when a clip has no features yet
// (`bailando synth-corpus --features-only`), has bad arrays, or when the split is empty.
absl::StatusOr<std::vector<DanceClip>> ReadCorpusClips(const std::string& corpus_dir,
                                                       const std::string& split);

}  // namespace bailando::train
