// The essentia-equivalent resampler on libsamplerate (see header).
#include "core/audio/resampler.h"

#include <samplerate.h>

#include <cmath>
#include <memory>

#include "absl/strings/str_cat.h"
#include "core/audio/music_features.h"

namespace bailando {
namespace {

struct SrcStateDeleter {
  void operator()(SRC_STATE* s) const { src_delete(s); }
};
using SrcStateHandle = std::unique_ptr<SRC_STATE, SrcStateDeleter>;

}  // namespace

namespace audio {

double EssentiaResampleRatio(double input_rate, double output_rate) {
  return static_cast<double>(static_cast<float>(output_rate) / static_cast<float>(input_rate));
}

}  // namespace audio

absl::StatusOr<std::vector<float>> ResampleLikeEssentia(absl::Span<const float> samples, double input_rate,
                                                        double output_rate) {
  if (!(input_rate > 0) || !(output_rate > 0) || !std::isfinite(input_rate) || !std::isfinite(output_rate)) {
    return absl::InvalidArgumentError(
        absl::StrCat("resampling needs positive sample rates, got ", input_rate, " -> ", output_rate));
  }
  const double ratio = audio::EssentiaResampleRatio(input_rate, output_rate);
  if (ratio == 1.0) return std::vector<float>(samples.begin(), samples.end());  // essentia copies
  if (!src_is_valid_ratio(ratio)) {
    return absl::InvalidArgumentError(absl::StrCat("resampling ratio ", ratio, " (", input_rate, " -> ",
                                                   output_rate, " Hz) is outside libsamplerate's range"));
  }
  int error = 0;
  SrcStateHandle state(src_new(SRC_SINC_MEDIUM_QUALITY, 1, &error));
  if (!state) return absl::InternalError(absl::StrCat("src_new: ", src_strerror(error)));

  const long n = static_cast<long>(samples.size());
  std::vector<float> out;
  out.reserve(static_cast<size_t>(std::ceil(n * ratio)) + 256);
  std::vector<float> buffer;
  float delay = 0.0f;  // essentia's `Real _delay`: latency accumulated by libsamplerate
  long pos = 0;
  bool end_of_input = false;
  // Full chunks while at least 4096 samples remain; then the rest with end_of_input, repeated while
  // libsamplerate leaves input unconsumed. An exact multiple of 4096 never reaches the flush.
  while (pos < n) {
    const long available = n - pos;
    long input_frames = audio::kEssentiaResampleChunk;
    long output_frames = static_cast<long>(ratio * audio::kEssentiaResampleChunk) + 100;
    if (available < audio::kEssentiaResampleChunk) {
      end_of_input = true;
      input_frames = available;
      output_frames = static_cast<long>(ratio * available + 100 + static_cast<int>(delay));
    }
    buffer.resize(static_cast<size_t>(output_frames));
    SRC_DATA data{};
    data.data_in = samples.data() + pos;
    data.input_frames = input_frames;
    data.data_out = buffer.data();
    data.output_frames = output_frames;
    data.src_ratio = ratio;
    data.end_of_input = end_of_input ? 1 : 0;
    if ((error = src_process(state.get(), &data)) != 0) {
      return absl::InternalError(absl::StrCat("src_process: ", src_strerror(error)));
    }
    if (data.input_frames_used == 0) {
      return absl::InternalError("resampler consumed no input (essentia: internal consumption problem)");
    }
    delay = static_cast<float>(delay + (static_cast<float>(data.input_frames_used) * ratio -
                                        static_cast<float>(data.output_frames_gen)));
    out.insert(out.end(), buffer.begin(), buffer.begin() + data.output_frames_gen);
    pos += data.input_frames_used;
  }
  return out;
}

}  // namespace bailando
