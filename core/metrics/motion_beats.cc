// Kinetic speed, scipy's Gaussian filter and strict local minima.
#include "core/metrics/motion_beats.h"

#include <cmath>

#include "core/common/constants.h"

namespace bailando::metrics {

std::vector<double> MeanJointSpeed(const float* joints, int64_t frames) {
  std::vector<double> speed(frames > 1 ? frames - 1 : 0, 0.0);
  for (int64_t f = 0; f + 1 < frames; ++f) {
    const float* a = joints + f * kPoseChannels;
    const float* b = a + kPoseChannels;
    double sum = 0;
    for (int j = 0; j < kNumJoints; ++j) {
      const double dx = static_cast<double>(b[3 * j]) - a[3 * j];
      const double dy = static_cast<double>(b[3 * j + 1]) - a[3 * j + 1];
      const double dz = static_cast<double>(b[3 * j + 2]) - a[3 * j + 2];
      sum += std::sqrt(dx * dx + dy * dy + dz * dz);
    }
    speed[f] = sum / kNumJoints;
  }
  return speed;
}

std::vector<double> GaussianFilter1d(const std::vector<double>& x, double sigma) {
  const int64_t n = static_cast<int64_t>(x.size());
  if (n == 0) return {};
  const int64_t radius = static_cast<int64_t>(4.0 * sigma + 0.5);
  std::vector<double> w(2 * radius + 1);
  double total = 0;
  for (int64_t k = -radius; k <= radius; ++k) {
    w[k + radius] = std::exp(-0.5 * static_cast<double>(k * k) / (sigma * sigma));
    total += w[k + radius];
  }
  for (double& v : w) v /= total;
  // Half-sample symmetric extension with period 2n (also right when the radius exceeds n).
  auto at = [&](int64_t i) {
    int64_t m = i % (2 * n);
    if (m < 0) m += 2 * n;
    return x[m < n ? m : 2 * n - 1 - m];
  };
  std::vector<double> out(n);
  for (int64_t i = 0; i < n; ++i) {
    double s = 0;
    for (int64_t k = -radius; k <= radius; ++k) s += w[k + radius] * at(i + k);
    out[i] = s;
  }
  return out;
}

std::vector<int64_t> StrictLocalMinima(const std::vector<double>& x) {
  std::vector<int64_t> out;
  for (int64_t i = 1; i + 1 < static_cast<int64_t>(x.size()); ++i) {
    if (x[i] < x[i - 1] && x[i] < x[i + 1]) out.push_back(i);
  }
  return out;
}

std::vector<int64_t> MotionBeats(const float* joints, int64_t frames) {
  return StrictLocalMinima(GaussianFilter1d(MeanJointSpeed(joints, frames), kMotionBeatSigma));
}

}  // namespace bailando::metrics
