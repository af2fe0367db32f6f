// piptrack (peaks + parabolic refinement), the median magnitude gate and the deviation histogram.
#include "core/audio/tuning.h"

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <vector>

#include "core/common/parallel_for.h"

namespace bailando::audio {
namespace {

struct Peak {
  float pitch;      // Hz
  float magnitude;  // S[k] + parabolic correction
};

// Peaks of one frame, in the order librosa's argwhere visits them (ascending bin).
void FramePeaks(const float* s, int bins, int k_begin, int k_end, const TuningConfig& config,
                std::vector<Peak>* out) {
  const float ref = config.threshold * *std::max_element(s, s + bins);
  auto gated = [&](int k) { return s[k] > ref ? s[k] : 0.0f; };  // S * (S > ref)
  for (int k = k_begin; k < k_end; ++k) {
    const float x = gated(k);
    const float left = gated(k > 0 ? k - 1 : 0);  // util.localmax pads with the edge value
    const float right = gated(k + 1 < bins ? k + 1 : bins - 1);
    if (!(x > left && x >= right)) continue;
    float shift = 0.0f, avg = 0.0f;  // librosa pads both with zeros at bins 0 and bins - 1
    if (k > 0 && k + 1 < bins) {
      avg = 0.5f * (s[k + 1] - s[k - 1]);
      float curvature = 2.0f * s[k] - s[k + 1] - s[k - 1];
      if (std::fabs(curvature) < FLT_MIN) curvature += 1.0f;
      shift = avg / curvature;
    }
    const float skew = 0.5f * avg * shift;
    // (k + shift) is an int64 + float32 sum in numpy, i.e. double; it is stored as float32.
    const float pitch =
        static_cast<float>((static_cast<double>(k) + shift) * config.sr / config.n_fft);
    out->push_back({pitch, s[k] + skew});
  }
}

float MedianFloat32(std::vector<float> v) {
  const size_t n = v.size();
  const size_t mid = n / 2;
  std::nth_element(v.begin(), v.begin() + mid, v.end());
  if (n % 2 == 1) return v[mid];
  const float upper = v[mid];
  const float lower = *std::max_element(v.begin(), v.begin() + mid);
  return (lower + upper) / 2.0f;  // np.mean of the two middle values in float32
}

}  // namespace

double EstimateTuning(const Spectrogram& magnitude, const TuningConfig& config, int num_threads) {
  const int bins = magnitude.num_bins;
  const double fmax = std::min(config.fmax, config.sr / 2);
  // Bins with fmin <= f_k < fmax.
  const double bin_hz = (config.sr / 2) / (bins - 1);  // numpy.linspace(0, sr/2, bins) step
  int k_begin = bins, k_end = 0;
  for (int k = 0; k < bins; ++k) {
    const double f = k * bin_hz;
    if (config.fmin <= f && f < fmax) {
      k_begin = std::min(k_begin, k);
      k_end = k + 1;
    }
  }
  const ChunkPlan plan = PlanChunks(0, magnitude.num_frames, num_threads, 64);
  std::vector<std::vector<Peak>> chunk_peaks(plan.chunks);
  RunChunks(plan, [&](int c, int64_t t0, int64_t t1) {
    for (int64_t t = t0; t < t1; ++t) {
      FramePeaks(magnitude.frame(t), bins, k_begin, k_end, config, &chunk_peaks[c]);
    }
  });
  std::vector<Peak> peaks;
  for (auto& p : chunk_peaks) peaks.insert(peaks.end(), p.begin(), p.end());

  // estimate_tuning: keep the pitches (> 0) whose magnitude reaches the median magnitude.
  std::vector<float> mags;
  mags.reserve(peaks.size());
  for (const Peak& p : peaks) {
    if (p.pitch > 0) mags.push_back(p.magnitude);
  }
  if (mags.empty()) return 0.0;  // librosa warns "empty frequency set" and returns 0
  const float gate = MedianFloat32(std::move(mags));

  // pitch_tuning: residual = (bins_per_octave * log2(f / 27.5)) mod 1, folded to [-0.5, 0.5).
  const int num_hist_bins = static_cast<int>(std::ceil(1.0 / config.resolution));
  std::vector<double> edges(num_hist_bins + 1);  // numpy.linspace(-0.5, 0.5, num_hist_bins + 1)
  const double step = 1.0 / num_hist_bins;
  for (int j = 0; j <= num_hist_bins; ++j) edges[j] = j * step + -0.5;
  edges[num_hist_bins] = 0.5;
  std::vector<int64_t> counts(num_hist_bins, 0);
  int64_t used = 0;
  const float per_octave = static_cast<float>(config.bins_per_octave);
  for (const Peak& p : peaks) {
    if (!(p.pitch > 0) || !(p.magnitude >= gate)) continue;
    float residual = std::fmod(per_octave * std::log2(p.pitch / 27.5f), 1.0f);
    if (residual >= 0.5f) residual -= 1.0f;
    const double r = residual;
    // Bins [e_j, e_j+1), the last one closed: the count numpy's searchsorted-based histogram gives.
    const auto it = std::upper_bound(edges.begin(), edges.end(), r);
    int j = static_cast<int>(it - edges.begin()) - 1;
    if (j == num_hist_bins && r == edges[num_hist_bins]) j = num_hist_bins - 1;
    if (j < 0 || j >= num_hist_bins) continue;
    ++counts[j];
    ++used;
  }
  if (used == 0) return 0.0;
  const int best =
      static_cast<int>(std::max_element(counts.begin(), counts.end()) - counts.begin());
  return edges[best];
}

}  // namespace bailando::audio
