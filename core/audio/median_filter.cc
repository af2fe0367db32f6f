// Sorted sliding windows: each step replaces the outgoing sample by the incoming one in place.
// Windows of up to 32 taps (librosa's 31) are fixed 32-slot arrays padded with +inf and updated
// without data-dependent branches: ranks by counting compares, the shift by selects (SSE2 on
// x86-64). Spectra are noise-like, so a binary search + shifting loop mispredicts on nearly every
// step and costs several times more.
#include "core/audio/median_filter.h"

#include <algorithm>
#include <limits>
#include <vector>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "core/audio/padding.h"

namespace bailando::audio {
namespace {

constexpr int kSlots = 32;
// Storage per window: one guard before (w[-1]), 32 slots, guards after (w[32..]); 16-byte aligned.
constexpr int kStride = 40;
constexpr int kOffset = 4;

#if defined(__SSE2__)
inline int HorizontalSum(__m128i v) {
  v = _mm_add_epi32(v, _mm_shuffle_epi32(v, _MM_SHUFFLE(1, 0, 3, 2)));
  v = _mm_add_epi32(v, _mm_shuffle_epi32(v, _MM_SHUFFLE(2, 3, 0, 1)));
  return _mm_cvtsi128_si32(v);
}
#endif

// w: kSlots sorted floats (+inf beyond the window) with readable guards w[-1] and w[kSlots],
// containing `outgoing`. Replaces it by `incoming`, keeping w sorted.
inline void ReplaceSorted32(float* w, float outgoing, float incoming) {
#if defined(__SSE2__)
  const __m128 vo = _mm_set1_ps(outgoing), vi = _mm_set1_ps(incoming);
  __m128i below_out = _mm_setzero_si128(), below_in = _mm_setzero_si128();
  __m128 v[kSlots / 4];
  for (int k = 0; k < kSlots / 4; ++k) {
    v[k] = _mm_load_ps(w + 4 * k);
    below_out = _mm_sub_epi32(below_out, _mm_castps_si128(_mm_cmplt_ps(v[k], vo)));
    below_in = _mm_sub_epi32(below_in, _mm_castps_si128(_mm_cmplt_ps(v[k], vi)));
  }
  const int rank_out = HorizontalSum(below_out);  // slot of `outgoing` (its first copy)
  int rank_in = HorizontalSum(below_in);
  const int up = rank_in > rank_out;  // `outgoing` < `incoming` was counted: drop it
  rank_in -= up;
  const int lo = std::min(rank_out, rank_in), hi = std::max(rank_out, rank_in);
  // Slots in [lo, hi] take their upper (up) or lower neighbour, slot rank_in takes `incoming`.
  // Blocks are rewritten in place in the order that reads every neighbour before it changes.
  const __m128i vlo = _mm_set1_epi32(lo), vhi = _mm_set1_epi32(hi), vrank = _mm_set1_epi32(rank_in);
  const __m128i lane = _mm_setr_epi32(0, 1, 2, 3);
  auto update = [&](int k, __m128 neighbour) {
    const __m128i index = _mm_add_epi32(lane, _mm_set1_epi32(4 * k));
    const __m128 outside =
        _mm_castsi128_ps(_mm_or_si128(_mm_cmpgt_epi32(vlo, index), _mm_cmpgt_epi32(index, vhi)));
    __m128 r = _mm_or_ps(_mm_and_ps(outside, v[k]), _mm_andnot_ps(outside, neighbour));
    const __m128 at = _mm_castsi128_ps(_mm_cmpeq_epi32(index, vrank));
    _mm_store_ps(w + 4 * k, _mm_or_ps(_mm_and_ps(at, vi), _mm_andnot_ps(at, r)));
  };
  const int first = lo / 4, last = hi / 4;  // only these blocks change
  if (up) {
    for (int k = first; k <= last; ++k) update(k, _mm_loadu_ps(w + 4 * k + 1));
  } else {
    for (int k = last; k >= first; --k) update(k, _mm_loadu_ps(w + 4 * k - 1));
  }
#else
  int rank_out = 0, rank_in = 0;
  for (int j = 0; j < kSlots; ++j) {
    rank_out += w[j] < outgoing;
    rank_in += w[j] < incoming;
  }
  const int up = rank_in > rank_out;
  rank_in -= up;
  const int lo = std::min(rank_out, rank_in), hi = std::max(rank_out, rank_in);
  float result[kSlots];
  for (int j = 0; j < kSlots; ++j) {
    const float neighbour = up ? w[j + 1] : w[j - 1];
    const float r = (j < lo || j > hi) ? w[j] : neighbour;
    result[j] = j == rank_in ? incoming : r;
  }
  std::copy(result, result + kSlots, w);
#endif
}

// Generic sorted-window update for windows longer than kSlots.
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

// Windows of `size` taps stored `stride` floats apart; window c starts at base + c*stride + offset.
class SortedWindows {
 public:
  SortedWindows(int size, int64_t count)
      : size_(size),
        fast_(size <= kSlots),
        stride_(fast_ ? kStride : size),
        offset_(fast_ ? kOffset : 0),
        storage_(static_cast<size_t>(count) * stride_ + 4, std::numeric_limits<float>::infinity()) {
    // 16-byte alignment of every window for the SSE2 loads.
    const auto address = reinterpret_cast<uintptr_t>(storage_.data());
    base_ = storage_.data() + ((16 - address % 16) % 16) / sizeof(float);
  }
  float* window(int64_t c) { return base_ + c * stride_ + offset_; }
  // Sorts the first `size` entries after they are filled; the padding stays +inf.
  void Sort(int64_t c) {
    float* w = window(c);
    std::sort(w, w + size_);
  }
  void Replace(int64_t c, float outgoing, float incoming) {
    if (fast_) {
      ReplaceSorted32(window(c), outgoing, incoming);
    } else {
      ReplaceSorted(window(c), size_, outgoing, incoming);
    }
  }
  float Median(int64_t c) { return window(c)[size_ / 2]; }

 private:
  int size_;
  bool fast_;
  int stride_, offset_;
  std::vector<float> storage_;
  float* base_;
};

}  // namespace

void MedianFilterRow(const float* x, int64_t n, int size, float* out) {
  if (n <= 0) return;
  const int half = size / 2;
  SortedWindows windows(size, 1);
  float* w = windows.window(0);
  for (int j = 0; j < size; ++j) w[j] = x[SymmetricIndex(j - half, n)];
  windows.Sort(0);
  out[0] = windows.Median(0);
  // Interior steps need no index mapping.
  for (int64_t i = 1; i < n; ++i) {
    const int64_t leave = i - 1 - half, enter = i + half;
    const float outgoing = leave >= 0 ? x[leave] : x[SymmetricIndex(leave, n)];
    const float incoming = enter < n ? x[enter] : x[SymmetricIndex(enter, n)];
    windows.Replace(0, outgoing, incoming);
    out[i] = windows.Median(0);
  }
}

void MedianFilterColumns(const float* x, int64_t rows, int64_t cols, int size, int64_t row_begin,
                         int64_t row_end, float* out) {
  if (row_end <= row_begin || cols <= 0) return;
  const int half = size / 2;
  SortedWindows windows(size, cols);
  for (int j = 0; j < size; ++j) {
    const float* row = x + SymmetricIndex(row_begin + j - half, rows) * cols;
    for (int64_t c = 0; c < cols; ++c) windows.window(c)[j] = row[c];
  }
  for (int64_t c = 0; c < cols; ++c) {
    windows.Sort(c);
    out[c] = windows.Median(c);
  }
  for (int64_t r = row_begin + 1; r < row_end; ++r) {
    const float* leaving = x + SymmetricIndex(r - 1 - half, rows) * cols;
    const float* entering = x + SymmetricIndex(r + half, rows) * cols;
    float* o = out + (r - row_begin) * cols;
    for (int64_t c = 0; c < cols; ++c) {
      windows.Replace(c, leaving[c], entering[c]);
      o[c] = windows.Median(c);
    }
  }
}

}  // namespace bailando::audio
