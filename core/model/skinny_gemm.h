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
void SkinnyGemm(const float* x, int64_t ldx, int64_t rows, const float* w, int64_t k,
                const float* bias, int64_t n_begin, int64_t n_end, float* y, int64_t ldy);

// The kernel SkinnyGemm runs: "avx512", "avx2" or "portable" (the AVX2 kernel's accumulation
// order in plain C++, much slower). The best the CPU supports, or a lesser one requested with
// BAILANDO_SKINNY_ISA=avx2|portable. Results are bit-identical for avx2 and portable; avx512
// accumulates in 16 lanes and differs from them in the last bits.
const char* SkinnyGemmIsa();

}  // namespace bailando::model
