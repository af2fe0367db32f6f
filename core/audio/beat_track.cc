// Tempo (log-normal prior over the mean autocorrelation) and Ellis' beat DP with librosa's
// bookkeeping: first-onset backlinks of -1, the local-max median rule for the last beat, and the
// trim whose slice end drops the last strong beat.
#include "core/audio/beat_track.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/audio/tempogram.h"
#include "core/audio/window.h"

namespace bailando::audio {
namespace {

// onset / std(onset, ddof=1) in float32 (numpy keeps the float32 dtype), or onset if std is 0.
std::vector<float> NormalizeOnsets(absl::Span<const float> onset) {
  const int64_t n = static_cast<int64_t>(onset.size());
  std::vector<float> z(onset.begin(), onset.end());
  if (n < 2) return z;
  double mean = 0.0;
  for (float v : onset) mean += v;
  mean /= n;
  double ss = 0.0;
  for (float v : onset) ss += (v - mean) * (v - mean);
  const float sd = static_cast<float>(std::sqrt(ss / (n - 1)));
  if (sd > 0) {
    for (float& v : z) v /= sd;
  }
  return z;
}

// scipy.signal.convolve(z, g, 'same') with g symmetric of length 2p + 1: ls[t] = sum_j z[t-j] g[j].
std::vector<double> LocalScore(absl::Span<const float> onset, int64_t period) {
  const std::vector<float> z = NormalizeOnsets(onset);
  const int64_t n = static_cast<int64_t>(z.size());
  const std::vector<double> g = BeatLocalScoreKernel(period);
  std::vector<double> ls(n, 0.0);
  for (int64_t t = 0; t < n; ++t) {
    double acc = 0.0;
    const int64_t j_lo = std::max<int64_t>(-period, t - (n - 1));
    const int64_t j_hi = std::min<int64_t>(period, t);
    for (int64_t j = j_lo; j <= j_hi; ++j) acc += static_cast<double>(z[t - j]) * g[j + period];
    ls[t] = acc;
  }
  return ls;
}

// util.localmax: x[t] > x[t-1] and x[t] >= x[t+1], ends replicated.
bool IsLocalMax(const std::vector<double>& x, int64_t t) {
  const int64_t n = static_cast<int64_t>(x.size());
  const double left = x[t > 0 ? t - 1 : 0];
  const double right = x[t + 1 < n ? t + 1 : n - 1];
  return x[t] > left && x[t] >= right;
}

double Median(std::vector<double> v) {
  const size_t mid = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + mid, v.end());
  if (v.size() % 2 == 1) return v[mid];
  const double lower = *std::max_element(v.begin(), v.begin() + mid);
  return (lower + v[mid]) / 2.0;
}

}  // namespace

std::vector<double> BeatLocalScoreKernel(int64_t period) {
  std::vector<double> g(2 * period + 1);
  for (int64_t j = -period; j <= period; ++j) {
    const double x = static_cast<double>(j) * 32.0 / static_cast<double>(period);
    g[j + period] = std::exp(-0.5 * (x * x));
  }
  return g;
}

std::vector<double> BeatTransitionWeights(int64_t period, double tightness) {
  const int64_t d_first = BeatFirstOffset(period);
  const int64_t d_last = -static_cast<int64_t>(std::nearbyint(period / 2.0));
  std::vector<double> weight;
  for (int64_t d = d_first; d <= d_last; ++d) {
    const double r = std::log(static_cast<double>(-d) / period);
    weight.push_back(-tightness * r * r);
  }
  return weight;
}

int64_t TempoWindowFrames(const TempoConfig& config) {
  // time_to_frames(ac_size): samples = int(ac_size * sr), frames = samples // hop.
  return static_cast<int64_t>(config.ac_size_seconds * config.sr) / config.hop_length;
}

double TempoFromAutocorrelation(absl::Span<const double> mean_autocorrelation,
                                const TempoConfig& config) {
  const int64_t win = static_cast<int64_t>(mean_autocorrelation.size());
  int64_t best = -1;
  double best_score = -std::numeric_limits<double>::infinity();
  bool below_max = false;  // lags before the first BPM < max_tempo get a -inf prior
  for (int64_t l = 1; l < win; ++l) {
    const double bpm = 60.0 * config.sr / (config.hop_length * static_cast<double>(l));
    below_max = below_max || bpm < config.max_tempo;
    if (!below_max) continue;
    const double prior = (std::log2(bpm) - std::log2(config.start_bpm)) / config.std_bpm;
    const double score = std::log1p(1e6 * mean_autocorrelation[l]) + -0.5 * (prior * prior);
    if (score > best_score) {
      best_score = score;
      best = l;
    }
  }
  return best > 0 ? 60.0 * config.sr / (config.hop_length * static_cast<double>(best)) : 0.0;
}

TempoEstimate EstimateTempo(absl::Span<const float> onset, const TempoConfig& config,
                            int num_threads) {
  TempoEstimate est;
  est.mean_autocorrelation =
      MeanTempogram(onset, static_cast<int>(TempoWindowFrames(config)), num_threads);
  est.bpm = TempoFromAutocorrelation(est.mean_autocorrelation, config);
  return est;
}

BeatTrack TrackBeats(absl::Span<const float> onset, const TempoConfig& config, double tightness,
                     int num_threads) {
  BeatTrack out;
  const int64_t n = static_cast<int64_t>(onset.size());
  if (std::none_of(onset.begin(), onset.end(), [](float v) { return v != 0.0f; })) return out;

  const TempoEstimate tempo = EstimateTempo(onset, config, num_threads);
  out.mean_autocorrelation = tempo.mean_autocorrelation;
  out.bpm = tempo.bpm;
  if (!(tempo.bpm > 0)) return out;
  const double fft_res = config.sr / config.hop_length;
  out.period = static_cast<int64_t>(std::nearbyint(60.0 * fft_res / tempo.bpm));  // round half even
  const int64_t p = out.period;

  out.local_score = LocalScore(onset, p);
  const std::vector<double>& ls = out.local_score;
  const double ls_max = *std::max_element(ls.begin(), ls.end());

  // Predecessor offsets d = -2p .. -rint(p/2) with weight -tightness ln^2(-d/p).
  const int64_t d_first = BeatFirstOffset(p);
  const std::vector<double> weight = BeatTransitionWeights(p, tightness);
  out.cumulative_score.assign(n, 0.0);
  out.backlink.assign(n, 0);
  bool first_beat = true;
  for (int64_t t = 0; t < n; ++t) {
    // Offsets reaching before frame 0 keep their weight alone (librosa's z_pad), not -inf.
    int64_t best_i = 0;
    double best = -std::numeric_limits<double>::infinity();
    for (size_t i = 0; i < weight.size(); ++i) {
      const int64_t prev = t + d_first + static_cast<int64_t>(i);
      const double cand = weight[i] + (prev >= 0 ? out.cumulative_score[prev] : 0.0);
      if (cand > best) {
        best = cand;
        best_i = static_cast<int64_t>(i);
      }
    }
    out.cumulative_score[t] = ls[t] + best;
    if (first_beat && ls[t] < 0.01 * ls_max) {
      out.backlink[t] = -1;
    } else {
      out.backlink[t] = t + d_first + best_i;
      first_beat = false;
    }
  }

  // Last beat: the latest local maximum of cum whose double exceeds the median of the maxima.
  const std::vector<double>& cum = out.cumulative_score;
  std::vector<double> maxima;
  for (int64_t t = 0; t < n; ++t) {
    if (IsLocalMax(cum, t)) maxima.push_back(cum[t]);
  }
  if (maxima.empty()) return out;
  const double median = Median(maxima);
  int64_t last = -1;
  for (int64_t t = n - 1; t >= 0; --t) {
    if ((IsLocalMax(cum, t) ? cum[t] : 0.0) * 2 > median) {  // cumscore * maxes * 2 > median
      last = t;
      break;
    }
  }
  if (last < 0) return out;
  out.last_beat_before_trim = last;
  std::vector<int64_t> beats{last};
  while (out.backlink[beats.back()] >= 0) beats.push_back(out.backlink[beats.back()]);
  std::reverse(beats.begin(), beats.end());

  // Trim: smooth ls[beats] with a 5-tap symmetric Hann ('same'), threshold half its RMS, keep
  // beats[first above : last above] (slice end exclusive, as librosa).
  const std::vector<double> hann5 = HannSymmetric(5);
  const int64_t nb = static_cast<int64_t>(beats.size());
  std::vector<double> smooth(nb, 0.0);
  for (int64_t i = 0; i < nb; ++i) {
    for (int j = -2; j <= 2; ++j) {
      const int64_t k = i - j;
      if (k >= 0 && k < nb) smooth[i] += ls[beats[k]] * hann5[j + 2];
    }
  }
  double mean_sq = 0.0;
  for (double s : smooth) mean_sq += s * s;
  mean_sq /= nb;
  const double threshold = 0.5 * std::sqrt(mean_sq);
  int64_t first_valid = -1, last_valid = -1;
  for (int64_t i = 0; i < nb; ++i) {
    if (smooth[i] > threshold) {
      if (first_valid < 0) first_valid = i;
      last_valid = i;
    }
  }
  // librosa raises when no beat passes the threshold; an empty beat list is the faithful outcome
  // for the feature column.
  if (first_valid >= 0)
    out.beat_frames.assign(beats.begin() + first_valid, beats.begin() + last_valid);
  return out;
}

}  // namespace bailando::audio
