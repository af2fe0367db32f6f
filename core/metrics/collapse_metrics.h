// Measures of a collapsed generator that Bailando's metrics do not show directly: the share of
// frozen 2-second windows, the mean joint speed, and how many distinct codes a clip uses.
// Definitions in docs/metrics.md ("Collapse measures").
#pragma once

#include <cstdint>
#include <vector>

#include "absl/types/span.h"

namespace bailando::metrics {

inline constexpr int64_t kFrozenWindowFrames = 120;  // 2 s at 60 fps
inline constexpr double kFrozenSpeed = 0.1;          // m/s: a window below it is "frozen"

// Mean joint speed (m/s) of each window of joints (frames, 24, 3) at 60 fps: the windows are the
// non-overlapping frame ranges [120 w, 120 w + 120) from frame 0; a trailing partial window is
// dropped, except that a clip shorter than 120 frames is one window of all its frames. A window's
// speed is the mean over its 24 joints and over the steps between its consecutive frames
// (119 steps for a full window) of |p[t+1] - p[t]| * 60. Empty for fewer than 2 frames.
std::vector<double> WindowMeanSpeeds(absl::Span<const float> joints, int64_t frames);

struct FrozenWindows {
  int64_t windows = 0;
  int64_t frozen = 0;  // windows whose mean speed is below kFrozenSpeed (strictly)
};
FrozenWindows CountFrozenWindows(absl::Span<const float> joints, int64_t frames);

// The mean over every step of the clip of the mean over joints of |p[t+1] - p[t]| * 60 (m/s), as
// a sum and a count so that sets can be pooled frame-weighted: speed = sum / steps.
struct SpeedSum {
  double sum = 0;  // m/s, summed over steps
  int64_t steps = 0;
};
SpeedSum JointSpeedSum(absl::Span<const float> joints, int64_t frames);

// The number of distinct values among codes.
int64_t DistinctCodes(absl::Span<const int64_t> codes);

}  // namespace bailando::metrics
