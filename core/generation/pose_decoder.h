// Internal to core/generation: the model-space decode a StreamingDecoder needs from the model
// behind a DanceModel (implemented by the LibTorch-backed DanceModel). No LibTorch here.
#pragma once

#include <cstdint>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/types/span.h"

namespace bailando {

class PoseDecoder {
 public:
  virtual ~PoseDecoder() = default;
  // VQ-VAE decode of n codes per half -> (n * frames_per_code, 72) model-space pose, row-major
  // (channels 0..2 = root velocity). Codes are range-checked.
  virtual absl::StatusOr<std::vector<float>> DecodeModelSpace(
      absl::Span<const int64_t> up, absl::Span<const int64_t> down) const = 0;
};

}  // namespace bailando
