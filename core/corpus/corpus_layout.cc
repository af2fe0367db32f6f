// index.json / clip.json parsing with nlohmann::json; every missing or mistyped field is an error
// naming the file and the field.
#include "core/corpus/corpus_layout.h"

#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "absl/strings/str_cat.h"
#include "core/audio/music_features.h"
#include "core/common/npy.h"
#include "core/common/status_macros.h"
#include "core/corpus/skeleton.h"

namespace bailando::corpus {
namespace {

using nlohmann::json;

absl::StatusOr<json> ReadJson(const std::string& path) {
  std::ifstream in(path);
  if (!in) return absl::NotFoundError(absl::StrCat("cannot open ", path));
  std::stringstream text;
  text << in.rdbuf();
  json parsed = json::parse(text.str(), nullptr, /*allow_exceptions=*/false);
  if (parsed.is_discarded())
    return absl::InvalidArgumentError(absl::StrCat(path, " is not valid JSON"));
  return parsed;
}

// Typed field access that reports "<file>: <where>.<key>" on failure.
template <typename T>
absl::StatusOr<T> Field(const json& object, const char* key, const std::string& where) {
  if (!object.is_object() || !object.contains(key)) {
    return absl::InvalidArgumentError(absl::StrCat(where, ": missing field '", key, "'"));
  }
  const json& value = object.at(key);
  if constexpr (std::is_same_v<T, std::string>) {
    if (!value.is_string())
      return absl::InvalidArgumentError(absl::StrCat(where, ".", key, " must be a string"));
  } else if constexpr (std::is_same_v<T, bool>) {
    if (!value.is_boolean())
      return absl::InvalidArgumentError(absl::StrCat(where, ".", key, " must be a boolean"));
  } else if constexpr (std::is_integral_v<T>) {
    if (!value.is_number_integer()) {
      return absl::InvalidArgumentError(absl::StrCat(where, ".", key, " must be an integer"));
    }
  } else {
    if (!value.is_number())
      return absl::InvalidArgumentError(absl::StrCat(where, ".", key, " must be a number"));
  }
  return value.get<T>();
}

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

absl::StatusOr<ClipRecord> ClipFromJson(const json& j, const std::string& where) {
  ClipRecord c;
  ASSIGN_OR_RETURN(c.id, Field<std::string>(j, "id", where));
  ASSIGN_OR_RETURN(c.split, Field<std::string>(j, "split", where));
  ASSIGN_OR_RETURN(c.seed, Field<uint64_t>(j, "seed", where));
  ASSIGN_OR_RETURN(c.bpm, Field<double>(j, "bpm", where));
  ASSIGN_OR_RETURN(c.beats_per_bar, Field<int>(j, "beats_per_bar", where));
  ASSIGN_OR_RETURN(c.duration_seconds, Field<double>(j, "duration_seconds", where));
  ASSIGN_OR_RETURN(c.num_dance_frames, Field<int>(j, "num_dance_frames", where));
  ASSIGN_OR_RETURN(c.num_music_frames, Field<int>(j, "num_music_frames", where));
  ASSIGN_OR_RETURN(c.num_beats, Field<int>(j, "num_beats", where));
  ASSIGN_OR_RETURN(c.audio_file, Field<std::string>(j, "audio_file", where));
  ASSIGN_OR_RETURN(c.audio_encoding, Field<std::string>(j, "audio_encoding", where));
  ASSIGN_OR_RETURN(c.sample_rate, Field<int>(j, "sample_rate", where));
  ASSIGN_OR_RETURN(c.channels, Field<int>(j, "channels", where));
  ASSIGN_OR_RETURN(c.has_features, Field<bool>(j, "has_features", where));
  if (c.split != "train" && c.split != "heldout") {
    return absl::InvalidArgumentError(
        absl::StrCat(where, ".split is '", c.split, "', not train or heldout"));
  }
  if (c.id.empty() || c.id.find('/') != std::string::npos || c.id[0] == '.') {
    return absl::InvalidArgumentError(
        absl::StrCat(where, ".id '", c.id, "' is not a plain folder name"));
  }
  if (c.beats_per_bar != 3 && c.beats_per_bar != 4) {
    return absl::InvalidArgumentError(absl::StrCat(where, ".beats_per_bar must be 3 or 4"));
  }
  if (c.num_music_frames < 1 || c.num_dance_frames != 8 * c.num_music_frames) {
    return absl::InvalidArgumentError(
        absl::StrCat(where, ": num_dance_frames (", c.num_dance_frames,
                     ") must be 8 x num_music_frames (", c.num_music_frames, ")"));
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
  const std::string path = absl::StrCat(corpus_dir, "/", kIndexFile);
  // Written to a temporary name first so a reader never sees half a file.
  const std::string temporary = path + ".tmp";
  {
    std::ofstream out(temporary, std::ios::trunc);
    if (!out) return absl::UnavailableError(absl::StrCat("cannot create ", temporary));
    out << root.dump(1) << "\n";
    if (!out) return absl::DataLossError(absl::StrCat("short write to ", temporary));
  }
  if (std::rename(temporary.c_str(), path.c_str()) != 0) {
    return absl::UnavailableError(absl::StrCat("cannot rename ", temporary, " to ", path));
  }
  return absl::OkStatus();
}

absl::StatusOr<CorpusIndex> ReadCorpusIndex(const std::string& corpus_dir) {
  const std::string path = absl::StrCat(corpus_dir, "/", kIndexFile);
  ASSIGN_OR_RETURN(json root, ReadJson(path));
  CorpusIndex index;
  ASSIGN_OR_RETURN(index.format, Field<std::string>(root, "format", path));
  if (index.format != kCorpusFormat) {
    return absl::InvalidArgumentError(
        absl::StrCat(path, ": format is '", index.format, "', expected ", kCorpusFormat));
  }
  ASSIGN_OR_RETURN(index.generator_version, Field<int>(root, "generator_version", path));
  if (index.generator_version != kGeneratorVersion) {
    return absl::FailedPreconditionError(
        absl::StrCat(path, ": generator version ", index.generator_version,
                     ", this build reads version ", kGeneratorVersion));
  }
  ASSIGN_OR_RETURN(index.corpus_seed, Field<uint64_t>(root, "corpus_seed", path));
  ASSIGN_OR_RETURN(index.dance_fps, Field<double>(root, "dance_fps", path));
  ASSIGN_OR_RETURN(index.music_fps, Field<double>(root, "music_fps", path));
  ASSIGN_OR_RETURN(index.min_seconds, Field<double>(root, "min_seconds", path));
  ASSIGN_OR_RETURN(index.max_seconds, Field<double>(root, "max_seconds", path));
  ASSIGN_OR_RETURN(index.features_front_end, Field<std::string>(root, "features_front_end", path));
  if (!root.contains("joint_names") || !root["joint_names"].is_array() ||
      root["joint_names"].size() != static_cast<size_t>(kNumJoints)) {
    return absl::InvalidArgumentError(
        absl::StrCat(path, ": joint_names must list ", kNumJoints, " names"));
  }
  index.joint_names = root["joint_names"].get<std::vector<std::string>>();
  index.joint_parents = root.value("joint_parents", std::vector<int>{});
  if (!root.contains("clips") || !root["clips"].is_array()) {
    return absl::InvalidArgumentError(absl::StrCat(path, ": missing clips array"));
  }
  for (size_t i = 0; i < root["clips"].size(); ++i) {
    ASSIGN_OR_RETURN(ClipRecord clip,
                     ClipFromJson(root["clips"][i], absl::StrCat(path, ": clips[", i, "]")));
    index.clips.push_back(std::move(clip));
  }
  return index;
}

absl::StatusOr<ClipBeats> ReadClipBeats(const std::string& clip_dir) {
  const std::string path = absl::StrCat(clip_dir, "/", kClipMetadataFile);
  ASSIGN_OR_RETURN(json root, ReadJson(path));
  if (!root.contains("beats") || !root["beats"].is_object()) {
    return absl::InvalidArgumentError(absl::StrCat(path, ": missing beats"));
  }
  const json& beats = root["beats"];
  ClipBeats out;
  for (const char* key : {"seconds", "frames60", "downbeat"}) {
    if (!beats.contains(key) || !beats[key].is_array()) {
      return absl::InvalidArgumentError(absl::StrCat(path, ": beats.", key, " must be an array"));
    }
  }
  out.seconds = beats["seconds"].get<std::vector<double>>();
  out.frames60 = beats["frames60"].get<std::vector<int64_t>>();
  out.downbeat = beats["downbeat"].get<std::vector<bool>>();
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
  const std::vector<int64_t> features_shape = {clip.num_music_frames, kFeatureDim};
  if (features.shape != features_shape) {
    return absl::InvalidArgumentError(absl::StrCat(dir, "/", kFeaturesFile, " is ",
                                                   features.ShapeString(), ", expected (",
                                                   clip.num_music_frames, ", ", kFeatureDim, ")"));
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
