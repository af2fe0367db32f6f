// Where training data comes from: the project's corpus or Bailando's preprocessed AIST++ layout,
// read, validated and aligned (music frame t <-> dance frames 8t..8t+7) into DanceClips.
#pragma once

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/train/dance_clip.h"

namespace bailando::train {

enum class DataFormat {
  kCorpus,    // docs/corpus.md (bailando synth-corpus)
  kBailando,  // per-clip 60 fps JSON + 7.5 fps music folder (bailando_reader.h)
};

struct DataSpec {
  DataFormat format = DataFormat::kCorpus;
  std::string dir;              // corpus directory, or the folder of per-clip JSON files
  std::string music_dir;        // Bailando layout only: the 7.5 fps music folder
  std::string split = "train";  // corpus only: train | validation | heldout | all
  int64_t max_clips = 0;        // 0 = all (the first max_clips in name order otherwise)
};

absl::StatusOr<DataFormat> ParseDataFormat(const std::string& name);  // "corpus" | "bailando"

struct LoadedClips {
  std::vector<DanceClip> clips;
  std::vector<std::string> skipped;  // "name: why" for clips too short for the stage's windows
};

// Reads and aligns the clips. Clips shorter than min_music_frames are skipped and listed (the
// original's window loader drops them too); no usable clip at all is an error.
absl::StatusOr<LoadedClips> LoadClips(const DataSpec& spec, int64_t min_music_frames);

}  // namespace bailando::train
