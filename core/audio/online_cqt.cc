// Direct-form constant-Q responses with atoms cut at the live delay (see header).
#include "core/audio/online_cqt.h"

#include <algorithm>
#include <cmath>

#include "core/audio/window.h"

namespace bailando::audio {

OnlineConstantQ::OnlineConstantQ(const CqtConfig& config, int future)
    : config_(config), future_(future), tuning_(config.tuning) {
  // The window must hold the longest atom of any tuning (tau in [-0.5, 0.5): the lowest bin at
  // fmin 2^(-0.5 / bins_per_octave)), so that readers can size it once.
  const double q = config.filter_scale / (std::pow(2.0, 1.0 / config.bins_per_octave) - 1.0);
  const double lowest = config.fmin * std::pow(2.0, -0.5 / config.bins_per_octave);
  past_ = static_cast<int>(-std::floor(-q * config.sr / lowest / 2));
  Build();
}

void OnlineConstantQ::SetTuning(double tuning) {
  if (tuning == tuning_) return;
  tuning_ = tuning;
  config_.tuning = tuning;
  Build();
}

void OnlineConstantQ::Build() {
  const int bpo = config_.bins_per_octave;
  const double q = config_.filter_scale / (std::pow(2.0, 1.0 / bpo) - 1.0);
  const double fmin = config_.fmin * std::pow(2.0, config_.tuning / bpo);
  const int n = config_.n_bins;
  frequencies_.resize(n);
  first_.resize(n);
  taps_.resize(n);
  real_.assign(n, {});
  imag_.assign(n, {});
  for (int b = 0; b < n; ++b) {
    const double f = fmin * std::pow(2.0, static_cast<double>(b) / bpo);
    const double len = q * config_.sr / f;
    frequencies_[b] = f;
    // The offline atom's taps n = floor(-len/2) .. floor(len/2) - 1 around the centre.
    const int n_first = static_cast<int>(std::floor(-len / 2));
    const int n_end = static_cast<int>(std::floor(len / 2));
    const int taps = n_end - n_first;
    const std::vector<double> hann = HannPeriodic(taps);
    const int kept = std::min(taps, future_ - n_first);
    // The whole atom's L1 normalisation with the cut part's mass restored (1 / L1 of the kept
    // taps), and scale=True's 1 / sqrt(len).
    double l1_kept = 0.0;
    for (int j = 0; j < kept; ++j) l1_kept += hann[j];
    const double gain = 1.0 / l1_kept / std::sqrt(len);
    first_[b] = n_first;
    taps_[b] = kept;
    real_[b].resize(kept);
    imag_[b].resize(kept);
    for (int j = 0; j < kept; ++j) {
      const double phase = static_cast<double>(n_first + j) * 2.0 * M_PI * f / config_.sr;
      // The conjugate atom: the response is sum_n y[c + n] conj(atom[n]).
      real_[b][j] = static_cast<float>(std::cos(phase) * hann[j] * gain);
      imag_[b][j] = static_cast<float>(-std::sin(phase) * hann[j] * gain);
    }
  }
}

void OnlineConstantQ::Compute(const float* window, float* out) const {
  for (int b = 0; b < config_.n_bins; ++b) {
    const float* y = window + past_ + first_[b];
    const float* re = real_[b].data();
    const float* im = imag_[b].data();
    float acc_re = 0.0f, acc_im = 0.0f;
    for (int j = 0; j < taps_[b]; ++j) {
      acc_re += y[j] * re[j];
      acc_im += y[j] * im[j];
    }
    out[b] = std::sqrt(acc_re * acc_re + acc_im * acc_im);
  }
}

}  // namespace bailando::audio
