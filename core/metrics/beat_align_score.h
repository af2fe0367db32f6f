// Bailando's Beat Align Score (utils/beat_align_score.py, the BAS of the paper's tables): for each
// music beat, exp(-d^2 / (2 * 3^2)) with d the distance in frames (60 fps) to the nearest motion
// beat, averaged over the music beats of a dance; a data set's score is the mean over its dances.
#pragma once

#include <cstdint>
#include <vector>

namespace bailando::metrics {

inline constexpr double kBeatAlignSigma = 3.0;  // frames

struct BeatAlignResult {
  double score = 0;  // in [0, 1]; 0 when defined is false
  int64_t music_beats = 0;
  int64_t motion_beats = 0;
  bool defined = false;  // false without music beats (the original divides by zero there)
};

// The score for given beat frames. With no motion beat at all every music beat scores 0 (the
// original fails on the empty minimum).
BeatAlignResult BeatAlignScore(const std::vector<int64_t>& music_beats,
                               const std::vector<int64_t>& motion_beats);

// One dance: joints (frames, 24, 3) world positions; beat60 (>= frames - 1 values, 1 on music
// beats). Music beats are the beat frames below frames - 1 (the original cuts them to the speed's
// length).
BeatAlignResult DanceBeatAlignScore(const float* joints, int64_t frames,
                                    const std::vector<float>& beat60);

}  // namespace bailando::metrics
