// Bailando's JSON layout -> DanceClip.
#include "core/train/bailando_reader.h"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "core/common/json_reader.h"
#include "core/common/status_macros.h"
#include "nlohmann/json.hpp"

namespace bailando::train {
namespace {

using Json = nlohmann::json;

absl::StatusOr<Json> ReadJson(const std::string& path) {
  ASSIGN_OR_RETURN(Json json, ReadJsonFile(path));
  if (!json.is_object())
    return absl::InvalidArgumentError(absl::StrCat(path, ": expected a JSON object"));
  return json;
}

// json[key] as a (rows, width) row-major float matrix; every row must have `width` finite numbers.
absl::StatusOr<std::vector<float>> ReadMatrix(const Json& json, const std::string& key, int width,
                                              const std::string& path, int64_t* rows) {
  auto it = json.find(key);
  if (it == json.end()) return absl::InvalidArgumentError(absl::StrCat(path, ": no '", key, "'"));
  if (!it->is_array() || it->empty()) {
    return absl::InvalidArgumentError(
        absl::StrCat(path, ": '", key, "' must be a non-empty array of rows"));
  }
  std::vector<float> out;
  out.reserve(it->size() * width);
  int64_t r = 0;
  for (const Json& row : *it) {
    if (!row.is_array() || static_cast<int>(row.size()) != width) {
      return absl::InvalidArgumentError(absl::StrCat(path, ": '", key, "' row ", r, " has ",
                                                     row.is_array() ? row.size() : 0,
                                                     " values, expected ", width));
    }
    int c = 0;
    for (const Json& v : row) {
      if (!v.is_number() || !std::isfinite(v.get<double>())) {
        return absl::InvalidArgumentError(
            absl::StrCat(path, ": '", key, "'[", r, "][", c, "] is not a finite number"));
      }
      out.push_back(static_cast<float>(v.get<double>()));
      ++c;
    }
    ++r;
  }
  *rows = r;
  return out;
}

}  // namespace

absl::StatusOr<std::string> BailandoMusicFileName(const std::string& clip_file_name) {
  std::string stem = std::filesystem::path(clip_file_name).stem().string();
  std::vector<std::string> parts = absl::StrSplit(stem, '_');
  if (parts.size() < 2 || parts[parts.size() - 2].empty()) {
    return absl::InvalidArgumentError(
        absl::StrCat(clip_file_name,
                     ": expected an AIST++ name like "
                     "gBR_sBM_cAll_d04_mBR0_ch01.json (music id second to last)"));
  }
  return parts[parts.size() - 2] + ".json";
}

absl::StatusOr<std::vector<DanceClip>> ReadBailandoClips(const std::string& clip_dir,
                                                         const std::string& music_dir) {
  std::error_code ec;
  if (!std::filesystem::is_directory(clip_dir, ec)) {
    return absl::NotFoundError(absl::StrCat(clip_dir, ": no such directory"));
  }
  if (music_dir.empty() || !std::filesystem::is_directory(music_dir, ec)) {
    return absl::NotFoundError(
        absl::StrCat("7.5 fps music folder '", music_dir,
                     "' not found (Bailando's data/aistpp_music_feat_7.5fps)"));
  }
  std::vector<std::string> files;
  for (const auto& entry : std::filesystem::directory_iterator(clip_dir)) {
    if (entry.is_regular_file() && entry.path().extension() == ".json")
      files.push_back(entry.path().string());
  }
  std::sort(files.begin(), files.end());
  if (files.empty())
    return absl::InvalidArgumentError(absl::StrCat(clip_dir, ": no *.json clip files"));

  std::vector<DanceClip> clips;
  for (const std::string& path : files) {
    ASSIGN_OR_RETURN(Json json, ReadJson(path));
    DanceClip clip;
    clip.name = std::filesystem::path(path).filename().string();
    int64_t music60_rows = 0;
    ASSIGN_OR_RETURN(std::vector<float> music60,
                     ReadMatrix(json, "music_array", kMusicFeatureDim, path, &music60_rows));
    ASSIGN_OR_RETURN(clip.joints,
                     ReadMatrix(json, "dance_array", kPoseChannels, path, &clip.num_frames));
    clip.beat60.resize(music60_rows);
    for (int64_t t = 0; t < music60_rows; ++t) {
      const float b = music60[t * kMusicFeatureDim + kBeatColumn];
      if (b != 0.0f && b != 1.0f) {
        return absl::InvalidArgumentError(
            absl::StrCat(path, ": music_array[", t, "][53] = ", b,
                         "; the beat column must be 0 or 1 (is this the 60 fps file?)"));
      }
      clip.beat60[t] = b;
    }
    ASSIGN_OR_RETURN(std::string music_name, BailandoMusicFileName(clip.name));
    const std::string music_path = (std::filesystem::path(music_dir) / music_name).string();
    ASSIGN_OR_RETURN(Json music_json, ReadJson(music_path));
    ASSIGN_OR_RETURN(clip.music, ReadMatrix(music_json, "music_array", kMusicFeatureDim, music_path,
                                            &clip.num_music_frames));
    // The 60 fps beat column is cut or padded to the dance length as the dance defines the clip.
    if (static_cast<int64_t>(clip.beat60.size()) > clip.num_frames)
      clip.beat60.resize(clip.num_frames);
    if (static_cast<int64_t>(clip.beat60.size()) + kFramesPerCode < clip.num_frames) {
      return absl::InvalidArgumentError(absl::StrCat(path, ": ", clip.beat60.size(),
                                                     " music frames at 60 fps for ",
                                                     clip.num_frames, " dance frames"));
    }
    clip.beat60.resize(clip.num_frames, clip.beat60.back());
    RETURN_IF_ERROR(ValidateClip(clip));
    clips.push_back(std::move(clip));
  }
  return clips;
}

}  // namespace bailando::train
