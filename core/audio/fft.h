// Double-precision FFTs of power-of-two sizes for the feature pipeline (numpy/pocketfft
// conventions). librosa runs every FFT in double and stores the result as single precision; doing
// the same here is what keeps the port within ~1e-7 of the reference (spec section 1).
#pragma once

#include <complex>
#include <utility>
#include <vector>

namespace bailando::audio {

using Complex = std::complex<double>;

bool IsPowerOfTwo(int n);

// In-place complex FFT of size n (a power of two >= 1): bit reversal, then radix-4 passes (one
// radix-2 pass first when log2 n is odd). Immutable after construction, so one instance can be
// shared by threads.
class ComplexFft {
 public:
  explicit ComplexFft(int n);
  int size() const { return n_; }
  // X[k] = sum_m x[m] e^{-2 pi i k m / n}; data has n entries.
  void Forward(Complex* data) const;
  // x[m] = sum_k X[k] e^{+2 pi i k m / n}, unnormalised (numpy's ifft times n).
  void Inverse(Complex* data) const;

 private:
  void Transform(Complex* data, bool inverse) const;

  int n_;
  int bits_ = 0;                            // log2(n)
  std::vector<std::pair<int, int>> swaps_;  // bit-reversal permutation as (i, r) swaps, i < r
  // Per stage of half-length h (1, 2, 4, ...): e^{-2 pi i j / (2h)} for j < h, concatenated.
  std::vector<Complex> twiddles_;
  // The same as (wr, wr, -wi, wi) quadruples for the SIMD butterflies, forward and inverse
  // (conjugated); 16-byte aligned by the allocator.
  std::vector<double> split_forward_, split_inverse_;
  // Pairs of consecutive twiddles for the 256-bit (AVX) pass, used when the CPU has AVX.
  std::vector<double> paired_forward_, paired_inverse_;
};

// Real FFT of size n (a power of two >= 2) through a complex FFT of size n/2.
class RealFft {
 public:
  explicit RealFft(int n);
  int size() const { return n_; }
  int num_bins() const { return n_ / 2 + 1; }
  // numpy.fft.rfft: n reals -> n/2 + 1 bins. `out` may not alias `in`.
  void Forward(const double* in, Complex* out) const;
  // numpy.fft.irfft: n/2 + 1 bins -> n reals, scaled by 1/n. The imaginary parts of the DC and
  // Nyquist bins are ignored, as pocketfft's c2r does. `work` needs n/2 entries.
  void Inverse(const Complex* in, double* out, Complex* work) const;

 private:
  int n_;
  ComplexFft half_;
  std::vector<Complex> twiddles_;  // e^{-2 pi i k / n}, k = 0 .. n/4
  std::vector<double> split_;      // the same as (wr, wr, -wi, wi) for the SSE2 loop
};

}  // namespace bailando::audio
