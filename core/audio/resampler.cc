// The essentia-equivalent resampler on libsamplerate (see header).
#include "core/audio/resampler.h"

#include <samplerate.h>

#include <algorithm>
#include <cmath>

#include "absl/strings/str_cat.h"
#include "core/audio/music_features.h"
#include "core/common/status_macros.h"

namespace bailando {
namespace audio {

void SrcStateDeleter::operator()(SRC_STATE_tag* state) const { src_delete(state); }

double EssentiaResampleRatio(double input_rate, double output_rate) {
  return static_cast<double>(static_cast<float>(output_rate) / static_cast<float>(input_rate));
}

absl::StatusOr<std::unique_ptr<EssentiaResampler>> EssentiaResampler::Create(double input_rate,
                                                                             double output_rate,
                                                                             long chunk_frames) {
  if (chunk_frames < 1) {
    return absl::InvalidArgumentError(absl::StrCat("resampler chunk of ", chunk_frames, " frames"));
  }
  if (!(input_rate > 0) || !(output_rate > 0) || !std::isfinite(input_rate) ||
      !std::isfinite(output_rate)) {
    return absl::InvalidArgumentError(absl::StrCat("resampling needs positive sample rates, got ",
                                                   input_rate, " -> ", output_rate));
  }
  const double ratio = EssentiaResampleRatio(input_rate, output_rate);
  if (ratio == 1.0)
    return std::unique_ptr<EssentiaResampler>(new EssentiaResampler(ratio, nullptr, chunk_frames));
  if (!src_is_valid_ratio(ratio)) {
    return absl::InvalidArgumentError(absl::StrCat("resampling ratio ", ratio, " (", input_rate,
                                                   " -> ", output_rate,
                                                   " Hz) is outside libsamplerate's range"));
  }
  int error = 0;
  SrcStateHandle state(src_new(SRC_SINC_MEDIUM_QUALITY, 1, &error));
  if (!state) return absl::InternalError(absl::StrCat("src_new: ", src_strerror(error)));
  return std::unique_ptr<EssentiaResampler>(
      new EssentiaResampler(ratio, std::move(state), chunk_frames));
}

EssentiaResampler::EssentiaResampler(double ratio, SrcStateHandle state, long chunk_frames)
    : ratio_(ratio), chunk_(chunk_frames), state_(std::move(state)) {}

absl::StatusOr<long> EssentiaResampler::Process(const float* input, long input_frames,
                                                bool end_of_input) {
  // Output room as essentia acquires it: ratio * chunk + 100 per chunk; at the end
  // ratio * available + 100 + (int) delay.
  const long output_frames =
      end_of_input ? static_cast<long>(ratio_ * input_frames + 100 + static_cast<int>(delay_))
                   : static_cast<long>(ratio_ * chunk_) + 100;
  buffer_.resize(static_cast<size_t>(output_frames));
  SRC_DATA data{};
  data.data_in = input;
  data.input_frames = input_frames;
  data.data_out = buffer_.data();
  data.output_frames = output_frames;
  data.src_ratio = ratio_;
  data.end_of_input = end_of_input ? 1 : 0;
  if (const int error = src_process(state_.get(), &data); error != 0) {
    return absl::InternalError(absl::StrCat("src_process: ", src_strerror(error)));
  }
  if (data.input_frames_used == 0) {
    return absl::InternalError(
        "resampler consumed no input (essentia: internal consumption problem)");
  }
  delay_ = static_cast<float>(delay_ + (static_cast<float>(data.input_frames_used) * ratio_ -
                                        static_cast<float>(data.output_frames_gen)));
  out_.insert(out_.end(), buffer_.begin(), buffer_.begin() + data.output_frames_gen);
  return data.input_frames_used;
}

void EssentiaResampler::ReserveOutput(int64_t input_frames) {
  if (input_frames > 0) out_.reserve(static_cast<size_t>(std::ceil(input_frames * ratio_)) + 256);
}

absl::Status EssentiaResampler::Push(absl::Span<const float> samples) {
  if (!state_) {  // equal rates: essentia copies the signal
    out_.insert(out_.end(), samples.begin(), samples.end());
    return absl::OkStatus();
  }
  size_t pos = 0;
  // Input left over from earlier pushes is topped up to a full chunk first.
  while (Pending() > 0) {
    const size_t take = std::min(static_cast<size_t>(chunk_ - Pending()), samples.size() - pos);
    pending_.insert(pending_.end(), samples.begin() + pos, samples.begin() + pos + take);
    pos += take;
    if (Pending() < chunk_) return absl::OkStatus();  // wait for more input
    ASSIGN_OR_RETURN(const long used, Process(pending_.data() + consumed_, chunk_, false));
    consumed_ += static_cast<size_t>(used);
    if (Pending() == 0) {
      pending_.clear();
      consumed_ = 0;
    }
  }
  // Then full chunks straight from the caller's buffer, and the tail is kept.
  while (samples.size() - pos >= static_cast<size_t>(chunk_)) {
    ASSIGN_OR_RETURN(const long used, Process(samples.data() + pos, chunk_, false));
    pos += static_cast<size_t>(used);
  }
  pending_.assign(samples.begin() + pos, samples.end());
  consumed_ = 0;
  return absl::OkStatus();
}

void EssentiaResampler::TakeOutput(std::vector<float>* out) {
  out->insert(out->end(), out_.begin(), out_.end());
  out_.clear();
}

absl::StatusOr<std::vector<float>> EssentiaResampler::Finish() {
  // Repeated while libsamplerate leaves input unconsumed, as essentia's process() loop would.
  while (state_ && Pending() > 0) {
    ASSIGN_OR_RETURN(const long used, Process(pending_.data() + consumed_, Pending(), true));
    consumed_ += static_cast<size_t>(used);
  }
  pending_.clear();
  consumed_ = 0;
  return std::move(out_);
}

}  // namespace audio

absl::StatusOr<std::vector<float>> ResampleLikeEssentia(absl::Span<const float> samples,
                                                        double input_rate, double output_rate) {
  ASSIGN_OR_RETURN(std::unique_ptr<audio::EssentiaResampler> resampler,
                   audio::EssentiaResampler::Create(input_rate, output_rate));
  resampler->ReserveOutput(static_cast<int64_t>(samples.size()));
  RETURN_IF_ERROR(resampler->Push(samples));
  return resampler->Finish();
}

}  // namespace bailando
