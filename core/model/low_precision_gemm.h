// y = x W^T + b with bfloat16 or int8 operands (precision.h), for the step engine's linear
// layers. Weights are packed once when the engine is created; a call's inputs are converted
// once (PackActivations) and then multiplied column chunk by column chunk, possibly on several
// threads (PackedGemm).
//
//   bf16: weights and inputs rounded to bfloat16 (round to nearest even); vdpbf16ps adds
//         pairs of products to float32 accumulators, one lane per output, over k in order (no
//         horizontal sums). Needs AVX512-BF16 (CpuHasBf16()).
//   int8: weight row n quantised symmetrically to int8 with its own scale (max |w_n| / 127);
//         each input row quantised to uint8 over its own range [min(x_r, 0), max(x_r, 0)]
//         (scale and zero point per row: dynamic quantisation, per token) for vpdpbusd; products
//         summed exactly in int32, so the VNNI kernel and the portable loop give the same bits.
//         y = scale_x * scale_w * (dot - zero_point * sum_k q_w) + b.
//
// Each output element depends only on its own input row and weight row, never on the other rows
// of the call, their number, or how columns are split: the engine's batch guarantee holds.
// No LibTorch here.
#pragma once

#include <cstdint>
#include <memory>

#include "core/model/precision.h"

namespace bailando::model {

// One linear layer's weights (n outputs x k inputs), packed for bf16 or int8. Copies share the
// storage.
struct PackedWeights {
  // `weight` (n, k) row-major float32. `precision` is kBf16 or kInt8.
  static PackedWeights Pack(const float* weight, int64_t n, int64_t k, Precision precision);

  // Output features [begin, begin + count) of these weights, sharing the storage.
  PackedWeights Rows(int64_t begin, int64_t count) const;

  bool empty() const { return n == 0; }

  Precision precision = Precision::kFp32;
  int64_t n = 0, k = 0, padded_k = 0;
  int64_t first_row = 0;  // Rows(): offset into the shared arrays
  // Panel-major (low_precision_gemm.cc): per panel of 16 outputs (n rounded up to 16, the extra
  // outputs 0), per group of k (2 bf16 or 4 int8 values), the 16 outputs' groups side by side.
  std::shared_ptr<void> values;          // uint16 bf16 bits, or int8
  std::shared_ptr<float> scales;         // int8: (rows) scale of each weight row
  std::shared_ptr<int32_t> column_sums;  // int8: (rows) sum over k of the row's int8 weights
};

// The rows of one call's input, converted for the weights' precision.
struct PackedActivations {
  int64_t rows = 0, padded_k = 0;
  std::shared_ptr<void> values;          // (rows, padded_k) bf16 bits, or uint8 levels
  std::shared_ptr<float> scales;         // int8: (rows) scale of each input row
  std::shared_ptr<int32_t> zero_points;  // int8: (rows) the level that stands for 0
};

// x (rows, k) float32 with row stride ldx, for weights of this precision and padded depth.
PackedActivations PackActivations(const float* x, int64_t ldx, int64_t rows, int64_t k,
                                  int64_t padded_k, Precision precision);

// y[r, n] (row stride ldy) for n in [n_begin, n_end) of w, plus bias[n] when bias is not null.
// n_begin must be a multiple of 16 (weights are packed in panels of 16 outputs), as must Rows()'
// begin.
void PackedGemm(const PackedActivations& x, const PackedWeights& w, const float* bias,
                int64_t n_begin, int64_t n_end, float* y, int64_t ldy);

// Which int8 kernel PackedGemm runs: "avx512-vnni" or "portable" (the same results).
const char* Int8GemmKernel();

}  // namespace bailando::model
