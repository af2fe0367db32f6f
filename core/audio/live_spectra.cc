// STFT frames and HPSS masks of a live signal (see header).
#include "core/audio/live_spectra.h"

namespace bailando::audio {

LiveSpectra::LiveSpectra(int n_fft, int hop_length, int past, int harmonic_frames,
                         int percussive_bins)
    : stft_(n_fft, hop_length, StftWindow::kHann),
      signal_(hop_length, past, n_fft / 2),
      hpss_(n_fft / 2 + 1, harmonic_frames, percussive_bins),
      window_(n_fft),
      work_(n_fft),
      spectrum_(n_fft / 2 + 1) {}

bool LiveSpectra::Next(SpectralFrame* frame) {
  if (!signal_.FrameReady(next_)) return false;
  const int n_fft = stft_.n_fft();
  const int bins = stft_.num_bins();
  signal_.Release(next_);
  // The window as a signal of exactly n_fft samples whose frame n_fft / (2 hop) is this frame:
  // Stft::Frame then copies it without padding.
  signal_.Window(next_, n_fft / 2, n_fft / 2, WindowPadding::kReflect, window_.data());
  stft_.Frame(window_, n_fft / (2 * stft_.hop_length()), work_.data(), spectrum_.data());
  frame->index = next_++;
  frame->magnitude.resize(bins);
  frame->mask_harmonic.resize(bins);
  frame->mask_percussive.resize(bins);
  Complex64Magnitudes(spectrum_.data(), bins, frame->magnitude.data());
  hpss_.Push(frame->magnitude.data(), frame->mask_harmonic.data(), frame->mask_percussive.data());
  return true;
}

}  // namespace bailando::audio
