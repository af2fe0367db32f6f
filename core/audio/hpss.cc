// HPSS in frame blocks: median filters, soft masks and the inverse STFT run per block, in parallel
// over contiguous frame ranges; nothing of size (T, bins) is allocated besides the input magnitude.
#include "core/audio/hpss.h"

#include <algorithm>
#include <cfloat>

#include "core/audio/median_filter.h"
#include "core/common/parallel_for.h"

namespace bailando::audio {
namespace {

constexpr int64_t kBlockFrames = 128;  // frames per median block: amortises the window sorts

// The part of one chunk's overlap-add that lands in the next chunk's samples: the complete,
// in-order float32 prefix of those samples' sums (no earlier frame reaches them).
struct Spill {
  int64_t begin = 0;
  std::vector<float> harmonic, percussive;
};

// A chunk's own contributions to its first n_fft - hop samples, one row per frame, kept apart
// so that they can be added after the previous chunk's spill, in frame order, as librosa's single
// float32 buffer would have them.
struct Deferred {
  int64_t begin = 0, end = 0;  // the samples [begin, end)
  int64_t first_frame = 0;
  int frames = 0;
  std::vector<double> harmonic, percussive;  // (frames, end - begin)
};

}  // namespace

HpssResult Hpss(absl::Span<const float> y, const Spectrogram& magnitude, const Stft& stft,
                int kernel_size, int num_threads) {
  const int64_t n = static_cast<int64_t>(y.size());
  const int64_t num_frames = magnitude.num_frames;
  const int bins = magnitude.num_bins;
  const int n_fft = stft.n_fft();
  const int hop = stft.hop_length();
  const int64_t out_len = hop * (num_frames - 1);  // istft without `length`; then fix_length to N
  const InverseStft istft(n_fft, hop);

  HpssResult result;
  result.harmonic.assign(n, 0.0f);
  result.percussive.assign(n, 0.0f);

  // Frame t overlap-adds into output samples [t*hop - n_fft/2, t*hop + n_fft/2). Frames [t0, t1)
  // own the samples [t0*hop - n_fft/2, t1*hop - n_fft/2); what they write beyond that (n_fft - hop
  // samples) goes to a spill buffer, and what their first frames write into their first n_fft - hop
  // samples is deferred. After the join each deferred head is added onto the previous chunk's
  // spill frame by frame, which gives every sample exactly the float32 sum a single sequential pass
  // computes: the output does not depend on the number of threads.
  auto owned_begin = [&](int64_t t) {
    return std::clamp<int64_t>(t * hop - n_fft / 2, 0, out_len);
  };
  const ChunkPlan plan = PlanChunks(0, num_frames, num_threads, 2 * kernel_size);
  std::vector<Spill> spills(plan.chunks);
  std::vector<Deferred> heads(plan.chunks);

  RunChunks(plan, [&](int chunk, int64_t t0, int64_t t1) {
    // The last chunk owns everything up to the end (no spill).
    const int64_t lo = owned_begin(t0), hi = chunk + 1 == plan.chunks ? out_len : owned_begin(t1);
    Spill& spill = spills[chunk];
    spill.begin = hi;
    const int64_t spill_end = std::min<int64_t>(hi + (n_fft - hop), out_len);
    spill.harmonic.assign(spill_end - hi, 0.0f);
    spill.percussive.assign(spill_end - hi, 0.0f);
    Deferred& head = heads[chunk];
    head.begin = head.end = lo;
    if (chunk > 0) {
      head.end = std::min<int64_t>(lo + (n_fft - hop), hi);
      head.first_frame = t0;
      head.frames = n_fft / hop;
      head.harmonic.assign(static_cast<size_t>(head.frames) * (head.end - head.begin), 0.0);
      head.percussive.assign(head.harmonic.size(), 0.0);
    }

    std::vector<float> harm_block(static_cast<size_t>(kBlockFrames) * bins);
    std::vector<float> perc_row(bins);
    std::vector<double> work(n_fft), frame_h(n_fft), frame_p(n_fft);
    std::vector<Complex> spectrum(bins), spec_h(bins), spec_p(bins), ifft_work(n_fft / 2);
    for (int64_t b0 = t0; b0 < t1; b0 += kBlockFrames) {
      const int64_t b1 = std::min(b0 + kBlockFrames, t1);
      MedianFilterColumns(magnitude.values.data(), num_frames, bins, kernel_size, b0, b1,
                          harm_block.data());
      for (int64_t t = b0; t < b1; ++t) {
        const float* harm = harm_block.data() + (t - b0) * bins;
        MedianFilterRow(magnitude.frame(t), bins, kernel_size, perc_row.data());
        stft.Frame(y, t, work.data(), spectrum.data());
        for (int k = 0; k < bins; ++k) {
          float mask_h, mask_p;
          SoftMasks(harm[k], perc_row[k], &mask_h, &mask_p);
          // librosa holds the STFT as complex64 and the masked parts too.
          const double re = static_cast<float>(spectrum[k].real());
          const double im = static_cast<float>(spectrum[k].imag());
          spec_h[k] = Complex(static_cast<float>(re * mask_h), static_cast<float>(im * mask_h));
          spec_p[k] = Complex(static_cast<float>(re * mask_p), static_cast<float>(im * mask_p));
        }
        istft.SynthesizeFrame(spec_h.data(), frame_h.data(), ifft_work.data());
        istft.SynthesizeFrame(spec_p.data(), frame_p.data(), ifft_work.data());
        istft.AddFrame(frame_h.data(), t, result.harmonic.data(), 0, head.end, hi);
        istft.AddFrame(frame_p.data(), t, result.percussive.data(), 0, head.end, hi);
        if (t - head.first_frame < head.frames) {
          const int64_t start = t * hop - n_fft / 2;  // output index of frame[0]
          const int64_t width = head.end - head.begin;
          const size_t row = static_cast<size_t>(t - head.first_frame) * width;
          for (int64_t s = std::max(head.begin, start); s < std::min(head.end, start + n_fft);
               ++s) {
            head.harmonic[row + (s - head.begin)] = frame_h[s - start];
            head.percussive[row + (s - head.begin)] = frame_p[s - start];
          }
        }
        if (spill_end > hi) {
          istft.AddFrame(frame_h.data(), t, spill.harmonic.data(), hi, hi, spill_end);
          istft.AddFrame(frame_p.data(), t, spill.percussive.data(), hi, hi, spill_end);
        }
      }
    }
  });
  for (int c = 1; c < plan.chunks; ++c) {
    const Spill& prefix = spills[c - 1];
    const Deferred& head = heads[c];
    const int64_t width = head.end - head.begin;
    for (int64_t s = head.begin; s < head.end; ++s) {
      float h = prefix.harmonic[s - prefix.begin], p = prefix.percussive[s - prefix.begin];
      for (int f = 0; f < head.frames; ++f) {
        const int64_t start = (head.first_frame + f) * hop - n_fft / 2;
        if (s < start || s >= start + n_fft) continue;  // frame f does not reach sample s
        const size_t i = static_cast<size_t>(f) * width + (s - head.begin);
        h = static_cast<float>(static_cast<double>(h) + head.harmonic[i]);
        p = static_cast<float>(static_cast<double>(p) + head.percussive[i]);
      }
      result.harmonic[s] = h;
      result.percussive[s] = p;
    }
  }
  ParallelFor(0, out_len, num_threads, 4096, [&](int64_t s0, int64_t s1) {
    istft.Normalize(result.harmonic.data(), s0, s1, num_frames);
    istft.Normalize(result.percussive.data(), s0, s1, num_frames);
  });
  return result;
}

}  // namespace bailando::audio
