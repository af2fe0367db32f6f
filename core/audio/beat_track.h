// Tempo estimation and dynamic-programming beat tracking, librosa 0.8.1 beat.tempo and
// beat.beat_track(onset_envelope=..., start_bpm=120, tightness=100, trim=True)
// (docs/feature-spec.md section 11).
#pragma once

#include <cstdint>
#include <vector>

#include "absl/types/span.h"

namespace bailando::audio {

struct TempoConfig {
  double sr = 3840.0;
  int hop_length = 512;
  double start_bpm = 120.0;
  double std_bpm = 1.0;
  double ac_size_seconds = 8.0;
  double max_tempo = 320.0;
};

struct TempoEstimate {
  double bpm = 0;
  std::vector<double>
      mean_autocorrelation;  // (win,) the frame-averaged tempogram ("tempo_acf_mean")
};

// win = floor(floor(ac_size * sr) / hop); bpm = 60 sr / (hop l*) with l* the first argmax of
// ln(1 + 1e6 A[l]) - 0.5 ((log2 BPM(l) - log2 start_bpm) / std_bpm)^2 over lags whose BPM is below
// max_tempo.
TempoEstimate EstimateTempo(absl::Span<const float> onset, const TempoConfig& config,
                            int num_threads);

struct BeatTrack {
  double bpm = 0;                    // 0 when the onset envelope is all zero
  std::vector<int64_t> beat_frames;  // ascending
  // The DP's arrays (empty when there are no onsets).
  std::vector<double> local_score;  // (T,)
  std::vector<double> cumulative_score;
  std::vector<int64_t> backlink;
  int64_t period = 0;
  int64_t last_beat_before_trim = -1;
  std::vector<double> mean_autocorrelation;  // tempo's, when it ran
};

// The tempo's autocorrelation window, in frames: floor(floor(ac_size * sr) / hop).
int64_t TempoWindowFrames(const TempoConfig& config);
// EstimateTempo's choice from a mean autocorrelation (TempoWindowFrames values): the bpm of the
// best-scoring lag, 0 when none qualifies.
double TempoFromAutocorrelation(absl::Span<const double> mean_autocorrelation,
                                const TempoConfig& config);
// The beat DP's pieces for a beat period in frames: the local score's Gaussian
// exp(-0.5 (32 j / period)^2) for j = -period .. period, and the transition weights
// -tightness ln^2(-d / period) for predecessor offsets d = -2 period .. -rint(period / 2).
std::vector<double> BeatLocalScoreKernel(int64_t period);
std::vector<double> BeatTransitionWeights(int64_t period, double tightness);
inline int64_t BeatFirstOffset(int64_t period) { return -2 * period; }

// The whole beat_track(onset_envelope=onset) with bpm estimated by EstimateTempo.
BeatTrack TrackBeats(absl::Span<const float> onset, const TempoConfig& config, double tightness,
                     int num_threads);

}  // namespace bailando::audio
