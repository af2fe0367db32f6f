// bf16 (AVX512-BF16) and int8 (AVX512-VNNI, or portable) kernels of low_precision_gemm.h.
// Register blocks of 4 rows x 6 outputs, one 512-bit accumulator each, over the padded depth;
// every output's accumulation order depends only on K.
#include "core/model/low_precision_gemm.h"

// GCC 12's _mm512_reduce_* use an "undefined" register that -Wuninitialized flags inside the
// header (a false positive): silenced for the header's lines only.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wuninitialized"
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#include <immintrin.h>
#pragma GCC diagnostic pop

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <new>
#include <type_traits>

namespace bailando::model {
namespace {

constexpr int64_t kAlignment = 64;  // bytes: one cache line, one 512-bit load
constexpr int64_t kBf16Chunk = 32;  // bf16 values per 512-bit register
constexpr int64_t kInt8Chunk = 64;  // int8 values per 512-bit register
constexpr int kBlockRows = 4;
constexpr int kBlockOutputs = 6;  // 4 x 6 accumulators + 6 weight registers + 1 input fit in 32
// Outputs per column block: the block's weights stay in L2 while every row group reads them.
constexpr int64_t kColumnBlock = 48;
constexpr float kInt8Max = 127.0f;   // weights: symmetric range [-127, 127]
constexpr float kUint8Max = 255.0f;  // inputs: [0, 255] (vpdpbusd multiplies u8 x s8)

// An array of `count` T on a 64-byte boundary, zero-filled, with `free` as its deleter.
template <typename T>
std::shared_ptr<T> AlignedArray(int64_t count) {
  const size_t bytes = static_cast<size_t>(
      (std::max<int64_t>(count, 1) * static_cast<int64_t>(sizeof(T)) + kAlignment - 1) /
      kAlignment * kAlignment);
  void* p = std::aligned_alloc(kAlignment, bytes);
  if (p == nullptr) throw std::bad_alloc();
  std::memset(p, 0, bytes);
  return std::shared_ptr<T>(static_cast<T*>(p), [](T* q) { std::free(q); });
}

// float32 -> bfloat16 bits, round to nearest even (NaN stays a quiet NaN).
uint16_t ToBf16(float value) {
  uint32_t bits;
  std::memcpy(&bits, &value, sizeof(bits));
  if (std::isnan(value)) return 0x7fc0;
  bits += 0x7fff + ((bits >> 16) & 1);
  return static_cast<uint16_t>(bits >> 16);
}

// Symmetric int8 quantisation of one weight row: the scale, and the multiplier values are scaled
// by.
struct RowScale {
  float scale;       // value ~ scale * q
  float multiplier;  // q = round(value * multiplier)
};
RowScale ScaleFor(float max_abs) {
  if (max_abs == 0.0f) return {0.0f, 0.0f};
  return {max_abs / kInt8Max, kInt8Max / max_abs};
}
int32_t Quantise(float value, float multiplier) {
  const float q = std::nearbyint(value * multiplier);  // round to nearest even, as cvtps2dq
  return static_cast<int32_t>(std::clamp(q, -kInt8Max, kInt8Max));
}

// Asymmetric uint8 quantisation of one input row over [min(x, 0), max(x, 0)] (so that zero is
// exact): q = round(x * multiplier) + zero_point in [0, 255], x ~ scale * (q - zero_point). The
// whole 256 levels cover the row's own range: the GELU outputs the MLP's second layer reads
// (>= -0.17) get twice the resolution a symmetric scale would give them.
struct InputQuantisation {
  float scale;
  float multiplier;
  int32_t zero_point;
};
InputQuantisation InputQuantisationFor(float min_value, float max_value) {
  const float low = std::min(min_value, 0.0f), high = std::max(max_value, 0.0f);
  if (high - low == 0.0f) return {0.0f, 0.0f, 0};
  const float multiplier = kUint8Max / (high - low);
  const float zero_point = std::clamp(std::nearbyint(-low * multiplier), 0.0f, kUint8Max);
  return {(high - low) / kUint8Max, multiplier, static_cast<int32_t>(zero_point)};
}
uint8_t QuantiseInput(float value, const InputQuantisation& q) {
  const float level = std::nearbyint(value * q.multiplier) + static_cast<float>(q.zero_point);
  return static_cast<uint8_t>(std::clamp(level, 0.0f, kUint8Max));
}

// ---- bf16 ----

__attribute__((target("avx512f,avx512bw,avx512bf16"))) void ConvertRowBf16(const float* x,
                                                                           int64_t k,
                                                                           uint16_t* out) {
  int64_t i = 0;
  for (; i + kBf16Chunk <= k; i += kBf16Chunk) {
    const __m512bh v = _mm512_cvtne2ps_pbh(_mm512_loadu_ps(x + i + 16), _mm512_loadu_ps(x + i));
    _mm512_storeu_si512(out + i, (__m512i)v);
  }
  for (; i < k; ++i) out[i] = ToBf16(x[i]);
}

template <int R, int O>
__attribute__((target("avx512f,avx512bw,avx512bf16"))) inline void BlockBf16(
    const uint16_t* x, const uint16_t* w, int64_t kp, const float* bias, int64_t n0, float* y,
    int64_t ldy) {
  __m512 acc[R][O];
  for (int r = 0; r < R; ++r) {
    for (int o = 0; o < O; ++o) acc[r][o] = _mm512_setzero_ps();
  }
  for (int64_t i = 0; i < kp; i += kBf16Chunk) {
    __m512bh wv[O];
    for (int o = 0; o < O; ++o) wv[o] = (__m512bh)_mm512_load_si512(w + (n0 + o) * kp + i);
    for (int r = 0; r < R; ++r) {
      const __m512bh xv = (__m512bh)_mm512_load_si512(x + r * kp + i);
      for (int o = 0; o < O; ++o) acc[r][o] = _mm512_dpbf16_ps(acc[r][o], xv, wv[o]);
    }
  }
  for (int r = 0; r < R; ++r) {
    for (int o = 0; o < O; ++o) {
      const float sum = _mm512_reduce_add_ps(acc[r][o]);
      y[r * ldy + n0 + o] = bias != nullptr ? sum + bias[n0 + o] : sum;
    }
  }
}

// ---- int8 ----

void ConvertRowInt8Portable(const float* x, int64_t k, uint8_t* out, float* scale,
                            int32_t* zero_point) {
  float min_value = 0.0f, max_value = 0.0f;
  for (int64_t i = 0; i < k; ++i) {
    min_value = std::min(min_value, x[i]);
    max_value = std::max(max_value, x[i]);
  }
  const InputQuantisation q = InputQuantisationFor(min_value, max_value);
  for (int64_t i = 0; i < k; ++i) out[i] = QuantiseInput(x[i], q);
  *scale = q.scale;
  *zero_point = q.zero_point;
}

__attribute__((target("avx512f,avx512bw"))) void ConvertRowInt8Avx512(const float* x, int64_t k,
                                                                      uint8_t* out, float* scale,
                                                                      int32_t* zero_point) {
  constexpr int64_t kLanes = 16;
  const int64_t k16 = k / kLanes * kLanes;
  __m512 min_v = _mm512_setzero_ps(), max_v = _mm512_setzero_ps();
  for (int64_t i = 0; i < k16; i += kLanes) {
    const __m512 v = _mm512_loadu_ps(x + i);
    min_v = _mm512_min_ps(min_v, v);
    max_v = _mm512_max_ps(max_v, v);
  }
  // A minimum or maximum is exact in any order: the same as the portable loop's.
  float min_value = _mm512_reduce_min_ps(min_v), max_value = _mm512_reduce_max_ps(max_v);
  for (int64_t i = k16; i < k; ++i) {
    min_value = std::min(min_value, x[i]);
    max_value = std::max(max_value, x[i]);
  }
  const InputQuantisation q = InputQuantisationFor(min_value, max_value);
  const __m512 multiplier = _mm512_set1_ps(q.multiplier);
  const __m512i zero = _mm512_setzero_si512();
  const __m512i top = _mm512_set1_epi32(static_cast<int32_t>(kUint8Max));
  const __m512i offset = _mm512_set1_epi32(q.zero_point);
  for (int64_t i = 0; i < k16; i += kLanes) {
    // cvtps2dq rounds to nearest even (the default MXCSR mode), as std::nearbyint does.
    __m512i level = _mm512_cvtps_epi32(_mm512_mul_ps(_mm512_loadu_ps(x + i), multiplier));
    level = _mm512_min_epi32(_mm512_max_epi32(_mm512_add_epi32(level, offset), zero), top);
    _mm_storeu_si128(reinterpret_cast<__m128i*>(out + i), _mm512_cvtepi32_epi8(level));
  }
  for (int64_t i = k16; i < k; ++i) out[i] = QuantiseInput(x[i], q);
  *scale = q.scale;
  *zero_point = q.zero_point;
}

// The int32 dot product of an input row (uint8 with its zero point z) and a weight row, made
// exact again by removing the zero point's share: sum q_x q_w - z sum q_w = sum (q_x - z) q_w.
inline float DequantisedInt8(int32_t dot_with_zero_point, int32_t zero_point, int32_t column_sum,
                             float input_scale, float weight_scale, const float* bias, int64_t n) {
  const int32_t dot = dot_with_zero_point - zero_point * column_sum;
  // One explicit fused multiply-add, the same in every kernel and every register block.
  return std::fma(static_cast<float>(dot), input_scale * weight_scale,
                  bias != nullptr ? bias[n] : 0.0f);
}

template <int R, int O>
__attribute__((target("avx512f,avx512bw,avx512vnni"))) inline void BlockInt8(
    const uint8_t* x, const float* x_scale, const int32_t* x_zero, const int8_t* w,
    const float* w_scale, const int32_t* column_sum, int64_t kp, const float* bias, int64_t n0,
    float* y, int64_t ldy) {
  __m512i acc[R][O];
  for (int r = 0; r < R; ++r) {
    for (int o = 0; o < O; ++o) acc[r][o] = _mm512_setzero_si512();
  }
  for (int64_t i = 0; i < kp; i += kInt8Chunk) {
    __m512i wv[O];
    for (int o = 0; o < O; ++o) wv[o] = _mm512_load_si512(w + (n0 + o) * kp + i);
    for (int r = 0; r < R; ++r) {
      const __m512i xv = _mm512_load_si512(x + r * kp + i);
      for (int o = 0; o < O; ++o) acc[r][o] = _mm512_dpbusd_epi32(acc[r][o], xv, wv[o]);
    }
  }
  for (int r = 0; r < R; ++r) {
    for (int o = 0; o < O; ++o) {
      const int64_t n = n0 + o;
      y[r * ldy + n] = DequantisedInt8(_mm512_reduce_add_epi32(acc[r][o]), x_zero[r], column_sum[n],
                                       x_scale[r], w_scale[n], bias, n);
    }
  }
}

void PortableInt8(const uint8_t* x, const float* x_scale, const int32_t* x_zero, int64_t rows,
                  const int8_t* w, const float* w_scale, const int32_t* column_sum, int64_t kp,
                  const float* bias, int64_t n_begin, int64_t n_end, float* y, int64_t ldy) {
  for (int64_t r = 0; r < rows; ++r) {
    for (int64_t n = n_begin; n < n_end; ++n) {
      int32_t dot = 0;
      for (int64_t i = 0; i < kp; ++i) {
        dot += static_cast<int32_t>(x[r * kp + i]) * static_cast<int32_t>(w[n * kp + i]);
      }
      y[r * ldy + n] =
          DequantisedInt8(dot, x_zero[r], column_sum[n], x_scale[r], w_scale[n], bias, n);
    }
  }
}

// Runs block<R, O>(row offset, n0) over [n_begin, n_end) x rows: column blocks outermost so a
// block's weights are read from memory once, then groups of 4 rows, then 6 / 2 / 1 outputs.
template <template <int, int> class Kernel, typename... Args>
void ForBlocks(int64_t rows, int64_t n_begin, int64_t n_end, const Args&... args) {
  for (int64_t nb = n_begin; nb < n_end; nb += kColumnBlock) {
    const int64_t ne = std::min(nb + kColumnBlock, n_end);
    for (int64_t r = 0; r < rows; r += kBlockRows) {
      const int64_t rc = std::min<int64_t>(kBlockRows, rows - r);
      auto group = [&](auto rows_tag) {
        constexpr int RC = decltype(rows_tag)::value;
        int64_t n = nb;
        for (; n + kBlockOutputs <= ne; n += kBlockOutputs) {
          Kernel<RC, kBlockOutputs>::Run(r, n, args...);
        }
        for (; n + 2 <= ne; n += 2) Kernel<RC, 2>::Run(r, n, args...);
        for (; n < ne; ++n) Kernel<RC, 1>::Run(r, n, args...);
      };
      switch (rc) {
        case 4:
          group(std::integral_constant<int, 4>());
          break;
        case 3:
          group(std::integral_constant<int, 3>());
          break;
        case 2:
          group(std::integral_constant<int, 2>());
          break;
        default:
          group(std::integral_constant<int, 1>());
          break;
      }
    }
  }
}

// The operands of one PackedGemm call, as the block kernels want them.
struct GemmOperands {
  const PackedActivations* x;
  const PackedWeights* w;
  const float* bias;
  float* y;
  int64_t ldy;
};

template <int R, int O>
struct Bf16Kernel {
  static void Run(int64_t r, int64_t n0, const GemmOperands& op) {
    const int64_t kp = op.w->padded_k;
    const auto* x = static_cast<const uint16_t*>(op.x->values.get()) + r * kp;
    const auto* w = static_cast<const uint16_t*>(op.w->values.get()) + op.w->first_row * kp;
    BlockBf16<R, O>(x, w, kp, op.bias, n0, op.y + r * op.ldy, op.ldy);
  }
};

template <int R, int O>
struct Int8Kernel {
  static void Run(int64_t r, int64_t n0, const GemmOperands& op) {
    const int64_t kp = op.w->padded_k;
    const auto* x = static_cast<const uint8_t*>(op.x->values.get()) + r * kp;
    const auto* w = static_cast<const int8_t*>(op.w->values.get()) + op.w->first_row * kp;
    BlockInt8<R, O>(x, op.x->scales.get() + r, op.x->zero_points.get() + r, w,
                    op.w->scales.get() + op.w->first_row, op.w->column_sums.get() + op.w->first_row,
                    kp, op.bias, n0, op.y + r * op.ldy, op.ldy);
  }
};

}  // namespace

int64_t PaddedDepth(int64_t k, Precision precision) {
  const int64_t chunk = precision == Precision::kInt8 ? kInt8Chunk : kBf16Chunk;
  return (k + chunk - 1) / chunk * chunk;
}

const char* Int8GemmKernel() { return CpuHasVnni() ? "avx512-vnni" : "portable"; }

PackedWeights PackedWeights::Pack(const float* weight, int64_t n, int64_t k, Precision precision) {
  PackedWeights packed;
  packed.precision = precision;
  packed.n = n;
  packed.k = k;
  packed.padded_k = PaddedDepth(k, precision);
  const int64_t kp = packed.padded_k;
  if (precision == Precision::kBf16) {
    std::shared_ptr<uint16_t> values = AlignedArray<uint16_t>(n * kp);
    for (int64_t row = 0; row < n; ++row) {
      for (int64_t i = 0; i < k; ++i) values.get()[row * kp + i] = ToBf16(weight[row * k + i]);
    }
    packed.values = values;
  } else if (precision == Precision::kInt8) {
    std::shared_ptr<int8_t> values = AlignedArray<int8_t>(n * kp);
    packed.scales = AlignedArray<float>(n);
    packed.column_sums = AlignedArray<int32_t>(n);
    for (int64_t row = 0; row < n; ++row) {
      const float* w = weight + row * k;
      float max_abs = 0.0f;
      for (int64_t i = 0; i < k; ++i) max_abs = std::max(max_abs, std::fabs(w[i]));
      const RowScale s = ScaleFor(max_abs);
      int32_t sum = 0;
      for (int64_t i = 0; i < k; ++i) {
        const int32_t q = Quantise(w[i], s.multiplier);
        values.get()[row * kp + i] = static_cast<int8_t>(q);
        sum += q;
      }
      packed.scales.get()[row] = s.scale;
      packed.column_sums.get()[row] = sum;
    }
    packed.values = values;
  }
  return packed;
}

PackedWeights PackedWeights::Rows(int64_t begin, int64_t count) const {
  PackedWeights part = *this;
  part.first_row = first_row + begin;
  part.n = count;
  return part;
}

int64_t PackedWeights::bytes() const {
  const int64_t value_bytes = precision == Precision::kBf16 ? 2 : 1;
  const int64_t per_row = padded_k * value_bytes +
                          (precision == Precision::kInt8 ? sizeof(float) + sizeof(int32_t) : 0);
  return n * per_row;
}

PackedActivations PackActivations(const float* x, int64_t ldx, int64_t rows, int64_t k,
                                  int64_t padded_k, Precision precision) {
  PackedActivations packed;
  packed.precision = precision;
  packed.rows = rows;
  packed.padded_k = padded_k;
  if (precision == Precision::kBf16) {
    std::shared_ptr<uint16_t> values = AlignedArray<uint16_t>(rows * padded_k);  // padding: +0
    for (int64_t r = 0; r < rows; ++r) ConvertRowBf16(x + r * ldx, k, values.get() + r * padded_k);
    packed.values = values;
  } else if (precision == Precision::kInt8) {
    std::shared_ptr<uint8_t> values = AlignedArray<uint8_t>(rows * padded_k);
    packed.scales = AlignedArray<float>(rows);
    packed.zero_points = AlignedArray<int32_t>(rows);
    const bool avx512 = __builtin_cpu_supports("avx512bw");
    for (int64_t r = 0; r < rows; ++r) {
      uint8_t* out = values.get() + r * padded_k;
      if (avx512) {
        ConvertRowInt8Avx512(x + r * ldx, k, out, packed.scales.get() + r,
                             packed.zero_points.get() + r);
      } else {
        ConvertRowInt8Portable(x + r * ldx, k, out, packed.scales.get() + r,
                               packed.zero_points.get() + r);
      }
      // The padding (left 0) meets zero weights.
    }
    packed.values = values;
  }
  return packed;
}

void PackedGemm(const PackedActivations& x, const PackedWeights& w, const float* bias,
                int64_t n_begin, int64_t n_end, float* y, int64_t ldy) {
  const GemmOperands op{&x, &w, bias, y, ldy};
  if (w.precision == Precision::kBf16) {
    ForBlocks<Bf16Kernel>(x.rows, n_begin, n_end, op);
  } else if (CpuHasVnni()) {
    ForBlocks<Int8Kernel>(x.rows, n_begin, n_end, op);
  } else {
    const int64_t kp = w.padded_k;
    PortableInt8(static_cast<const uint8_t*>(x.values.get()), x.scales.get(), x.zero_points.get(),
                 x.rows, static_cast<const int8_t*>(w.values.get()) + w.first_row * kp,
                 w.scales.get() + w.first_row, w.column_sums.get() + w.first_row, kp, bias, n_begin,
                 n_end, y, ldy);
  }
}

}  // namespace bailando::model
