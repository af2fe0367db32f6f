// The facade entry points the service needs, as injectable functions: the real ones
// (FacadeBackend(), facade_backend.h) in the server, deterministic test doubles in unit tests.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "absl/status/statusor.h"
#include "absl/types/span.h"
#include "core/audio/live_features.h"
#include "core/audio/music_features.h"
#include "core/generation/dance_model.h"

namespace bailando::service {

struct ModelBackend {
  std::function<absl::StatusOr<std::shared_ptr<DanceModel>>(const std::string& model_dir,
                                                            const LoadOptions& options)>
      load_model;
  std::function<absl::StatusOr<std::unique_ptr<StreamingDecoder>>(
      std::shared_ptr<const DanceModel> model, bool low_latency)>
      make_decoder;
  std::function<absl::StatusOr<MusicFeatures>(absl::Span<const uint8_t> audio,
                                              FeatureProfile profile, const AudioLimits& limits,
                                              const ExtractOptions& options)>
      extract_features;
  // The live front end (INPUT_KIND_PCM, live_features.h): the format check the options go
  // through (ValidatePcmFormat) and a stream's extractor. Both empty: PCM streams are refused.
  std::function<absl::Status(const PcmFormat& format)> validate_pcm_format;
  std::function<absl::StatusOr<std::unique_ptr<LiveFeatureExtractor>>(
      const PcmFormat& format, const LiveFeatureOptions& options)>
      make_live_extractor;
};

}  // namespace bailando::service
