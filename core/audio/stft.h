// Short-time Fourier transform and its inverse as librosa 0.8.1 computes them (center=True,
// pad_mode='reflect'): docs/feature-spec.md section 3 (analysis) and section 7 (istft).
#pragma once

#include <cstdint>
#include <vector>

#include "absl/types/span.h"
#include "core/audio/fft.h"

namespace bailando::audio {

enum class StftWindow { kHann, kRectangular };

// Frames t = 0 .. 1 + n / hop_length - 1, frame t centred on sample t * hop_length.
int64_t NumStftFrames(int64_t num_samples, int hop_length);

class Stft {
 public:
  // n_fft: a power of two; the window spans the whole frame (win_length = n_fft).
  Stft(int n_fft, int hop_length, StftWindow window);
  int n_fft() const { return n_fft_; }
  int hop_length() const { return hop_length_; }
  int num_bins() const { return n_fft_ / 2 + 1; }

  // Spectrum of frame t of y (n_fft / 2 reflect padding on both sides), in double precision.
  // work: n_fft doubles; out: num_bins().
  void Frame(absl::Span<const float> y, int64_t t, double* work, Complex* out) const;

 private:
  int n_fft_, hop_length_;
  std::vector<double> window_;  // empty for rectangular
  RealFft fft_;
};

// Magnitudes |X| of a whole STFT, frame-major (T, num_bins) float32. Each bin is rounded to
// complex64 first and its modulus taken in single precision, exactly where librosa stores them.
struct Spectrogram {
  int64_t num_frames = 0;
  int num_bins = 0;
  std::vector<float> values;

  const float* frame(int64_t t) const { return values.data() + t * num_bins; }
  float* frame(int64_t t) { return values.data() + t * num_bins; }
};

Spectrogram MagnitudeSpectrogram(absl::Span<const float> y, const Stft& stft, int num_threads);
// The same into *out, reusing its storage (the pipeline computes three same-sized spectrograms).
void ComputeMagnitudeSpectrogram(absl::Span<const float> y, const Stft& stft, int num_threads,
                                 Spectrogram* out);

// |z| of z rounded to complex64, in float32, the way numpy's abs computes it on a complex64 array.
float Complex64Magnitude(const Complex& z);
// The same for n values (vectorised; uses hardware FMA where the CPU has it, same results).
void Complex64Magnitudes(const Complex* z, int n, float* out);

// librosa.istft(center=True, window='hann', length=None) split into pieces so that callers can
// synthesise frames in parallel. Output sample s (0 <= s < hop*(T-1)) sits at s + n_fft/2 of the
// overlap-add buffer, i.e. the n_fft/2 centring pad is already dropped.
class InverseStft {
 public:
  InverseStft(int n_fft, int hop_length);
  int n_fft() const { return n_fft_; }
  int hop_length() const { return hop_length_; }
  // hann * irfft(spectrum) -> frame (n_fft doubles). work: n_fft / 2 complex.
  void SynthesizeFrame(const Complex* spectrum, double* frame, Complex* work) const;
  // Overlap-adds synthesised frame t (float32 accumulation, as librosa's buffer) into the output
  // samples [lo, hi) only; out[0] holds output sample out_begin (out_begin <= lo).
  void AddFrame(const double* frame, int64_t t, float* out, int64_t out_begin, int64_t lo,
                int64_t hi) const;
  // Divides out[lo, hi) by the Hann sum of squares of a num_frames-frame STFT wherever that sum
  // exceeds FLT_MIN (librosa's window_sumsquare, accumulated in float32).
  void Normalize(float* out, int64_t lo, int64_t hi, int64_t num_frames) const;

 private:
  int n_fft_, hop_length_;
  std::vector<double> window_;
  std::vector<double> window_squared_;
  RealFft fft_;
};

}  // namespace bailando::audio
