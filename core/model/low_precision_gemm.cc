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
#include <stdexcept>
#include <type_traits>

namespace bailando::model {
namespace {

constexpr int64_t kAlignment = 64;  // bytes: one cache line, one 512-bit load
// Weights are stored in panels of kPanel outputs: for each group of kGroup consecutive k (2 bf16
// or 4 int8 values = one 32-bit lane), the 16 outputs' groups side by side (64 bytes). One
// vdpbf16ps / vpdpbusd then adds a broadcast input group times 16 outputs' weights, each lane
// accumulating one output over k in order: no horizontal sums, and an output's arithmetic is the
// same whichever block computes it.
constexpr int64_t kPanel = 16;
constexpr int64_t kBf16Group = 2;
constexpr int64_t kInt8Group = 4;
constexpr int64_t kGroupBytes = 4;  // one 32-bit lane: a group of either kind
constexpr int64_t kPanelGroupBytes = kPanel * kGroupBytes;  // one group of a panel: 64 bytes
// 4 rows x 4 panels = 16 accumulators (6 rows measured 2x slower for int8).
constexpr int kBlockRows = 4;
constexpr int kBlockPanels = 4;      // 64 outputs; at k = 768 their bf16 panels (96 KiB) stay in L2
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
  // Round to nearest even, as cvtps2dq and std::nearbyint: adding 1.5 * 2^23 leaves no fraction
  // bits for |x| < 2^22 (here |x| <= 127), and subtracting it back is exact. Inline, unlike the
  // library call. Needs -ffp-contract=off (set for this file): a fused multiply-add would round
  // once instead of twice.
  constexpr float kRoundingShift = 12582912.0f;  // 1.5 * 2^23
  const float q = (value * multiplier + kRoundingShift) - kRoundingShift;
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
  constexpr int64_t kConverted = 32;  // floats per vcvtne2ps2bf16
  int64_t i = 0;
  for (; i + kConverted <= k; i += kConverted) {
    const __m512bh v = _mm512_cvtne2ps_pbh(_mm512_loadu_ps(x + i + 16), _mm512_loadu_ps(x + i));
    _mm512_storeu_si512(out + i, (__m512i)v);
  }
  for (; i < k; ++i) out[i] = ToBf16(x[i]);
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

// Input group g of row r as one 32-bit lane value, for broadcasting.
inline int32_t InputGroup(const void* row, int64_t byte_offset) {
  int32_t bits;
  std::memcpy(&bits, static_cast<const uint8_t*>(row) + byte_offset, sizeof(bits));
  return bits;
}

// What a block kernel needs: inputs, the weights' first panel, outputs.
struct BlockArgs {
  const uint8_t* x;       // row 0 of the block
  int64_t x_row_bytes;    // padded_k * value size
  const uint8_t* w;       // the block's first panel
  int64_t panel_bytes;    // padded_k * kPanel * value size
  int64_t groups;         // padded_k / group
  const float* bias;      // indexed by the block's output 0.., or null
  const float* x_scale;   // int8: per block row
  const int32_t* x_zero;  // int8: per block row
  const float* w_scale;   // int8: per block output
  const int32_t* w_sum;   // int8: per block output
  float* y;               // output (row 0, output 0) of the block
  int64_t ldy;
  int64_t outputs;  // valid outputs in the block (the last panel may be partial)
};

inline __mmask16 PanelMask(int64_t outputs, int p) {
  const int64_t valid = std::clamp<int64_t>(outputs - p * kPanel, 0, kPanel);
  return static_cast<__mmask16>((1u << valid) - 1u);
}

template <int R, int P>
__attribute__((target("avx512f,avx512bw,avx512bf16"))) void BlockBf16(const BlockArgs& a) {
  __m512 acc[R][P];
  for (int r = 0; r < R; ++r) {
    for (int p = 0; p < P; ++p) acc[r][p] = _mm512_setzero_ps();
  }
  for (int64_t g = 0; g < a.groups; ++g) {
    __m512bh wv[P];
    for (int p = 0; p < P; ++p) {
      wv[p] = (__m512bh)_mm512_load_si512(a.w + p * a.panel_bytes + g * kPanelGroupBytes);
    }
    for (int r = 0; r < R; ++r) {
      const __m512bh xv =
          (__m512bh)_mm512_set1_epi32(InputGroup(a.x + r * a.x_row_bytes, g * kGroupBytes));
      for (int p = 0; p < P; ++p) acc[r][p] = _mm512_dpbf16_ps(acc[r][p], xv, wv[p]);
    }
  }
  for (int p = 0; p < P; ++p) {
    const __mmask16 mask = PanelMask(a.outputs, p);
    const __m512 bias =
        a.bias != nullptr ? _mm512_maskz_loadu_ps(mask, a.bias + p * kPanel) : _mm512_setzero_ps();
    for (int r = 0; r < R; ++r) {
      const __m512 v = a.bias != nullptr ? _mm512_add_ps(acc[r][p], bias) : acc[r][p];
      _mm512_mask_storeu_ps(a.y + r * a.ldy + p * kPanel, mask, v);
    }
  }
}

// y = float(dot - z * sum_k q_w) * (scale_x * scale_w) + b with one rounding for the last step:
// the same operations, element by element, as PortableInt8's.
template <int R, int P>
__attribute__((target("avx512f,avx512bw,avx512vnni"))) void BlockInt8(const BlockArgs& a) {
  __m512i acc[R][P];
  for (int r = 0; r < R; ++r) {
    for (int p = 0; p < P; ++p) acc[r][p] = _mm512_setzero_si512();
  }
  for (int64_t g = 0; g < a.groups; ++g) {
    __m512i wv[P];
    for (int p = 0; p < P; ++p)
      wv[p] = _mm512_load_si512(a.w + p * a.panel_bytes + g * kPanelGroupBytes);
    for (int r = 0; r < R; ++r) {
      const __m512i xv = _mm512_set1_epi32(InputGroup(a.x + r * a.x_row_bytes, g * kGroupBytes));
      for (int p = 0; p < P; ++p) acc[r][p] = _mm512_dpbusd_epi32(acc[r][p], xv, wv[p]);
    }
  }
  for (int p = 0; p < P; ++p) {
    const __mmask16 mask = PanelMask(a.outputs, p);
    const __m512 bias =
        a.bias != nullptr ? _mm512_maskz_loadu_ps(mask, a.bias + p * kPanel) : _mm512_setzero_ps();
    const __m512 w_scale = _mm512_maskz_loadu_ps(mask, a.w_scale + p * kPanel);
    const __m512i w_sum = _mm512_maskz_loadu_epi32(mask, a.w_sum + p * kPanel);
    for (int r = 0; r < R; ++r) {
      const __m512i dot =
          _mm512_sub_epi32(acc[r][p], _mm512_mullo_epi32(_mm512_set1_epi32(a.x_zero[r]), w_sum));
      const __m512 scale = _mm512_mul_ps(_mm512_set1_ps(a.x_scale[r]), w_scale);
      _mm512_mask_storeu_ps(a.y + r * a.ldy + p * kPanel, mask,
                            _mm512_fmadd_ps(_mm512_cvtepi32_ps(dot), scale, bias));
    }
  }
}

// The int8 product without VNNI: exact int32 sums, then BlockInt8's epilogue in scalar form.
void PortableInt8(const BlockArgs& a, int64_t rows) {
  for (int64_t r = 0; r < rows; ++r) {
    const uint8_t* x = a.x + r * a.x_row_bytes;
    for (int64_t n = 0; n < a.outputs; ++n) {
      const int8_t* panel = reinterpret_cast<const int8_t*>(a.w + (n / kPanel) * a.panel_bytes);
      const int64_t lane = n % kPanel;
      int32_t dot = 0;
      for (int64_t g = 0; g < a.groups; ++g) {
        for (int64_t j = 0; j < kInt8Group; ++j) {
          dot += static_cast<int32_t>(x[g * kInt8Group + j]) *
                 static_cast<int32_t>(panel[(g * kPanel + lane) * kInt8Group + j]);
        }
      }
      dot -= a.x_zero[r] * a.w_sum[n];
      a.y[r * a.ldy + n] = std::fma(static_cast<float>(dot), a.x_scale[r] * a.w_scale[n],
                                    a.bias != nullptr ? a.bias[n] : 0.0f);
    }
  }
}

// Calls Block<R, P>(args) for R = rows (1..kBlockRows), P = panels (1..kBlockPanels).
template <template <int, int> class Block, int R = kBlockRows>
void DispatchRows(int rows, int panels, const BlockArgs& args) {
  if constexpr (R > 0) {
    if (rows == R) {
      switch (panels) {
        case 4:
          Block<R, 4>::Run(args);
          return;
        case 3:
          Block<R, 3>::Run(args);
          return;
        case 2:
          Block<R, 2>::Run(args);
          return;
        default:
          Block<R, 1>::Run(args);
          return;
      }
    }
    DispatchRows<Block, R - 1>(rows, panels, args);
  }
}
template <int R, int P>
struct Bf16Block {
  static void Run(const BlockArgs& a) { BlockBf16<R, P>(a); }
};
template <int R, int P>
struct Int8Block {
  static void Run(const BlockArgs& a) { BlockInt8<R, P>(a); }
};

// K padded to a whole group (2 bf16 or 4 int8 values); padding weights are 0.
int64_t PaddedDepth(int64_t k, Precision precision) {
  const int64_t group = precision == Precision::kInt8 ? kInt8Group : kBf16Group;
  return (k + group - 1) / group * group;
}

}  // namespace

const char* Int8GemmKernel() { return CpuHasVnni() ? "avx512-vnni" : "portable"; }

PackedWeights PackedWeights::Pack(const float* weight, int64_t n, int64_t k, Precision precision) {
  PackedWeights packed;
  packed.precision = precision;
  packed.n = n;
  packed.k = k;
  packed.padded_k = PaddedDepth(k, precision);
  const int64_t kp = packed.padded_k, panels = (n + kPanel - 1) / kPanel;
  // Panel-major: element (row, i) goes to panel row / 16, group i / G, lane row % 16, slot i % G,
  // so the output is written in order (each element once, the padding left 0) while 16 weight
  // rows are read side by side.
  auto fill = [&](auto* out, int64_t group, auto convert) {
    for (int64_t panel = 0; panel < panels; ++panel) {
      const int64_t lanes = std::min(kPanel, n - panel * kPanel);
      for (int64_t i0 = 0; i0 < k; i0 += group) {
        const int64_t slots = std::min(group, k - i0);
        for (int64_t lane = 0; lane < lanes; ++lane) {
          const int64_t row = panel * kPanel + lane;
          const float* w = weight + row * k + i0;
          auto* o = out + (panel * kp + i0) * kPanel + lane * group;
          for (int64_t slot = 0; slot < slots; ++slot) o[slot] = convert(row, w[slot]);
        }
      }
    }
  };
  if (precision == Precision::kBf16) {
    std::shared_ptr<uint16_t> values = AlignedArray<uint16_t>(panels * kPanel * kp);
    fill(values.get(), kBf16Group, [](int64_t, float v) { return ToBf16(v); });
    packed.values = values;
  } else if (precision == Precision::kInt8) {
    std::shared_ptr<int8_t> values = AlignedArray<int8_t>(panels * kPanel * kp);
    packed.scales = AlignedArray<float>(panels * kPanel);
    packed.column_sums = AlignedArray<int32_t>(panels * kPanel);
    std::vector<float> multiplier(static_cast<size_t>(n));
    for (int64_t row = 0; row < n; ++row) {
      const float* w = weight + row * k;
      float max_abs = 0.0f;
      for (int64_t i = 0; i < k; ++i) max_abs = std::max(max_abs, std::fabs(w[i]));
      const RowScale s = ScaleFor(max_abs);
      packed.scales.get()[row] = s.scale;
      multiplier[static_cast<size_t>(row)] = s.multiplier;
    }
    int32_t* sums = packed.column_sums.get();
    fill(values.get(), kInt8Group, [&](int64_t row, float v) {
      const int32_t q = Quantise(v, multiplier[static_cast<size_t>(row)]);
      sums[row] += q;
      return static_cast<int8_t>(q);
    });
    packed.values = values;
  }
  return packed;
}

PackedWeights PackedWeights::Rows(int64_t begin, int64_t count) const {
  if (begin % kPanel != 0) throw std::invalid_argument("PackedWeights::Rows: begin % 16 != 0");
  PackedWeights part = *this;
  part.first_row = first_row + begin;
  part.n = count;
  return part;
}

PackedActivations PackActivations(const float* x, int64_t ldx, int64_t rows, int64_t k,
                                  int64_t padded_k, Precision precision) {
  PackedActivations packed;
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
      uint8_t* out = values.get() + r * padded_k;  // the padding (left 0) meets zero weights
      if (avx512) {
        ConvertRowInt8Avx512(x + r * ldx, k, out, packed.scales.get() + r,
                             packed.zero_points.get() + r);
      } else {
        ConvertRowInt8Portable(x + r * ldx, k, out, packed.scales.get() + r,
                               packed.zero_points.get() + r);
      }
    }
    packed.values = values;
  }
  return packed;
}

void PackedGemm(const PackedActivations& x, const PackedWeights& w, const float* bias,
                int64_t n_begin, int64_t n_end, float* y, int64_t ldy) {
  if (n_begin >= n_end) return;
  if (n_begin % kPanel != 0) throw std::invalid_argument("PackedGemm: n_begin % 16 != 0");
  const bool int8 = w.precision == Precision::kInt8;
  const int64_t value_bytes = int8 ? 1 : 2;
  const int64_t group = int8 ? kInt8Group : kBf16Group;
  const int64_t panel_bytes = w.padded_k * kPanel * value_bytes;
  BlockArgs a{};
  a.x_row_bytes = w.padded_k * value_bytes;
  a.panel_bytes = panel_bytes;
  a.groups = w.padded_k / group;
  a.ldy = ldy;
  auto at_block = [&](int64_t r, int64_t n0, int64_t outputs) {
    const int64_t absolute = w.first_row + n0;
    a.x = static_cast<const uint8_t*>(x.values.get()) + r * a.x_row_bytes;
    a.w = static_cast<const uint8_t*>(w.values.get()) + (absolute / kPanel) * panel_bytes;
    a.bias = bias != nullptr ? bias + n0 : nullptr;
    if (int8) {
      a.x_scale = x.scales.get() + r;
      a.x_zero = x.zero_points.get() + r;
      a.w_scale = w.scales.get() + absolute;
      a.w_sum = w.column_sums.get() + absolute;
    }
    a.y = y + r * ldy + n0;
    a.outputs = outputs;
  };
  if (int8 && !CpuHasVnni()) {
    at_block(0, n_begin, n_end - n_begin);
    PortableInt8(a, x.rows);
    return;
  }
  const int64_t block_outputs = kBlockPanels * kPanel;
  for (int64_t n0 = n_begin; n0 < n_end; n0 += block_outputs) {
    const int64_t outputs = std::min(block_outputs, n_end - n0);
    const int panels = static_cast<int>((outputs + kPanel - 1) / kPanel);
    for (int64_t r = 0; r < x.rows; r += kBlockRows) {
      const int rows = static_cast<int>(std::min<int64_t>(kBlockRows, x.rows - r));
      at_block(r, n0, outputs);
      if (int8) {
        DispatchRows<Int8Block>(rows, panels, a);
      } else {
        DispatchRows<Bf16Block>(rows, panels, a);
      }
    }
  }
}

}  // namespace bailando::model
