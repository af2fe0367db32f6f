// Sorted sliding windows: each step replaces the outgoing sample by the incoming one in place.
#include "core/audio/median_filter.h"

#include <algorithm>
#include <vector>

#include "core/audio/padding.h"

namespace bailando::audio {
namespace {

// w: sorted ascending, contains `outgoing`. Replaces it by `incoming` and keeps w sorted.
inline void ReplaceSorted(float* w, int size, float outgoing, float incoming) {
  int i = static_cast<int>(std::lower_bound(w, w + size, outgoing) - w);
  if (incoming > outgoing) {
    while (i + 1 < size && w[i + 1] < incoming) {
      w[i] = w[i + 1];
      ++i;
    }
  } else {
    while (i > 0 && w[i - 1] > incoming) {
      w[i] = w[i - 1];
      --i;
    }
  }
  w[i] = incoming;
}

}  // namespace

void MedianFilterRow(const float* x, int64_t n, int size, float* out, float* window) {
  if (n <= 0) return;
  const int half = size / 2;
  for (int j = 0; j < size; ++j) window[j] = x[SymmetricIndex(j - half, n)];
  std::sort(window, window + size);
  out[0] = window[half];
  for (int64_t i = 1; i < n; ++i) {
    ReplaceSorted(window, size, x[SymmetricIndex(i - 1 - half, n)], x[SymmetricIndex(i + half, n)]);
    out[i] = window[half];
  }
}

void MedianFilterColumns(const float* x, int64_t rows, int64_t cols, int size, int64_t row_begin,
                         int64_t row_end, float* out) {
  if (row_end <= row_begin || cols <= 0) return;
  const int half = size / 2;
  std::vector<float> windows(static_cast<size_t>(cols) * size);  // (cols, size), each sorted
  for (int j = 0; j < size; ++j) {
    const float* row = x + SymmetricIndex(row_begin + j - half, rows) * cols;
    for (int64_t c = 0; c < cols; ++c) windows[c * size + j] = row[c];
  }
  for (int64_t c = 0; c < cols; ++c) {
    float* w = windows.data() + c * size;
    std::sort(w, w + size);
    out[c] = w[half];
  }
  for (int64_t r = row_begin + 1; r < row_end; ++r) {
    const float* leaving = x + SymmetricIndex(r - 1 - half, rows) * cols;
    const float* entering = x + SymmetricIndex(r + half, rows) * cols;
    float* o = out + (r - row_begin) * cols;
    for (int64_t c = 0; c < cols; ++c) {
      float* w = windows.data() + c * size;
      ReplaceSorted(w, size, leaving[c], entering[c]);
      o[c] = w[half];
    }
  }
}

}  // namespace bailando::audio
