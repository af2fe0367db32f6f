// Sliding-window medians with half-sample symmetric borders, i.e. scipy.ndimage.median_filter with
// mode='reflect' along one axis (HPSS, docs/feature-spec.md section 7). Medians are exact
// selections, so the result is bit-identical to scipy's for the same input.
#pragma once

#include <cstdint>

namespace bailando::audio {

// out[i] = median of x[i - size/2 .. i + size/2] (borders mirrored, edge repeated), i < n.
// size: odd, >= 1.
void MedianFilterRow(const float* x, int64_t n, int size, float* out);

// Medians down the columns of a row-major (rows, cols) matrix, for output rows
// [row_begin, row_end): out[(r - row_begin) * cols + c] = median over rows r - size/2 .. r + size/2
// of column c (borders mirrored).
void MedianFilterColumns(const float* x, int64_t rows, int64_t cols, int size, int64_t row_begin,
                         int64_t row_end, float* out);

}  // namespace bailando::audio
