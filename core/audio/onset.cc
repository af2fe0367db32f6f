// Mel power -> dB (ref 1, top_db 80) -> positive flux -> median -> framing shift (see header).
#include "core/audio/onset.h"

#include <algorithm>

#include "core/audio/power_to_db.h"
#include "core/common/parallel_for.h"

namespace bailando::audio {

float Float32Median(std::vector<float>* values) {
  std::vector<float>& v = *values;
  const size_t mid = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + mid, v.end());
  const float upper = v[mid];
  if (v.size() % 2 == 1) return upper;
  const float lower = *std::max_element(v.begin(), v.begin() + mid);
  return (lower + upper) / 2.0f;
}

OnsetStrength ComputeOnsetStrength(const Spectrogram& magnitude, const MelFilterbank& bank,
                                   int n_fft, int hop_length, int lag, int num_threads) {
  const int64_t num_frames = magnitude.num_frames;
  const int n_mels = bank.n_mels();
  OnsetStrength out;
  out.mel_db.resize(static_cast<size_t>(n_mels) * num_frames);
  ParallelFor(0, num_frames, num_threads, 64, [&](int64_t t0, int64_t t1) {
    std::vector<float> power(magnitude.num_bins), mel(n_mels);
    for (int64_t t = t0; t < t1; ++t) {
      const float* s = magnitude.frame(t);
      for (int k = 0; k < magnitude.num_bins; ++k) power[k] = s[k] * s[k];  // |X|**2 in float32
      bank.Apply(power.data(), mel.data());
      for (int m = 0; m < n_mels; ++m) out.mel_db[static_cast<size_t>(m) * num_frames + t] = mel[m];
    }
  });
  PowerToDbInPlace(absl::MakeSpan(out.mel_db), DbReference::kOne);

  const int64_t shift = lag + n_fft / (2 * hop_length);
  out.onset.assign(num_frames, 0.0f);
  ParallelFor(shift, num_frames, num_threads, 64, [&](int64_t t0, int64_t t1) {
    std::vector<float> flux(n_mels);
    for (int64_t t = t0; t < t1; ++t) {
      const int64_t cur = t - shift + lag;  // flux column t - shift compares frames cur - lag, cur
      if (cur >= num_frames) break;
      for (int m = 0; m < n_mels; ++m) {
        const float* row = out.mel_db.data() + static_cast<size_t>(m) * num_frames;
        flux[m] = std::max(0.0f, row[cur] - row[cur - lag]);
      }
      out.onset[t] = Float32Median(&flux);
    }
  });
  return out;
}

}  // namespace bailando::audio
