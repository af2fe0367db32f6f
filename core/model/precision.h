// Arithmetic precision of the GPT policy's linear layers (the step engine, gpt_step_engine.h).
// Everything else (embeddings, LayerNorm, attention, softmax, the residual stream, the VQ-VAE
// decoder) stays float32 whatever the precision.
//
//   fp32  float32 weights and activations: the reference's numbers (the default; exact).
//   bf16  bfloat16 weights and linear-layer inputs, products accumulated in float32
//         (AVX512-BF16 vdpbf16ps); only on CPUs that have it.
//   int8  int8 weights (one scale per output feature) and uint8 linear-layer inputs quantised
//         per token row as they arrive (dynamic quantisation), accumulated exactly in int32
//         (AVX512-VNNI vpdpbusd, or a portable loop with the same integer results).
//
// Every precision keeps the engine's batch guarantee: a stream's logits do not depend on its
// batch mates or the thread count (each output is accumulated in a fixed order; the int8 scale
// is per row, never per batch).
#pragma once

#include <string>
#include <string_view>

#include "absl/status/statusor.h"

namespace bailando::model {

enum class Precision { kFp32, kBf16, kInt8 };

// "fp32", "bf16", "int8".
const char* PrecisionName(Precision precision);
// Parses a PrecisionName; anything else is INVALID_ARGUMENT naming the accepted values.
absl::StatusOr<Precision> ParsePrecision(std::string_view name);

// The precision the engine will run for a request on this CPU, and why it differs if it does.
struct PrecisionChoice {
  Precision requested = Precision::kFp32;
  Precision effective = Precision::kFp32;
  std::string fallback_reason;  // empty when effective == requested
};
// bf16 needs AVX512-BF16 (else fp32, with the reason); int8 runs everywhere (VNNI when the CPU
// has it). BAILANDO_CPU_NO_BF16=1 / BAILANDO_CPU_NO_VNNI=1 hide those features, so that the
// fallbacks can be tested on any machine.
PrecisionChoice ResolvePrecision(Precision requested);

// Whether this CPU (as BAILANDO_CPU_NO_* leave it) has the instructions.
bool CpuHasBf16();
bool CpuHasVnni();

}  // namespace bailando::model
