// One clip as the trainers see it, whatever layout it was read from: world joints at 60 fps, the
// 7.5 fps music features and the 60 fps beat column, aligned so that music frame t covers dance
// frames 8t..8t+7; plus the conversion to the model space the VQ-VAE is trained in.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/types/span.h"
#include "core/common/constants.h"

namespace bailando::train {

struct DanceClip {
  std::string name;              // clip id or file, for messages
  int64_t num_frames = 0;        // T at 60 fps; T = 8 * num_music_frames after AlignClip
  std::vector<float> joints;     // (T, 24, 3) world positions, metres, y up
  int64_t num_music_frames = 0;  // N at 7.5 fps
  std::vector<float> music;      // (N, 438) features of the 7.5 fps profile
  std::vector<float>
      beat60;              // (T,) column 53 of the 60 fps profile (1 on music beats); may be empty
  std::string audio_path;  // the clip's audio file when the layout has one (corpus), else empty
};

// Sizes agree with the frame counts, every value is finite, beat60 is 0/1. Errors name the clip and
// the first offending frame.
absl::Status ValidateClip(const DanceClip& clip);

// Cuts music and dance to their common length: N = min(N_music, floor(T / 8)), T = 8N. beat60 is
// cut to T, or padded with its last value when it is at most 8 frames short (rounding of the frame
// counts between profiles); shorter is an InvalidArgument error. Clips with N < min_music_frames
// give OutOfRange (the caller decides whether to skip them).
absl::Status AlignClip(DanceClip* clip, int64_t min_music_frames);

// World joints (T, 24, 3) -> model space (T, 72) as the original's dataset and global_vel option
// compute it: joints 1..23 relative to the root; channels 0..2 the root velocity
// v[i] = p[i+1] - p[i] (metres per frame), v[T-1] = v[T-2]. T >= 2.
std::vector<float> WorldToModelSpace(absl::Span<const float> joints, int64_t frames);

// The inverse (docs/bailando-model.md): root position = running sum of the velocities from
// `root0`, other joints = relative + root. Used for metrics; serving has its own
// (core/model/pose.h).
std::vector<float> ModelSpaceToWorldJoints(absl::Span<const float> pose, int64_t frames,
                                           const float root0[3]);

}  // namespace bailando::train
