// Frozen windows, mean joint speed and distinct codes.
#include "core/metrics/collapse_metrics.h"

#include <algorithm>

#include "core/common/constants.h"
#include "core/metrics/motion_beats.h"

namespace bailando::metrics {

std::vector<double> WindowMeanSpeeds(absl::Span<const float> joints, int64_t frames) {
  if (frames < 2) return {};
  // speed[t]: mean over joints of |p[t+1] - p[t]| in metres per frame.
  const std::vector<double> speed = MeanJointSpeed(joints.data(), frames);
  const int64_t length = frames < kFrozenWindowFrames ? frames : kFrozenWindowFrames;
  const int64_t windows = frames < kFrozenWindowFrames ? 1 : frames / kFrozenWindowFrames;
  std::vector<double> out(windows);
  for (int64_t w = 0; w < windows; ++w) {
    double sum = 0;
    for (int64_t t = w * length; t < w * length + length - 1; ++t) sum += speed[t];
    out[w] = sum / static_cast<double>(length - 1) * kDanceFps;
  }
  return out;
}

FrozenWindows CountFrozenWindows(absl::Span<const float> joints, int64_t frames) {
  FrozenWindows out;
  for (double speed : WindowMeanSpeeds(joints, frames)) {
    ++out.windows;
    if (speed < kFrozenSpeed) ++out.frozen;
  }
  return out;
}

SpeedSum JointSpeedSum(absl::Span<const float> joints, int64_t frames) {
  SpeedSum out;
  if (frames < 2) return out;
  for (double s : MeanJointSpeed(joints.data(), frames)) out.sum += s * kDanceFps;
  out.steps = frames - 1;
  return out;
}

int64_t DistinctCodes(absl::Span<const int64_t> codes) {
  std::vector<int64_t> sorted(codes.begin(), codes.end());
  std::sort(sorted.begin(), sorted.end());
  return std::unique(sorted.begin(), sorted.end()) - sorted.begin();
}

}  // namespace bailando::metrics
