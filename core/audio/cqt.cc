// CQT: per octave, sparse FFT-domain filters (built as librosa's constant_q + __cqt_filter_fft)
// applied to a rectangular-window STFT of the octave's signal; the signal is halved by the resampy
// decimator between octaves.
#include "core/audio/cqt.h"

#include <algorithm>
#include <cmath>
#include <complex>
#include <numeric>

#include "absl/strings/str_cat.h"
#include "core/audio/fft.h"
#include "core/audio/resampy_halfband.h"
#include "core/audio/stft.h"
#include "core/audio/window.h"
#include "core/common/parallel_for.h"

namespace bailando::audio {
namespace {

// librosa.filters.WINDOW_BANDWIDTHS['hann'] (3n / (2(n - 1)) of a symmetric Hann, n = 8193).
constexpr double kHannBandwidth = 1.50018310546875;
// resampy 0.2.2 kaiser_fast roll-off (librosa's BW_FASTEST).
constexpr double kKaiserFastRolloff = 0.85;

using ComplexF = std::complex<float>;

// One octave's filters in the FFT domain, one sparse row per tone (CSR, ascending bins).
struct SparseBasis {
  int n_fft = 0;
  std::vector<int> row_start;  // (n_filters + 1,)
  std::vector<int> bins;
  std::vector<ComplexF> weights;  // complex64, as librosa's sparse matrix
};

// librosa __cqt_filter_fft(sr, fmin, n_filters, ...) followed by `*= sqrt(2^octave)`.
SparseBasis BuildOctaveBasis(double sr, double fmin, int n_filters, const CqtConfig& config,
                             double q, int octave) {
  std::vector<double> lengths(n_filters), freqs(n_filters);
  for (int k = 0; k < n_filters; ++k) {
    freqs[k] = fmin * std::pow(2.0, static_cast<double>(k) / config.bins_per_octave);
    lengths[k] = q * sr / freqs[k];
  }
  const double max_len = *std::max_element(lengths.begin(), lengths.end());
  const int n_fft = static_cast<int>(std::pow(2.0, std::ceil(std::log2(max_len))));
  const ComplexFft fft(n_fft);
  const int num_bins = n_fft / 2 + 1;
  // `fft_basis[:] *= sqrt(2**i)` runs in complex64 (numpy casts the scalar to the array's type).
  const float octave_scale = static_cast<float>(std::sqrt(std::pow(2.0, octave)));

  SparseBasis basis;
  basis.n_fft = n_fft;
  basis.row_start.push_back(0);
  std::vector<Complex> atom(n_fft);
  std::vector<double> mags(num_bins), sorted(num_bins);
  for (int k = 0; k < n_filters; ++k) {
    // Atom: e^{2 pi i f n / sr} for n = floor(-L/2) .. floor(L/2) - 1, Hann-windowed,
    // L1-normalised.
    const double len = lengths[k];
    const int64_t n_first = static_cast<int64_t>(std::floor(-len / 2));
    const int64_t n_end = static_cast<int64_t>(std::floor(len / 2));
    const int taps = static_cast<int>(n_end - n_first);
    const std::vector<double> hann = HannPeriodic(taps);
    std::vector<Complex> sig(taps);
    double l1 = 0.0;
    for (int j = 0; j < taps; ++j) {
      const double phase = static_cast<double>(n_first + j) * 2.0 * M_PI * freqs[k] / sr;
      sig[j] = Complex(std::cos(phase), std::sin(phase)) * hann[j];
      l1 += std::abs(sig[j]);
    }
    // Centred in n_fft zeros, stored as complex64, rescaled by L / n_fft (in complex128 then cast).
    std::fill(atom.begin(), atom.end(), Complex(0.0, 0.0));
    const int offset = (n_fft - taps) / 2;
    const double rescale = len / n_fft;
    for (int j = 0; j < taps; ++j) {
      const ComplexF stored(sig[j] / l1);
      const ComplexF rescaled(Complex(stored) * rescale);
      atom[offset + j] = Complex(rescaled);
    }
    fft.Forward(atom.data());
    // Sparsify: drop the smallest entries that together hold < `sparsity` of the row's L1 mass.
    double norm = 0.0;
    for (int b = 0; b < num_bins; ++b) {
      mags[b] = std::abs(atom[b]);
      norm += mags[b];
    }
    sorted = mags;
    std::sort(sorted.begin(), sorted.end());
    double cumulative = 0.0;
    int threshold_index = 0;
    for (int b = 0; b < num_bins; ++b) {
      cumulative += sorted[b] / norm;
      if (!(cumulative < config.sparsity)) {
        threshold_index = b;
        break;
      }
    }
    const double keep_from = sorted[threshold_index];
    for (int b = 0; b < num_bins; ++b) {
      if (mags[b] >= keep_from) {
        const ComplexF w(atom[b]);
        basis.bins.push_back(b);
        basis.weights.push_back(w * octave_scale);
      }
    }
    basis.row_start.push_back(static_cast<int>(basis.bins.size()));
  }
  return basis;
}

}  // namespace

absl::StatusOr<CqtMagnitude> ComputeCqtMagnitude(absl::Span<const float> y, const CqtConfig& config,
                                                 int num_threads) {
  const int bpo = config.bins_per_octave;
  const int n_octaves = (config.n_bins + bpo - 1) / bpo;
  const int n_filters = std::min(bpo, config.n_bins);
  const double alpha = std::pow(2.0, 1.0 / bpo) - 1.0;
  const double q = config.filter_scale / alpha;
  const double fmin = config.fmin * std::pow(2.0, config.tuning / bpo);
  auto cqt_frequency = [&](int b) { return fmin * std::pow(2.0, static_cast<double>(b) / bpo); };
  const double fmin_top =
      cqt_frequency(config.n_bins - n_filters);  // lowest tone of the top octave
  const double fmax_top = cqt_frequency(config.n_bins - 1);

  // librosa's resampler choice and early-downsampling count; only the plain kaiser_fast path is
  // implemented (what both Bailando profiles take, spec 8.2 and 14.1).
  const double nyquist = config.sr / 2.0;
  const double filter_cutoff = fmax_top * (1 + 0.5 * kHannBandwidth / q);
  if (filter_cutoff > nyquist) {
    return absl::InvalidArgumentError("CQT: filter pass-band lies beyond Nyquist");
  }
  if (!(filter_cutoff < kKaiserFastRolloff * nyquist)) {
    return absl::InvalidArgumentError(
        "CQT: these settings need librosa's kaiser_best path (not implemented)");
  }
  int hop_twos = 0;
  for (int h = config.hop_length; h > 0 && h % 2 == 0; h /= 2) ++hop_twos;
  if (hop_twos < n_octaves - 1) {
    return absl::InvalidArgumentError(absl::StrCat("CQT: hop_length must be a multiple of 2^",
                                                   n_octaves - 1, " for ", n_octaves, " octaves"));
  }
  const int early1 = std::max(
      0,
      static_cast<int>(std::ceil(std::log2(kKaiserFastRolloff * nyquist / filter_cutoff)) - 1) - 1);
  const int early2 = std::max(0, hop_twos - n_octaves + 1);
  if (std::min(early1, early2) > 0) {
    return absl::InvalidArgumentError(
        "CQT: these settings need early downsampling (not implemented)");
  }

  CqtMagnitude out;
  out.n_bins = config.n_bins;
  out.num_frames = NumStftFrames(static_cast<int64_t>(y.size()), config.hop_length);
  const int64_t num_frames = out.num_frames;
  out.values.resize(static_cast<size_t>(config.n_bins) * num_frames);
  // scale=True divides bin b by sqrt(Q sr / f_b) (filter lengths at the original rate).
  std::vector<double> inv_sqrt_length(config.n_bins);
  for (int b = 0; b < config.n_bins; ++b) {
    inv_sqrt_length[b] = 1.0 / std::sqrt(q * config.sr / cqt_frequency(b));
  }

  const ResampyHalfband halfband;
  std::vector<float> octave_signal(y.begin(), y.end());
  double sr = config.sr;
  int hop = config.hop_length;
  for (int octave = 0; octave < n_octaves; ++octave) {
    if (octave > 0) {
      if (octave_signal.size() < 2) {
        return absl::InvalidArgumentError("CQT: signal too short for the octave count");
      }
      octave_signal = halfband.DownsampleScaled(octave_signal, num_threads);
      sr /= 2.0;
      hop /= 2;
    }
    const SparseBasis basis =
        BuildOctaveBasis(sr, fmin_top * std::pow(2.0, -octave), n_filters, config, q, octave);
    // Octave o fills the rows just below octave o - 1 (top octave first); a partial lowest octave
    // keeps its highest filters.
    const int row_end = config.n_bins - octave * n_filters;
    const int rows = std::min(n_filters, row_end);
    const int first_filter = n_filters - rows;
    const Stft stft(basis.n_fft, hop, StftWindow::kRectangular);
    ParallelFor(0, num_frames, num_threads, 32, [&](int64_t t0, int64_t t1) {
      std::vector<double> work(basis.n_fft);
      std::vector<Complex> spectrum(stft.num_bins());
      for (int64_t t = t0; t < t1; ++t) {
        stft.Frame(octave_signal, t, work.data(), spectrum.data());
        for (int r = 0; r < rows; ++r) {
          const int f = first_filter + r;
          Complex acc(0.0, 0.0);
          for (int e = basis.row_start[f]; e < basis.row_start[f + 1]; ++e) {
            // D is stored as complex64 by librosa's stft.
            const Complex d(static_cast<float>(spectrum[basis.bins[e]].real()),
                            static_cast<float>(spectrum[basis.bins[e]].imag()));
            const Complex w(basis.weights[e]);
            acc += Complex(w.real() * d.real() - w.imag() * d.imag(),
                           w.real() * d.imag() + w.imag() * d.real());
          }
          // The stacked response is complex64; C = |V| in single precision.
          const int b = row_end - rows + r;
          const Complex v(static_cast<float>(acc.real() * inv_sqrt_length[b]),
                          static_cast<float>(acc.imag() * inv_sqrt_length[b]));
          out.values[static_cast<size_t>(b) * num_frames + t] = Complex64Magnitude(v);
        }
      }
    });
  }

  return out;
}

}  // namespace bailando::audio
