// Decoding with libsndfile (WAV PCM/float, FLAC, OGG/Vorbis, Opus, MP3, ...) into a mono float32
// signal at the file's own rate, the way essentia's AudioLoader + MonoMixer hand it to the
// resampler (spec section 2). The public entry points are DecodeAudioFile / DecodeAudioBytes in
// music_features.h; this header holds the limits they enforce.
#pragma once

namespace bailando::audio {

// Sample rates outside this range are rejected as absurd. The bounds also keep every profile's
// resampling ratio inside libsamplerate's 1/256 .. 256.
inline constexpr double kMinInputSampleRate = 1000.0;
inline constexpr double kMaxInputSampleRate = 768000.0;
// More channels than this is not audio a user means to send.
inline constexpr int kMaxInputChannels = 64;

}  // namespace bailando::audio
