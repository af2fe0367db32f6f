// Beat Align Score.
#include "core/metrics/beat_align_score.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/metrics/motion_beats.h"

namespace bailando::metrics {

BeatAlignResult BeatAlignScore(const std::vector<int64_t>& music_beats,
                               const std::vector<int64_t>& motion_beats) {
  BeatAlignResult r;
  r.music_beats = static_cast<int64_t>(music_beats.size());
  r.motion_beats = static_cast<int64_t>(motion_beats.size());
  if (music_beats.empty()) return r;
  r.defined = true;
  double sum = 0;
  for (int64_t beat : music_beats) {
    double best = std::numeric_limits<double>::infinity();
    for (int64_t m : motion_beats) {
      const double d = static_cast<double>(m - beat);
      best = std::min(best, d * d);
    }
    sum += std::exp(-best / (2.0 * kBeatAlignSigma * kBeatAlignSigma));
  }
  r.score = sum / static_cast<double>(music_beats.size());
  return r;
}

BeatAlignResult DanceBeatAlignScore(const float* joints, int64_t frames,
                                    const std::vector<float>& beat60) {
  std::vector<int64_t> music;
  const int64_t limit = std::min<int64_t>(frames - 1, static_cast<int64_t>(beat60.size()));
  for (int64_t i = 0; i < limit; ++i) {
    if (beat60[i] != 0.0f) music.push_back(i);
  }
  return BeatAlignScore(music, MotionBeats(joints, frames));
}

}  // namespace bailando::metrics
