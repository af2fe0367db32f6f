// y = x W^T + b for a few rows (the new tokens of cached generation steps), without BLAS: the
// weights stream through once per call with no packing copy, and every output element is
// accumulated in a fixed order (8 lanes over K, then a fixed reduction tree), so its bits do not
// depend on how many rows the call has, where a row sits, or how columns are split across
// threads. No LibTorch here.
#pragma once

#include <cstdint>

namespace bailando::model {

// x (rows, k) with row stride ldx, w (n, k) row-major, bias (n) or nullptr -> y (rows, n) with
// row stride ldy. Computes columns [n_begin, n_end) only (for splitting work across threads).
void SkinnyGemm(const float* x, int64_t ldx, int64_t rows, const float* w, int64_t k, const float* bias,
                int64_t n_begin, int64_t n_end, float* y, int64_t ldy);

// True when SkinnyGemm runs the AVX2/FMA kernel (else a portable loop with the same
// accumulation order, much slower).
bool SkinnyGemmIsVectorized();

}  // namespace bailando::model
