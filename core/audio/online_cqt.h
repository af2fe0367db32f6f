// A live constant-Q transform: librosa 0.8.1's CQT atoms (Hann-windowed complex exponentials,
// L1-normalised, scale=True) correlated with the signal directly at the input rate, with each
// atom cut at `future` samples after the frame's centre so that a frame needs no more of the
// future than the STFT's half window. The offline transform (cqt.cc) applies the full atoms in the
// FFT domain, octave by octave on a decimated signal; cut atoms are rescaled by their lost L1 mass
// so that a steady tone keeps its level. Magnitudes equal the offline ones up to one factor common
// to all bins, which chroma's per-frame normalisation removes.
#pragma once

#include <cstdint>
#include <vector>

#include "core/audio/cqt.h"

namespace bailando::audio {

class OnlineConstantQ {
 public:
  OnlineConstantQ(const CqtConfig& config, int future);
  // Rebuilds the atoms for another tuning (fractions of a bin), when it differs.
  void SetTuning(double tuning);
  double tuning() const { return tuning_; }
  int n_bins() const { return config_.n_bins; }
  // Samples before a frame's centre the longest atom reads.
  int past() const { return past_; }
  int future() const { return future_; }
  double frequency(int bin) const { return frequencies_[static_cast<size_t>(bin)]; }
  // window: the samples [centre - past(), centre + future()); out: n_bins magnitudes.
  void Compute(const float* window, float* out) const;

 private:
  void Build();

  CqtConfig config_;
  const int future_;
  int past_ = 0;
  double tuning_ = 0;
  std::vector<double> frequencies_;  // (n_bins,) Hz
  // Atom b: conj(atom) / L1 / sqrt(length), taps at window offsets [first_[b], first_[b] + len).
  std::vector<int> first_, taps_;
  std::vector<std::vector<float>> real_, imag_;
};

}  // namespace bailando::audio
