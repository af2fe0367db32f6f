// Bailando's extract_acoustic_feature (librosa 0.8.1) on a mono signal at the profile's rate,
// keeping every intermediate so that tests and `bailando features --dump` can compare each one
// with the reference dumps (docs/feature-spec.md sections 3-12 and 14). Internal to core/ and
// tools/; the service uses music_features.h.
#pragma once

#include <functional>

#include <cstdint>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/types/span.h"
#include "core/audio/beat_track.h"
#include "core/audio/music_features.h"

namespace bailando::audio {

// Every parameter that differs between the profiles, plus the shared librosa defaults.
struct ProfileParams {
  double sr = 3840.0;
  int n_fft = 2048;
  int hop_length = 512;
  int n_mels = 128;
  int n_mfcc = 20;
  int n_octaves = 5;  // chroma_cqt(n_octaves=5 at 3840 Hz, 7 at 30720 Hz)
  int bins_per_octave = 36;
  int n_chroma = 12;
  int hpss_kernel = 31;
  int tempogram_win = 384;
  int onset_lag = 1;
  double tightness = 100.0;
};
ProfileParams ParamsFor(FeatureProfile profile);

// The smallest signal the reference can process: delta(width=3) needs T >= 3 frames.
inline constexpr int64_t kMinSignalSamples = 1024;
// Larger |sample| values cannot come from audio and would overflow the float32 power spectra.
inline constexpr float kMaxAbsSample = 1024.0f;

struct FeatureIntermediates {
  FeatureProfile profile = FeatureProfile::k7_5Fps;
  ProfileParams params;
  int64_t num_samples = 0;  // N
  int64_t num_frames = 0;   // T = 1 + N / hop
  // Row-major float32 unless noted; names follow the reference dump files.
  std::vector<float> melspe_db;   // (n_mels, T)
  std::vector<float> mfcc;        // (n_mfcc, T)
  std::vector<float> mfcc_delta;  // (n_mfcc, T)
  std::vector<float> harmonic;    // (N,)
  std::vector<float> percussive;  // (N,)
  double tuning = 0;              // tau, fractions of a 36-per-octave bin
  int cqt_n_bins = 0;
  std::vector<float> cqt_mag;           // (cqt_n_bins, T)
  std::vector<float> chroma_cqt;        // (n_chroma, T)
  std::vector<float> onset_melspec_db;  // (n_mels, T)
  std::vector<float> onset_env;         // (T,)
  std::vector<double> tempogram;        // (tempogram_win, T) float64
  BeatTrack beats;                      // bpm, beat frames, DP arrays, tempo_acf_mean
  std::vector<double> beats_onehot;     // (T,) float64
  std::vector<double> features;         // (T, 438) float64
};

struct PipelineOptions {
  int num_threads = 0;             // 0: DefaultThreadCount()
  bool keep_intermediates = true;  // false: free each intermediate once used (features only)
  // Asked between the stages (STFT + mel, HPSS, tuning, onsets, CQT, beats): a status other than
  // OK stops the pipeline and is returned (a cancelled call, a passed deadline). Null: never asked.
  std::function<absl::Status()> keep_going;
};

// Checks the signal (length, finiteness, amplitude) and runs the pipeline.
absl::StatusOr<FeatureIntermediates> RunFeaturePipeline(absl::Span<const float> signal,
                                                        FeatureProfile profile,
                                                        const PipelineOptions& options = {});

// Only the beat tracking of the pipeline (STFT, HPSS, onset strength of the percussive part,
// beat_track: docs/feature-spec.md sections 7, 9 and 11) on a signal at the profile's rate: the
// beats equal RunFeaturePipeline's for the same signal, at a fraction of the cost (no mel
// spectrogram, tuning, CQT or tempogram).
absl::StatusOr<BeatTrack> RunBeatPipeline(absl::Span<const float> signal, FeatureProfile profile,
                                          int num_threads = 0);

// Validation alone: InvalidArgument naming the problem, or OK.
absl::Status ValidateSignal(absl::Span<const float> signal, FeatureProfile profile);

}  // namespace bailando::audio
