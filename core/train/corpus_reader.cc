// Corpus layout -> DanceClip, through core/corpus's own index and clip readers.
#include "core/train/corpus_reader.h"

#include "absl/strings/str_cat.h"
#include "core/common/status_macros.h"
#include "core/corpus/corpus_layout.h"

namespace bailando::train {

absl::StatusOr<std::vector<DanceClip>> ReadCorpusClips(const std::string& corpus_dir,
                                                       const std::string& split) {
  if (split != "all" && !corpus::IsCorpusSplit(split)) {
    return absl::InvalidArgumentError(
        absl::StrCat("corpus split '", split, "': expected train, validation, heldout or all"));
  }
  auto index = corpus::ReadCorpusIndex(corpus_dir);
  if (!index.ok()) {
    return absl::Status(
        index.status().code(),
        absl::StrCat(corpus_dir, ": not a readable corpus: ", index.status().message()));
  }
  std::vector<DanceClip> clips;
  for (const corpus::ClipRecord& record : index->clips) {
    if (split != "all" && record.split != split) continue;
    if (!record.has_features) {
      return absl::FailedPreconditionError(
          absl::StrCat(corpus::ClipDir(corpus_dir, record),
                       " has no features yet; run `bailando synth-corpus --features-only --out ",
                       corpus_dir, "`"));
    }
    ASSIGN_OR_RETURN(corpus::ClipData data, corpus::LoadClip(corpus_dir, record));
    DanceClip clip;
    clip.name = record.id;
    clip.num_frames = record.num_dance_frames;
    clip.joints = std::move(data.dance);
    clip.num_music_frames = record.num_music_frames;
    clip.music.assign(data.features.begin(), data.features.end());
    clip.beat60.assign(data.beat60.begin(), data.beat60.end());
    clip.audio_path = absl::StrCat(corpus::ClipDir(corpus_dir, record), "/", record.audio_file);
    RETURN_IF_ERROR(ValidateClip(clip));
    clips.push_back(std::move(clip));
  }
  if (clips.empty()) {
    return absl::InvalidArgumentError(
        absl::StrCat(corpus_dir, ": no clips in split '", split, "'"));
  }
  return clips;
}

}  // namespace bailando::train
