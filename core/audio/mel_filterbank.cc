// Mel scale and filterbank, following librosa 0.8.1's arithmetic step by step (see header).
#include "core/audio/mel_filterbank.h"

#include <algorithm>
#include <cmath>

namespace bailando::audio {
namespace {

constexpr double kMinLogHz = 1000.0;  // start of Slaney's log region
const double kSlaneyHzPerMel = 200.0 / 3;
const double kSlaneyMinLogMel = kMinLogHz / kSlaneyHzPerMel;
const double kSlaneyLogStep = std::log(6.4) / 27.0;

// numpy.linspace(start, stop, num) with endpoint=True, value for value.
std::vector<double> Linspace(double start, double stop, int num) {
  std::vector<double> v(num);
  if (num == 1) {
    v[0] = start;
    return v;
  }
  const double step = (stop - start) / (num - 1);
  for (int i = 0; i < num; ++i) v[i] = i * step + start;
  v[num - 1] = stop;
  return v;
}

}  // namespace

double HzToMel(double hz, bool htk) {
  if (htk) return 2595.0 * std::log10(1.0 + hz / 700.0);
  if (hz >= kMinLogHz) return kSlaneyMinLogMel + std::log(hz / kMinLogHz) / kSlaneyLogStep;
  return hz / kSlaneyHzPerMel;
}

double MelToHz(double mel, bool htk) {
  if (htk) return 700.0 * (std::pow(10.0, mel / 2595.0) - 1.0);
  if (mel >= kSlaneyMinLogMel)
    return kMinLogHz * std::exp(kSlaneyLogStep * (mel - kSlaneyMinLogMel));
  return kSlaneyHzPerMel * mel;
}

MelFilterbank::MelFilterbank(double sr, int n_fft, int n_mels, double fmin, double fmax, bool htk)
    : n_mels_(n_mels), num_bins_(n_fft / 2 + 1) {
  const std::vector<double> fft_freqs = Linspace(0.0, sr / 2, num_bins_);
  std::vector<double> edges = Linspace(HzToMel(fmin, htk), HzToMel(fmax, htk), n_mels + 2);
  for (double& e : edges) e = MelToHz(e, htk);

  weights_.assign(static_cast<size_t>(n_mels) * num_bins_, 0.0f);
  first_bin_.assign(n_mels, 0);
  end_bin_.assign(n_mels, 0);
  for (int i = 0; i < n_mels; ++i) {
    const double lower_width = edges[i + 1] - edges[i];
    const double upper_width = edges[i + 2] - edges[i + 1];
    const double enorm = 2.0 / (edges[i + 2] - edges[i]);
    float* row = weights_.data() + static_cast<size_t>(i) * num_bins_;
    int first = num_bins_, end = 0;
    for (int k = 0; k < num_bins_; ++k) {
      const double lower = -(edges[i] - fft_freqs[k]) / lower_width;
      const double upper = (edges[i + 2] - fft_freqs[k]) / upper_width;
      const float w = static_cast<float>(std::max(0.0, std::min(lower, upper)));
      row[k] = static_cast<float>(static_cast<double>(w) * enorm);
      if (row[k] != 0.0f) {
        first = std::min(first, k);
        end = k + 1;
      }
    }
    first_bin_[i] = std::min(first, end);
    end_bin_[i] = end;
  }
}

void MelFilterbank::Apply(const float* power, float* mel) const {
  for (int i = 0; i < n_mels_; ++i) {
    const float* row = weights_.data() + static_cast<size_t>(i) * num_bins_;
    double sum = 0.0;
    for (int k = first_bin_[i]; k < end_bin_[i]; ++k) sum += static_cast<double>(row[k]) * power[k];
    mel[i] = static_cast<float>(sum);
  }
}

}  // namespace bailando::audio
