// Precision names and the CPU check behind ResolvePrecision.
#include "core/model/precision.h"

#include <cstdlib>
#include <cstring>

#include "absl/strings/str_cat.h"

namespace bailando::model {
namespace {

// An environment variable set to anything but "" or "0" hides a CPU feature (for tests).
bool Hidden(const char* variable) {
  const char* value = std::getenv(variable);
  return value != nullptr && value[0] != '\0' && std::strcmp(value, "0") != 0;
}

}  // namespace

const char* PrecisionName(Precision precision) {
  switch (precision) {
    case Precision::kBf16:
      return "bf16";
    case Precision::kInt8:
      return "int8";
    case Precision::kFp32:
      break;
  }
  return "fp32";
}

absl::StatusOr<Precision> ParsePrecision(std::string_view name) {
  for (Precision p : {Precision::kFp32, Precision::kBf16, Precision::kInt8}) {
    if (name == PrecisionName(p)) return p;
  }
  return absl::InvalidArgumentError(
      absl::StrCat("precision \"", std::string(name), "\": expected fp32, bf16 or int8"));
}

bool CpuHasBf16() {
#if defined(__x86_64__)
  static const bool has = __builtin_cpu_supports("avx512bf16") &&
                          __builtin_cpu_supports("avx512bw") && __builtin_cpu_supports("avx512vl");
  return has && !Hidden("BAILANDO_CPU_NO_BF16");
#else
  return false;
#endif
}

bool CpuHasVnni() {
#if defined(__x86_64__)
  static const bool has =
      __builtin_cpu_supports("avx512vnni") && __builtin_cpu_supports("avx512bw");
  return has && !Hidden("BAILANDO_CPU_NO_VNNI");
#else
  return false;
#endif
}

PrecisionChoice ResolvePrecision(Precision requested) {
  PrecisionChoice choice;
  choice.requested = requested;
  choice.effective = requested;
  if (requested == Precision::kBf16 && !CpuHasBf16()) {
    choice.effective = Precision::kFp32;
    choice.fallback_reason =
        "bf16 requested but this CPU has no AVX512-BF16 instructions: running fp32";
  }
  return choice;
}

}  // namespace bailando::model
