// essentia's MonoLoader resampling stage (streaming Resample over libsamplerate), reproduced call
// for call: SRC_SINC_MEDIUM_QUALITY, the ratio computed in float32, 4096-sample src_process calls
// and a final end_of_input call that never happens when the length is a multiple of 4096
// (spec section 2). The public entry point is ResampleLikeEssentia in music_features.h.
#pragma once

namespace bailando::audio {

// essentia streaming Resample's preferred input chunk.
inline constexpr long kEssentiaResampleChunk = 4096;

// float(output_rate) / float(input_rate), widened to double (essentia's `Real factor`).
double EssentiaResampleRatio(double input_rate, double output_rate);

}  // namespace bailando::audio
