// essentia's MonoLoader resampling stage (streaming Resample over libsamplerate), reproduced call
// for call: SRC_SINC_MEDIUM_QUALITY, the ratio computed in float32, 4096-sample src_process calls
// and a final end_of_input call that never happens when the length is a multiple of 4096
// (docs/feature-spec.md section 2). The one-shot entry point is ResampleLikeEssentia in
// music_features.h; the incremental form lets decoding and resampling overlap.
#pragma once

#include <algorithm>
#include <cstdint>
#include <memory>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/types/span.h"

struct SRC_STATE_tag;

namespace bailando::audio {

// RAII for libsamplerate's state (src_delete).
struct SrcStateDeleter {
  void operator()(SRC_STATE_tag* state) const;
};
using SrcStateHandle = std::unique_ptr<SRC_STATE_tag, SrcStateDeleter>;

// essentia streaming Resample's preferred input chunk.
inline constexpr long kEssentiaResampleChunk = 4096;
// The live front end's chunk: 5 ms of input (240 frames at 48 kHz), the longest a sample waits for
// its chunk to fill.
inline long LiveResampleChunk(double input_rate) {
  return std::max(16L, static_cast<long>(input_rate / 200));
}

// float(output_rate) / float(input_rate), widened to double (essentia's `Real factor`).
double EssentiaResampleRatio(double input_rate, double output_rate);

// Feed input in any pieces; the libsamplerate calls (and so the output, bit for bit) are the same
// as for the whole signal at once. `chunk_frames` is the input of one src_process call: essentia's
// 4096 for files; a live stream uses a shorter chunk (LiveResampleChunk) so that samples do not
// wait long for their chunk to fill, which changes the output by rounding only.
class EssentiaResampler {
 public:
  static absl::StatusOr<std::unique_ptr<EssentiaResampler>> Create(
      double input_rate, double output_rate, long chunk_frames = kEssentiaResampleChunk);

  // Reserves the output for this many input frames (a hint; output grows as needed).
  void ReserveOutput(int64_t input_frames);
  // Appends input and runs every complete chunk through libsamplerate.
  absl::Status Push(absl::Span<const float> samples);
  // Moves the output produced so far to the end of *out (a live stream drains it after each push).
  void TakeOutput(std::vector<float>* out);
  // End of stream: the remaining partial chunk with end_of_input (none when the total length was a
  // multiple of 4096: essentia never flushes then). Returns the whole output.
  absl::StatusOr<std::vector<float>> Finish();

 private:
  EssentiaResampler(double ratio, SrcStateHandle state, long chunk_frames);
  // One essentia process() call on input[0, input_frames); returns the frames consumed.
  absl::StatusOr<long> Process(const float* input, long input_frames, bool end_of_input);
  long Pending() const { return static_cast<long>(pending_.size() - consumed_); }

  double ratio_;
  long chunk_;
  SrcStateHandle state_;        // null when the rates are equal (essentia copies)
  std::vector<float> pending_;  // input not yet consumed, from consumed_
  size_t consumed_ = 0;
  float delay_ = 0.0f;  // essentia's `Real _delay`: latency accumulated by libsamplerate
  std::vector<float> buffer_, out_;
};

}  // namespace bailando::audio
