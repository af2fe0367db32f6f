// Autocorrelation tempogram, librosa.feature.tempogram(onset_envelope=..., center=True,
// window='hann', norm=inf) (docs/feature-spec.md section 10), and its frame average used by the
// tempo estimate.
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

#include "absl/types/span.h"
#include "core/audio/fft.h"

namespace bailando::audio {

// One tempogram column: the Hann-windowed excerpt's linear autocorrelation (lags 0 ..
// win_length - 1), divided by its largest |value| unless that is < DBL_MIN. The offline tempogram
// takes excerpts centred on each frame; the live front end takes the trailing one.
class AutocorrelationColumn {
 public:
  explicit AutocorrelationColumn(int win_length);
  int win_length() const { return win_length_; }
  // excerpt: win_length values; out: win_length values.
  void Compute(const float* excerpt, double* out);

 private:
  int win_length_;
  std::vector<double> window_;
  RealFft fft_;
  std::vector<double> frame_, acf_;  // frame_[win_length:] stays 0
  std::vector<Complex> spectrum_, work_;
};

// onset: (T,) float32. Column t is the linear autocorrelation (lags 0 .. win_length - 1) of the
// Hann-windowed onset excerpt centred on t (win_length / 2 linear-ramp padding to 0 on each side),
// divided by its largest |value| unless that is < DBL_MIN. Returns (win_length, T) float64.
std::vector<double> Tempogram(absl::Span<const float> onset, int win_length, int num_threads);

// Tempogram(onset, win_length) column by column: column(t, values) with win_length values, called
// from up to num_threads threads (distinct t), so callers can place columns without a copy.
void TempogramColumns(absl::Span<const float> onset, int win_length, int num_threads,
                      const std::function<void(int64_t, const double*)>& column);

// The mean over t of Tempogram(onset, win_length): (win_length,) float64, without storing the
// whole tempogram.
std::vector<double> MeanTempogram(absl::Span<const float> onset, int win_length, int num_threads);

}  // namespace bailando::audio
