// Row-count-independent small-row GEMM: an AVX-512 kernel (4 rows x 6 outputs per register
// block, 16 lanes), an AVX2/FMA kernel (3 rows x 4 outputs, 8 lanes) and a portable fallback with
// the AVX2 kernel's accumulation order.
#include "core/model/skinny_gemm.h"

#include <immintrin.h>

#include <cmath>
#include <cstdlib>
#include <string>

namespace bailando::model {
namespace {

constexpr int kLanes = 8;    // partial sums per output: lane l holds k = l, l + 8, l + 16, ...
constexpr int kOutputs = 4;  // outputs per register block
constexpr int kRows = 3;     // rows per register block (3 = one new time step's tokens)

// The fixed reduction of the 8 lane sums, the scalar tail (k beyond the last full 8) and bias.
inline float Finish(const float lanes[kLanes], float tail, const float* bias, int64_t n) {
  float s = ((lanes[0] + lanes[4]) + (lanes[2] + lanes[6])) +
            ((lanes[1] + lanes[5]) + (lanes[3] + lanes[7]));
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

void PortableGemm(const float* x, int64_t ldx, int64_t rows, const float* w, int64_t k,
                  const float* bias, int64_t n_begin, int64_t n_end, float* y, int64_t ldy) {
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
__attribute__((target("avx2,fma"))) inline void Block(const float* x, int64_t ldx, const float* w,
                                                      int64_t k, const float* bias, int64_t n0,
                                                      float* y, int64_t ldy) {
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
__attribute__((target("avx2,fma"))) void RowGroup(const float* x, int64_t ldx, const float* w,
                                                  int64_t k, const float* bias, int64_t n_begin,
                                                  int64_t n_end, float* y, int64_t ldy) {
  int64_t n = n_begin;
  for (; n + kOutputs <= n_end; n += kOutputs) Block<R, kOutputs>(x, ldx, w, k, bias, n, y, ldy);
  for (; n < n_end; ++n) Block<R, 1>(x, ldx, w, k, bias, n, y, ldy);
}

__attribute__((target("avx2,fma"))) void VectorGemm(const float* x, int64_t ldx, int64_t rows,
                                                    const float* w, int64_t k, const float* bias,
                                                    int64_t n_begin, int64_t n_end, float* y,
                                                    int64_t ldy) {
  // Column blocks outermost so that a block of weights read from memory is reused from cache by
  // every row group.
  constexpr int64_t kColumnBlock = 64;
  for (int64_t nb = n_begin; nb < n_end; nb += kColumnBlock) {
    const int64_t ne = nb + kColumnBlock < n_end ? nb + kColumnBlock : n_end;
    int64_t r = 0;
    for (; r + kRows <= rows; r += kRows)
      RowGroup<kRows>(x + r * ldx, ldx, w, k, bias, nb, ne, y + r * ldy, ldy);
    if (rows - r == 2) RowGroup<2>(x + r * ldx, ldx, w, k, bias, nb, ne, y + r * ldy, ldy);
    if (rows - r == 1) RowGroup<1>(x + r * ldx, ldx, w, k, bias, nb, ne, y + r * ldy, ldy);
  }
}

// AVX-512: 16 lanes per output (lane l holds k = l, l + 16, ...), 4 rows x 6 outputs per block.
// A different (fixed) accumulation order from the 8-lane kernels, so its bits differ from theirs.
constexpr int kLanes512 = 16;

inline float Finish512(const float lanes[kLanes512], float tail, const float* bias, int64_t n) {
  float pairs[kLanes];
  for (int l = 0; l < kLanes; ++l) pairs[l] = lanes[l] + lanes[l + kLanes];
  return Finish(pairs, tail, bias, n);
}

template <int R, int O>
__attribute__((target("avx512f"))) inline void Block512(const float* x, int64_t ldx, const float* w,
                                                        int64_t k, const float* bias, int64_t n0,
                                                        float* y, int64_t ldy) {
  const int64_t k16 = k / kLanes512 * kLanes512;
  __m512 acc[R][O];
  for (int r = 0; r < R; ++r) {
    for (int o = 0; o < O; ++o) acc[r][o] = _mm512_setzero_ps();
  }
  const float* wn[O];
  for (int o = 0; o < O; ++o) wn[o] = w + (n0 + o) * k;
  for (int64_t i = 0; i < k16; i += kLanes512) {
    __m512 wv[O];
    for (int o = 0; o < O; ++o) wv[o] = _mm512_loadu_ps(wn[o] + i);
    for (int r = 0; r < R; ++r) {
      const __m512 xv = _mm512_loadu_ps(x + r * ldx + i);
      for (int o = 0; o < O; ++o) acc[r][o] = _mm512_fmadd_ps(xv, wv[o], acc[r][o]);
    }
  }
  for (int r = 0; r < R; ++r) {
    for (int o = 0; o < O; ++o) {
      alignas(64) float lanes[kLanes512];
      _mm512_store_ps(lanes, acc[r][o]);
      y[r * ldy + n0 + o] = Finish512(lanes, Tail(x + r * ldx, wn[o], k16, k), bias, n0 + o);
    }
  }
}

template <int R>
__attribute__((target("avx512f"))) void RowGroup512(const float* x, int64_t ldx, const float* w,
                                                    int64_t k, const float* bias, int64_t n_begin,
                                                    int64_t n_end, float* y, int64_t ldy) {
  int64_t n = n_begin;
  for (; n + 6 <= n_end; n += 6) Block512<R, 6>(x, ldx, w, k, bias, n, y, ldy);
  for (; n + 2 <= n_end; n += 2) Block512<R, 2>(x, ldx, w, k, bias, n, y, ldy);
  for (; n < n_end; ++n) Block512<R, 1>(x, ldx, w, k, bias, n, y, ldy);
}

__attribute__((target("avx512f"))) void VectorGemm512(const float* x, int64_t ldx, int64_t rows,
                                                      const float* w, int64_t k, const float* bias,
                                                      int64_t n_begin, int64_t n_end, float* y,
                                                      int64_t ldy) {
  constexpr int64_t kColumnBlock = 48;
  for (int64_t nb = n_begin; nb < n_end; nb += kColumnBlock) {
    const int64_t ne = nb + kColumnBlock < n_end ? nb + kColumnBlock : n_end;
    int64_t r = 0;
    for (; r + 4 <= rows; r += 4)
      RowGroup512<4>(x + r * ldx, ldx, w, k, bias, nb, ne, y + r * ldy, ldy);
    switch (rows - r) {
      case 3:
        RowGroup512<3>(x + r * ldx, ldx, w, k, bias, nb, ne, y + r * ldy, ldy);
        break;
      case 2:
        RowGroup512<2>(x + r * ldx, ldx, w, k, bias, nb, ne, y + r * ldy, ldy);
        break;
      case 1:
        RowGroup512<1>(x + r * ldx, ldx, w, k, bias, nb, ne, y + r * ldy, ldy);
        break;
      default:
        break;
    }
  }
}

enum class Isa { kPortable, kAvx2, kAvx512 };

// The best kernel the CPU runs, unless BAILANDO_SKINNY_ISA (avx512 | avx2 | portable) asks for a
// lesser one (for comparisons; results differ in the last bits between avx512 and the others).
Isa SelectedIsa() {
  static const Isa isa = [] {
    const bool avx2 = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
    const bool avx512 = avx2 && __builtin_cpu_supports("avx512f");
    const char* request = std::getenv("BAILANDO_SKINNY_ISA");
    const std::string want = request ? request : "";
    if (want == "portable") return Isa::kPortable;
    if (want == "avx2") return avx2 ? Isa::kAvx2 : Isa::kPortable;
    return avx512 ? Isa::kAvx512 : avx2 ? Isa::kAvx2 : Isa::kPortable;
  }();
  return isa;
}

}  // namespace

const char* SkinnyGemmIsa() {
  switch (SelectedIsa()) {
    case Isa::kAvx512:
      return "avx512";
    case Isa::kAvx2:
      return "avx2";
    default:
      return "portable";
  }
}

void SkinnyGemm(const float* x, int64_t ldx, int64_t rows, const float* w, int64_t k,
                const float* bias, int64_t n_begin, int64_t n_end, float* y, int64_t ldy) {
  switch (SelectedIsa()) {
    case Isa::kAvx512:
      VectorGemm512(x, ldx, rows, w, k, bias, n_begin, n_end, y, ldy);
      break;
    case Isa::kAvx2:
      VectorGemm(x, ldx, rows, w, k, bias, n_begin, n_end, y, ldy);
      break;
    default:
      PortableGemm(x, ldx, rows, w, k, bias, n_begin, n_end, y, ldy);
      break;
  }
}

}  // namespace bailando::model
