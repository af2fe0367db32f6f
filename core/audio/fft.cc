// Radix-2 complex FFT and the real FFT built on it (double precision throughout).
#include "core/audio/fft.h"

#include <cassert>
#include <cmath>
#include <utility>

namespace bailando::audio {
namespace {

// e^{-2 pi i k / n}, evaluated on the reduced angle so that large k lose no accuracy.
Complex UnitRoot(long k, long n) {
  const double angle = -2.0 * M_PI * static_cast<double>(k % n) / static_cast<double>(n);
  return {std::cos(angle), std::sin(angle)};
}

}  // namespace

bool IsPowerOfTwo(int n) { return n > 0 && (n & (n - 1)) == 0; }

ComplexFft::ComplexFft(int n) : n_(n) {
  assert(IsPowerOfTwo(n));
  int bits = 0;
  while ((1 << bits) < n) ++bits;
  bit_reverse_.resize(n);
  for (int i = 0; i < n; ++i) {
    int r = 0;
    for (int b = 0; b < bits; ++b) r |= ((i >> b) & 1) << (bits - 1 - b);
    bit_reverse_[i] = r;
  }
  twiddles_.reserve(n > 1 ? n - 1 : 0);
  for (int h = 1; h < n; h *= 2) {
    for (int j = 0; j < h; ++j) twiddles_.push_back(UnitRoot(j, 2L * h));
  }
}

void ComplexFft::Forward(Complex* data) const { Transform(data, false); }
void ComplexFft::Inverse(Complex* data) const { Transform(data, true); }

void ComplexFft::Transform(Complex* data, bool inverse) const {
  for (int i = 0; i < n_; ++i) {
    const int r = bit_reverse_[i];
    if (r > i) std::swap(data[i], data[r]);
  }
  // Raw doubles: std::complex's operator* goes through the NaN-checking __muldc3 slow path.
  double* d = reinterpret_cast<double*>(data);
  const double sign = inverse ? -1.0 : 1.0;
  const Complex* stage = twiddles_.data();
  for (int h = 1; h < n_; h *= 2) {
    const double* w = reinterpret_cast<const double*>(stage);
    for (int start = 0; start < n_; start += 2 * h) {
      double* lo = d + 2 * start;
      double* hi = d + 2 * (start + h);
      for (int j = 0; j < h; ++j) {
        const double wr = w[2 * j], wi = sign * w[2 * j + 1];
        const double hr = hi[2 * j], hi_im = hi[2 * j + 1];
        const double tr = wr * hr - wi * hi_im;
        const double ti = wr * hi_im + wi * hr;
        const double lr = lo[2 * j], li = lo[2 * j + 1];
        hi[2 * j] = lr - tr;
        hi[2 * j + 1] = li - ti;
        lo[2 * j] = lr + tr;
        lo[2 * j + 1] = li + ti;
      }
    }
    stage += h;
  }
}

RealFft::RealFft(int n) : n_(n), half_(n / 2) {
  assert(IsPowerOfTwo(n) && n >= 2);
  twiddles_.resize(n / 4 + 1);
  for (int k = 0; k <= n / 4; ++k) twiddles_[k] = UnitRoot(k, n);
}

// With z[m] = x[2m] + i x[2m+1] and Z = FFT_{n/2}(z):
//   E_k = (Z_k + conj Z_{n/2-k}) / 2   (spectrum of the even samples)
//   O_k = -i (Z_k - conj Z_{n/2-k}) / 2 (spectrum of the odd samples)
//   X_k = E_k + W^k O_k,  X_{n/2-k} = conj(E_k - W^k O_k),  W = e^{-2 pi i / n}.
void RealFft::Forward(const double* in, Complex* out) const {
  const int half = n_ / 2;
  for (int m = 0; m < half; ++m) out[m] = Complex(in[2 * m], in[2 * m + 1]);
  half_.Forward(out);
  const Complex z0 = out[0];
  out[0] = Complex(z0.real() + z0.imag(), 0.0);
  out[half] = Complex(z0.real() - z0.imag(), 0.0);
  for (int k = 1; k <= half / 2; ++k) {
    const Complex zk = out[k];
    const Complex zc = std::conj(out[half - k]);
    const double er = 0.5 * (zk.real() + zc.real()), ei = 0.5 * (zk.imag() + zc.imag());
    // O = -i (zk - zc) / 2
    const double orr = 0.5 * (zk.imag() - zc.imag()), oi = -0.5 * (zk.real() - zc.real());
    const double wr = twiddles_[k].real(), wi = twiddles_[k].imag();
    const double pr = wr * orr - wi * oi, pi = wr * oi + wi * orr;  // W^k O
    out[k] = Complex(er + pr, ei + pi);
    out[half - k] = Complex(er - pr, -(ei - pi));
  }
}

void RealFft::Inverse(const Complex* in, double* out, Complex* work) const {
  const int half = n_ / 2;
  {
    const double x0 = in[0].real(), xn = in[half].real();
    work[0] = Complex(0.5 * (x0 + xn), 0.5 * (x0 - xn));
  }
  for (int k = 1; k <= half / 2; ++k) {
    const Complex xk = in[k];
    const Complex xc = std::conj(in[half - k]);
    const double er = 0.5 * (xk.real() + xc.real()), ei = 0.5 * (xk.imag() + xc.imag());
    const double dr = 0.5 * (xk.real() - xc.real()), di = 0.5 * (xk.imag() - xc.imag());
    // O = conj(W^k) (X_k - conj X_{n/2-k}) / 2
    const double wr = twiddles_[k].real(), wi = -twiddles_[k].imag();
    const double orr = wr * dr - wi * di, oi = wr * di + wi * dr;
    work[k] = Complex(er - oi, ei + orr);            // E + i O
    work[half - k] = Complex(er + oi, -ei + orr);    // conj(E) + i conj(O)
  }
  half_.Inverse(work);
  const double scale = 2.0 / n_;
  for (int m = 0; m < half; ++m) {
    out[2 * m] = work[m].real() * scale;
    out[2 * m + 1] = work[m].imag() * scale;
  }
}

}  // namespace bailando::audio
