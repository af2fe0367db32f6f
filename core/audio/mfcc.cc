// Orthonormal DCT-II: c_q = s_q sum_m D_m cos(pi q (2m + 1) / (2 M)), s_0 = sqrt(1/M), s_q =
// sqrt(2/M).
#include "core/audio/mfcc.h"

#include <cmath>

namespace bailando::audio {

std::vector<double> MfccBasis(int n_mels, int n_mfcc) {
  std::vector<double> basis(static_cast<size_t>(n_mfcc) * n_mels);  // (n_mfcc, n_mels)
  for (int q = 0; q < n_mfcc; ++q) {
    const double scale = std::sqrt((q == 0 ? 1.0 : 2.0) / n_mels);
    for (int m = 0; m < n_mels; ++m) {
      basis[q * n_mels + m] = scale * std::cos(M_PI * q * (2 * m + 1) / (2.0 * n_mels));
    }
  }
  return basis;
}

void MfccFrame(const float* mel_db, const std::vector<double>& basis, int n_mels, int n_mfcc,
               float* out) {
  for (int q = 0; q < n_mfcc; ++q) {
    double acc = 0.0;
    for (int m = 0; m < n_mels; ++m) acc += basis[q * n_mels + m] * mel_db[m];
    out[q] = static_cast<float>(acc);
  }
}

std::vector<float> Mfcc(absl::Span<const float> mel_db, int n_mels, int64_t num_frames,
                        int n_mfcc) {
  const std::vector<double> basis = MfccBasis(n_mels, n_mfcc);
  std::vector<double> acc(num_frames);
  std::vector<float> out(static_cast<size_t>(n_mfcc) * num_frames);
  for (int q = 0; q < n_mfcc; ++q) {
    std::fill(acc.begin(), acc.end(), 0.0);
    for (int m = 0; m < n_mels; ++m) {
      const double b = basis[q * n_mels + m];
      const float* row = mel_db.data() + static_cast<size_t>(m) * num_frames;
      for (int64_t t = 0; t < num_frames; ++t) acc[t] += b * row[t];
    }
    for (int64_t t = 0; t < num_frames; ++t) out[q * num_frames + t] = static_cast<float>(acc[t]);
  }
  return out;
}

}  // namespace bailando::audio
