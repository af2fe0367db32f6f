// Reads Bailando's preprocessed AIST++ layout (the original's _prepro_aistpp.py output, read by its
// utils/functional.py load_data_aist): one JSON per clip, e.g. gBR_sBM_cAll_d04_mBR0_ch01.json,
// with "music_array" (T, 438) of the 60 fps profile and "dance_array" (T, 72) SMPL joint positions
// in metres at 60 fps; plus a folder of 7.5 fps features, one JSON per music ("mBR0.json", the
// clip name's second-to-last '_' field) with "music_array" (N, 438).
#pragma once

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/train/dance_clip.h"

namespace bailando::train {

// Every *.json of clip_dir in name order. beat60 = column 53 of the clip's 60 fps music_array.
// Errors name the file and what is wrong (missing key, ragged rows, width, non-finite values,
// missing 7.5 fps music file).
absl::StatusOr<std::vector<DanceClip>> ReadBailandoClips(const std::string& clip_dir,
                                                         const std::string& music_dir);

// The 7.5 fps music file name of a clip file name ("gBR_sBM_cAll_d04_mBR0_ch01.json" ->
// "mBR0.json").
absl::StatusOr<std::string> BailandoMusicFileName(const std::string& clip_file_name);

}  // namespace bailando::train
