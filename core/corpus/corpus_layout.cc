// index.json / clip.json reading and writing; every missing, unknown or mistyped field is an
// error naming the file and the field.
#include "core/corpus/corpus_layout.h"

#include "absl/strings/str_cat.h"
#include "core/common/constants.h"
#include "core/common/file_io.h"
#include "core/common/json_reader.h"
#include "core/common/npy.h"
#include "core/common/status_macros.h"

namespace bailando::corpus {

bool IsCorpusSplit(const std::string& name) {
  for (const char* split : kCorpusSplits) {
    if (name == split) return true;
  }
  return false;
}
namespace {

using nlohmann::json;

json ClipToJson(const ClipRecord& c) {
  return json{{"id", c.id},
              {"split", c.split},
              {"seed", c.seed},
              {"bpm", c.bpm},
              {"meter", c.meter()},
              {"beats_per_bar", c.beats_per_bar},
              {"duration_seconds", c.duration_seconds},
              {"num_dance_frames", c.num_dance_frames},
              {"num_music_frames", c.num_music_frames},
              {"num_beats", c.num_beats},
              {"audio_file", c.audio_file},
              {"audio_encoding", c.audio_encoding},
              {"sample_rate", c.sample_rate},
              {"channels", c.channels},
              {"has_features", c.has_features}};
}

absl::StatusOr<ClipRecord> ClipFromJson(JsonObjectReader r) {
  ClipRecord c;
  RETURN_IF_ERROR(r.Read("id", &c.id));
  RETURN_IF_ERROR(r.Read("split", &c.split));
  RETURN_IF_ERROR(r.Read("seed", &c.seed));
  RETURN_IF_ERROR(r.Read("bpm", &c.bpm));
  RETURN_IF_ERROR(r.Read("beats_per_bar", &c.beats_per_bar));
  RETURN_IF_ERROR(r.Read("duration_seconds", &c.duration_seconds));
  RETURN_IF_ERROR(r.Read("num_dance_frames", &c.num_dance_frames));
  RETURN_IF_ERROR(r.Read("num_music_frames", &c.num_music_frames));
  RETURN_IF_ERROR(r.Read("num_beats", &c.num_beats));
  RETURN_IF_ERROR(r.Read("audio_file", &c.audio_file));
  RETURN_IF_ERROR(r.Read("audio_encoding", &c.audio_encoding));
  RETURN_IF_ERROR(r.Read("sample_rate", &c.sample_rate));
  RETURN_IF_ERROR(r.Read("channels", &c.channels));
  RETURN_IF_ERROR(r.Read("has_features", &c.has_features));
  r.Ignore("meter");  // derived from beats_per_bar
  RETURN_IF_ERROR(r.Finish());
  if (!IsCorpusSplit(c.split)) {
    return r.Error("split", absl::StrCat("is '", c.split, "', not train, validation or heldout"));
  }
  if (c.id.empty() || c.id.find('/') != std::string::npos || c.id[0] == '.') {
    return r.Error("id", absl::StrCat("'", c.id, "' is not a plain folder name"));
  }
  if (c.beats_per_bar != 3 && c.beats_per_bar != 4) {
    return r.Error("beats_per_bar", "must be 3 or 4");
  }
  if (c.num_music_frames < 1 || c.num_dance_frames != kFramesPerCode * c.num_music_frames) {
    return r.Error("num_dance_frames",
                   absl::StrCat("(", c.num_dance_frames, ") must be 8 x num_music_frames (",
                                c.num_music_frames, ")"));
  }
  return c;
}
}  // namespace

std::string ClipDir(const std::string& corpus_dir, const ClipRecord& clip) {
  return absl::StrCat(corpus_dir, "/", clip.id);
}

absl::Status WriteCorpusIndex(const std::string& corpus_dir, const CorpusIndex& index) {
  json clips = json::array();
  for (const ClipRecord& c : index.clips) clips.push_back(ClipToJson(c));
  json root = {{"format", index.format},
               {"generator_version", index.generator_version},
               {"corpus_seed", index.corpus_seed},
               {"dance_fps", index.dance_fps},
               {"music_fps", index.music_fps},
               {"min_seconds", index.min_seconds},
               {"max_seconds", index.max_seconds},
               {"joint_names", index.joint_names},
               {"joint_parents", index.joint_parents},
               {"features_front_end", index.features_front_end},
               {"clips", clips}};
  return WriteFileAtomically(absl::StrCat(corpus_dir, "/", kIndexFile), root.dump(1) + "\n");
}

absl::StatusOr<CorpusIndex> ReadCorpusIndex(const std::string& corpus_dir) {
  const std::string path = absl::StrCat(corpus_dir, "/", kIndexFile);
  ASSIGN_OR_RETURN(const json root, ReadJsonFile(path));
  ASSIGN_OR_RETURN(JsonObjectReader r, JsonObjectReader::Of(root, path));
  CorpusIndex index;
  RETURN_IF_ERROR(r.Read("format", &index.format));
  if (index.format != kCorpusFormat) {
    return r.Error("format", absl::StrCat("is '", index.format, "', expected ", kCorpusFormat));
  }
  RETURN_IF_ERROR(r.Read("generator_version", &index.generator_version));
  if (index.generator_version != kGeneratorVersion) {
    return absl::FailedPreconditionError(
        absl::StrCat(path, ": generator version ", index.generator_version,
                     ", this build reads version ", kGeneratorVersion));
  }
  RETURN_IF_ERROR(r.Read("corpus_seed", &index.corpus_seed));
  RETURN_IF_ERROR(r.Read("dance_fps", &index.dance_fps));
  RETURN_IF_ERROR(r.Read("music_fps", &index.music_fps));
  RETURN_IF_ERROR(r.Read("min_seconds", &index.min_seconds));
  RETURN_IF_ERROR(r.Read("max_seconds", &index.max_seconds));
  RETURN_IF_ERROR(r.Read("features_front_end", &index.features_front_end));
  RETURN_IF_ERROR(r.Read("joint_names", &index.joint_names));
  if (index.joint_names.size() != static_cast<size_t>(kNumJoints)) {
    return r.Error("joint_names", absl::StrCat("must list ", kNumJoints, " names"));
  }
  RETURN_IF_ERROR(r.ReadOptional("joint_parents", &index.joint_parents));
  const json* clips = r.Find("clips");
  if (clips == nullptr || !clips->is_array()) return r.Error("clips", "must be a list");
  for (size_t i = 0; i < clips->size(); ++i) {
    ASSIGN_OR_RETURN(JsonObjectReader clip_reader,
                     JsonObjectReader::Of((*clips)[i], path, absl::StrCat("clips[", i, "]")));
    ASSIGN_OR_RETURN(ClipRecord clip, ClipFromJson(std::move(clip_reader)));
    index.clips.push_back(std::move(clip));
  }
  RETURN_IF_ERROR(r.Finish());
  return index;
}

absl::StatusOr<ClipBeats> ReadClipBeats(const std::string& clip_dir) {
  const std::string path = absl::StrCat(clip_dir, "/", kClipMetadataFile);
  ASSIGN_OR_RETURN(const json root, ReadJsonFile(path));
  ASSIGN_OR_RETURN(JsonObjectReader clip, JsonObjectReader::Of(root, path));
  clip.IgnoreOtherKeys();  // sections, chords and moves are for people and tools, not the trainers
  ASSIGN_OR_RETURN(JsonObjectReader beats, clip.Object("beats"));
  ClipBeats out;
  RETURN_IF_ERROR(beats.Read("seconds", &out.seconds));
  RETURN_IF_ERROR(beats.Read("frames60", &out.frames60));
  RETURN_IF_ERROR(beats.Read("downbeat", &out.downbeat));
  beats.IgnoreOtherKeys();
  if (out.frames60.size() != out.seconds.size() || out.downbeat.size() != out.seconds.size()) {
    return absl::InvalidArgumentError(absl::StrCat(path, ": beats arrays differ in length"));
  }
  return out;
}

absl::StatusOr<ClipData> LoadClip(const std::string& corpus_dir, const ClipRecord& clip) {
  const std::string dir = ClipDir(corpus_dir, clip);
  ClipData data;
  ASSIGN_OR_RETURN(NpyArray dance, ReadNpy(absl::StrCat(dir, "/", kDanceFile)));
  const std::vector<int64_t> dance_shape = {clip.num_dance_frames, kNumJoints, 3};
  if (dance.dtype != NpyDtype::kFloat32 || dance.shape != dance_shape) {
    return absl::InvalidArgumentError(absl::StrCat(
        dir, "/", kDanceFile, " is ", NpyDtypeName(dance.dtype), " ", dance.ShapeString(),
        ", expected float32 (", clip.num_dance_frames, ", 24, 3)"));
  }
  data.dance = dance.ToFloat();
  ASSIGN_OR_RETURN(data.beats, ReadClipBeats(dir));
  if (static_cast<int>(data.beats.seconds.size()) != clip.num_beats) {
    return absl::InvalidArgumentError(absl::StrCat(dir, ": clip.json has ",
                                                   data.beats.seconds.size(),
                                                   " beats, index.json says ", clip.num_beats));
  }
  if (!clip.has_features) return data;
  ASSIGN_OR_RETURN(NpyArray features, ReadNpy(absl::StrCat(dir, "/", kFeaturesFile)));
  const std::vector<int64_t> features_shape = {clip.num_music_frames, kMusicFeatureDim};
  if (features.shape != features_shape) {
    return absl::InvalidArgumentError(
        absl::StrCat(dir, "/", kFeaturesFile, " is ", features.ShapeString(), ", expected (",
                     clip.num_music_frames, ", ", kMusicFeatureDim, ")"));
  }
  data.features = features.ToDouble();
  ASSIGN_OR_RETURN(NpyArray beat60, ReadNpy(absl::StrCat(dir, "/", kBeat60File)));
  if (beat60.shape != std::vector<int64_t>{clip.num_dance_frames}) {
    return absl::InvalidArgumentError(absl::StrCat(dir, "/", kBeat60File, " is ",
                                                   beat60.ShapeString(), ", expected (",
                                                   clip.num_dance_frames, ",)"));
  }
  data.beat60 = beat60.ToDouble();
  return data;
}

}  // namespace bailando::corpus
