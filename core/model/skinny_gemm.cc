// Row-count-independent small-row GEMM: AVX2/FMA kernel (4 outputs x 3 rows per register block)
// and a portable fallback with the identical accumulation order.
#include "core/model/skinny_gemm.h"

#include <immintrin.h>

#include <cmath>

namespace bailando::model {
namespace {

constexpr int kLanes = 8;     // partial sums per output: lane l holds k = l, l + 8, l + 16, ...
constexpr int kOutputs = 4;   // outputs per register block
constexpr int kRows = 3;      // rows per register block (3 = one new time step's tokens)

// The fixed reduction of the 8 lane sums, the scalar tail (k beyond the last full 8) and bias.
inline float Finish(const float lanes[kLanes], float tail, const float* bias, int64_t n) {
  float s = ((lanes[0] + lanes[4]) + (lanes[2] + lanes[6])) + ((lanes[1] + lanes[5]) + (lanes[3] + lanes[7]));
  s += tail;
  if (bias != nullptr) s += bias[n];
  return s;
}

// The tail k in [k8, k), in order, with fused multiply-adds like the vector lanes.
inline float Tail(const float* x, const float* w, int64_t k8, int64_t k) {
  float t = 0.0f;
  for (int64_t i = k8; i < k; ++i) t = std::fma(x[i], w[i], t);
  return t;
}

void PortableGemm(const float* x, int64_t ldx, int64_t rows, const float* w, int64_t k, const float* bias,
                  int64_t n_begin, int64_t n_end, float* y, int64_t ldy) {
  const int64_t k8 = k / kLanes * kLanes;
  for (int64_t r = 0; r < rows; ++r) {
    const float* xr = x + r * ldx;
    for (int64_t n = n_begin; n < n_end; ++n) {
      const float* wn = w + n * k;
      float lanes[kLanes] = {0, 0, 0, 0, 0, 0, 0, 0};
      for (int64_t i = 0; i < k8; i += kLanes) {
        for (int l = 0; l < kLanes; ++l) lanes[l] = std::fma(xr[i + l], wn[i + l], lanes[l]);
      }
      y[r * ldy + n] = Finish(lanes, Tail(xr, wn, k8, k), bias, n);
    }
  }
}

// Up to kRows rows x up to kOutputs outputs, full K; accumulators stay in registers.
template <int R, int O>
__attribute__((target("avx2,fma"))) inline void Block(const float* x, int64_t ldx, const float* w, int64_t k,
                                                      const float* bias, int64_t n0, float* y, int64_t ldy) {
  const int64_t k8 = k / kLanes * kLanes;
  __m256 acc[R][O];
  for (int r = 0; r < R; ++r) {
    for (int o = 0; o < O; ++o) acc[r][o] = _mm256_setzero_ps();
  }
  const float* wn[O];
  for (int o = 0; o < O; ++o) wn[o] = w + (n0 + o) * k;
  for (int64_t i = 0; i < k8; i += kLanes) {
    __m256 wv[O];
    for (int o = 0; o < O; ++o) wv[o] = _mm256_loadu_ps(wn[o] + i);
    for (int r = 0; r < R; ++r) {
      const __m256 xv = _mm256_loadu_ps(x + r * ldx + i);
      for (int o = 0; o < O; ++o) acc[r][o] = _mm256_fmadd_ps(xv, wv[o], acc[r][o]);
    }
  }
  for (int r = 0; r < R; ++r) {
    for (int o = 0; o < O; ++o) {
      alignas(32) float lanes[kLanes];
      _mm256_store_ps(lanes, acc[r][o]);
      y[r * ldy + n0 + o] = Finish(lanes, Tail(x + r * ldx, wn[o], k8, k), bias, n0 + o);
    }
  }
}

template <int R>
__attribute__((target("avx2,fma"))) void RowGroup(const float* x, int64_t ldx, const float* w, int64_t k,
                                                  const float* bias, int64_t n_begin, int64_t n_end, float* y,
                                                  int64_t ldy) {
  int64_t n = n_begin;
  for (; n + kOutputs <= n_end; n += kOutputs) Block<R, kOutputs>(x, ldx, w, k, bias, n, y, ldy);
  for (; n < n_end; ++n) Block<R, 1>(x, ldx, w, k, bias, n, y, ldy);
}

__attribute__((target("avx2,fma"))) void VectorGemm(const float* x, int64_t ldx, int64_t rows, const float* w,
                                                    int64_t k, const float* bias, int64_t n_begin, int64_t n_end,
                                                    float* y, int64_t ldy) {
  // Column blocks outermost so that a block of weights read from memory is reused from cache by
  // every row group.
  constexpr int64_t kColumnBlock = 64;
  for (int64_t nb = n_begin; nb < n_end; nb += kColumnBlock) {
    const int64_t ne = nb + kColumnBlock < n_end ? nb + kColumnBlock : n_end;
    int64_t r = 0;
    for (; r + kRows <= rows; r += kRows) RowGroup<kRows>(x + r * ldx, ldx, w, k, bias, nb, ne, y + r * ldy, ldy);
    if (rows - r == 2) RowGroup<2>(x + r * ldx, ldx, w, k, bias, nb, ne, y + r * ldy, ldy);
    if (rows - r == 1) RowGroup<1>(x + r * ldx, ldx, w, k, bias, nb, ne, y + r * ldy, ldy);
  }
}

bool HasAvx2Fma() {
  static const bool has = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  return has;
}

}  // namespace

bool SkinnyGemmIsVectorized() { return HasAvx2Fma(); }

void SkinnyGemm(const float* x, int64_t ldx, int64_t rows, const float* w, int64_t k, const float* bias,
                int64_t n_begin, int64_t n_end, float* y, int64_t ldy) {
  if (HasAvx2Fma()) {
    VectorGemm(x, ldx, rows, w, k, bias, n_begin, n_end, y, ldy);
  } else {
    PortableGemm(x, ldx, rows, w, k, bias, n_begin, n_end, y, ldy);
  }
}

}  // namespace bailando::model
