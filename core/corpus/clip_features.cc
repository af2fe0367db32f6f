// ComputeClipFeatures on the project's music front end (linked when bailando_audio exists).

#include <nlohmann/json.hpp>

#include "absl/strings/str_cat.h"
#include "core/audio/music_features.h"
#include "core/common/file_io.h"
#include "core/common/npy.h"
#include "core/common/status_macros.h"
#include "core/corpus/corpus_features.h"

namespace bailando::corpus {

absl::Status ComputeClipFeatures(const std::string& clip_dir, ClipRecord* clip) {
  const std::string audio = absl::StrCat(clip_dir, "/", clip->audio_file);
  ASSIGN_OR_RETURN(MusicFeatures music, ExtractFeaturesFromFile(audio, FeatureProfile::k7_5Fps));
  ASSIGN_OR_RETURN(MusicFeatures music60, ExtractFeaturesFromFile(audio, FeatureProfile::k60Fps));
  // The clip length was chosen so these hold exactly (song_plan.h); a mismatch is a bug, not noise.
  if (music.num_frames != clip->num_music_frames || music60.num_frames != clip->num_dance_frames) {
    return absl::InternalError(
        absl::StrCat(audio, ": front end gave ", music.num_frames, " frames at 7.5 fps and ",
                     music60.num_frames, " at 60 fps; the corpus expects ", clip->num_music_frames,
                     " and ", clip->num_dance_frames));
  }
  RETURN_IF_ERROR(
      WriteNpy(absl::StrCat(clip_dir, "/", kFeaturesFile),
               MakeNpy(absl::MakeConstSpan(music.features), {music.num_frames, kMusicFeatureDim})));
  std::vector<double> beat60(music60.num_frames);
  for (int64_t t = 0; t < music60.num_frames; ++t)
    beat60[t] = music60.features[t * kMusicFeatureDim + kBeatColumn];
  RETURN_IF_ERROR(WriteNpy(absl::StrCat(clip_dir, "/", kBeat60File),
                           MakeNpy(absl::MakeConstSpan(beat60), {music60.num_frames})));

  nlohmann::json meta = {
      {"front_end", kFeatureFrontEndName},
      {"fps7_5",
       {{"num_frames", music.num_frames},
        {"bpm", music.bpm},
        {"tuning", music.tuning},
        {"beat_frames", music.beat_frames}}},
      {"fps60",
       {{"num_frames", music60.num_frames},
        {"bpm", music60.bpm},
        {"tuning", music60.tuning},
        {"beat_frames", music60.beat_frames}}},
  };
  const std::string path = absl::StrCat(clip_dir, "/", kFeaturesMetadataFile);
  RETURN_IF_ERROR(WriteFileAtomically(path, meta.dump(1) + "\n"));
  clip->has_features = true;
  return absl::OkStatus();
}

}  // namespace bailando::corpus
