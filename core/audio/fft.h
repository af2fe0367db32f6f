// Double-precision FFTs of power-of-two sizes for the feature pipeline, in numpy/pocketfft's
// conventions, through FFTW3 (Debian libfftw3). librosa runs every FFT in double and stores the
// result as single precision; doing the same here is what keeps the port within ~1e-7 of the
// reference (docs/feature-spec.md section 1).
//
// Plans are made once per object with FFTW_ESTIMATE, which picks the same algorithm on every run
// (FFTW_MEASURE would time candidates, so results could change bit for bit between runs), and
// executed on buffers of the plan's alignment, so a transform gives the same bits whichever
// thread runs it. The objects are immutable after construction and may be shared by threads.
#pragma once

#include <complex>
#include <memory>

namespace bailando::audio {

using Complex = std::complex<double>;

bool IsPowerOfTwo(int n);

// In-place complex FFT of size n (a power of two >= 1).
class ComplexFft {
 public:
  explicit ComplexFft(int n);
  ~ComplexFft();
  ComplexFft(const ComplexFft&) = delete;
  ComplexFft& operator=(const ComplexFft&) = delete;
  int size() const { return n_; }
  // X[k] = sum_m x[m] e^{-2 pi i k m / n}; data has n entries.
  void Forward(Complex* data) const;
  // x[m] = sum_k X[k] e^{+2 pi i k m / n}, unnormalised (numpy's ifft times n).
  void Inverse(Complex* data) const;

 private:
  struct Plans;
  int n_;
  std::unique_ptr<Plans> plans_;
};

// Real FFT of size n (a power of two >= 2).
class RealFft {
 public:
  explicit RealFft(int n);
  ~RealFft();
  RealFft(const RealFft&) = delete;
  RealFft& operator=(const RealFft&) = delete;
  int size() const { return n_; }
  int num_bins() const { return n_ / 2 + 1; }
  // numpy.fft.rfft: n reals -> n/2 + 1 bins. `out` may not alias `in`.
  void Forward(const double* in, Complex* out) const;
  // numpy.fft.irfft: n/2 + 1 bins -> n reals, scaled by 1/n. The imaginary parts of the DC and
  // Nyquist bins are ignored, as pocketfft's c2r does. `work` needs n/2 entries.
  void Inverse(const Complex* in, double* out, Complex* work) const;

 private:
  struct Plans;
  int n_;
  std::unique_ptr<Plans> plans_;
};

}  // namespace bailando::audio
