// Hann windows (see window.h).
#include "core/audio/window.h"

#include <cmath>

namespace bailando::audio {

std::vector<double> HannPeriodic(int length) {
  std::vector<double> w(length > 0 ? length : 0);
  for (int n = 0; n < length; ++n) w[n] = 0.5 - 0.5 * std::cos(2.0 * M_PI * n / length);
  return w;
}

std::vector<double> HannSymmetric(int length) {
  if (length == 1) return {1.0};
  std::vector<double> w(length > 0 ? length : 0);
  for (int n = 0; n < length; ++n) w[n] = 0.5 - 0.5 * std::cos(2.0 * M_PI * n / (length - 1));
  return w;
}

}  // namespace bailando::audio
