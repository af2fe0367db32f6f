// The production ModelBackend (links bailando_model and bailando_audio).
#include "service/facade_backend.h"

namespace bailando::service {

ModelBackend FacadeBackend() {
  ModelBackend backend;
  backend.load_model = [](const std::string& dir, const LoadOptions& options) {
    return DanceModel::Load(dir, options);
  };
  backend.make_decoder = [](std::shared_ptr<const DanceModel> model, bool low_latency) {
    return StreamingDecoder::Create(std::move(model), low_latency);
  };
  backend.extract_features = [](absl::Span<const uint8_t> audio, FeatureProfile profile,
                                const AudioLimits& limits, const ExtractOptions& options) {
    return ExtractFeaturesFromBytes(audio, profile, limits, options);
  };
  backend.validate_pcm_format = [](const PcmFormat& format) { return ValidatePcmFormat(format); };
  backend.make_live_extractor = [](const PcmFormat& format, const LiveFeatureOptions& options) {
    return LiveFeatureExtractor::Create(format, options);
  };
  return backend;
}

}  // namespace bailando::service
