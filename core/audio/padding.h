// Index maps for the two border modes the pipeline uses, valid for any distance past the edge.
#pragma once

#include <cstdint>

namespace bailando::audio {

// numpy np.pad(mode='reflect'): mirror without repeating the edge (x[-j] = x[j]). Pads longer
// than the signal keep reflecting, i.e. the extension is periodic with period 2(n-1). n >= 1.
inline int64_t ReflectIndex(int64_t i, int64_t n) {
  if (n == 1) return 0;
  const int64_t period = 2 * (n - 1);
  int64_t r = i % period;
  if (r < 0) r += period;
  return r < n ? r : period - r;
}

// Half-sample symmetric (scipy.ndimage mode='reflect', numpy 'symmetric'): the edge repeats
// (x[-1] = x[0]). Periodic with period 2n. n >= 1.
inline int64_t SymmetricIndex(int64_t i, int64_t n) {
  const int64_t period = 2 * n;
  int64_t r = i % period;
  if (r < 0) r += period;
  return r < n ? r : period - 1 - r;
}

}  // namespace bailando::audio
