// Dispatch to the layout readers, then alignment and the length filter.
#include "core/train/dataset.h"

#include "absl/strings/str_cat.h"
#include "core/common/status_macros.h"
#include "core/train/bailando_reader.h"
#include "core/train/corpus_reader.h"

namespace bailando::train {

absl::StatusOr<DataFormat> ParseDataFormat(const std::string& name) {
  if (name == "corpus") return DataFormat::kCorpus;
  if (name == "bailando") return DataFormat::kBailando;
  return absl::InvalidArgumentError(
      absl::StrCat("data format '", name, "': expected corpus or bailando"));
}

absl::StatusOr<LoadedClips> LoadClips(const DataSpec& spec, int64_t min_music_frames) {
  std::vector<DanceClip> clips;
  if (spec.format == DataFormat::kCorpus) {
    ASSIGN_OR_RETURN(clips, ReadCorpusClips(spec.dir, spec.split));
  } else {
    ASSIGN_OR_RETURN(clips, ReadBailandoClips(spec.dir, spec.music_dir));
  }
  if (spec.max_clips > 0 && static_cast<int64_t>(clips.size()) > spec.max_clips)
    clips.resize(spec.max_clips);
  LoadedClips out;
  for (DanceClip& clip : clips) {
    absl::Status aligned = AlignClip(&clip, min_music_frames);
    if (aligned.code() == absl::StatusCode::kOutOfRange) {
      out.skipped.push_back(std::string(aligned.message()));
      continue;
    }
    RETURN_IF_ERROR(aligned);
    RETURN_IF_ERROR(ValidateClip(clip));
    out.clips.push_back(std::move(clip));
  }
  if (out.clips.empty()) {
    return absl::InvalidArgumentError(
        absl::StrCat(spec.dir, ": no clip has the ", min_music_frames, " music frames (",
                     min_music_frames * kFramesPerCode, " dance frames) training needs",
                     out.skipped.empty() ? "" : absl::StrCat("; first: ", out.skipped[0])));
  }
  return out;
}

}  // namespace bailando::train
