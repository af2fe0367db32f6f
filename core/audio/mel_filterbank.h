// librosa.filters.mel (0.8.1) and its application to a power spectrum (docs/feature-spec.md section
// 4).
#pragma once

#include <vector>

namespace bailando::audio {

// Hz <-> mel, Slaney's scale (htk=false: linear below 1 kHz, logarithmic above) or HTK's.
double HzToMel(double hz, bool htk);
double MelToHz(double mel, bool htk);

class MelFilterbank {
 public:
  // Triangular filters on n_mels + 2 edges evenly spaced in mel between fmin and fmax, with
  // norm='slaney' (each filter scaled by 2 / bandwidth). Weights are computed in double and stored
  // as float32, as librosa does. fmax above sr / 2 is allowed (filters past Nyquist are then empty:
  // onset_strength's hard-coded 11025 Hz, docs/feature-spec.md section 9).
  MelFilterbank(double sr, int n_fft, int n_mels, double fmin, double fmax, bool htk = false);

  int n_mels() const { return n_mels_; }
  int num_bins() const { return num_bins_; }
  // (n_mels, num_bins) row-major.
  const std::vector<float>& weights() const { return weights_; }

  // mel[m] = sum_k W[m, k] power[k] (power: num_bins, mel: n_mels), accumulated in double and
  // stored as float32.
  void Apply(const float* power, float* mel) const;

 private:
  int n_mels_, num_bins_;
  std::vector<float> weights_;
  std::vector<int> first_bin_, end_bin_;  // non-zero support of each filter, [first, end)
};

}  // namespace bailando::audio
