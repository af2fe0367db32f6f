// Radix-2 complex FFT and the real FFT built on it (double precision throughout).
#include "core/audio/fft.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <utility>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#include <immintrin.h>
#define BAILANDO_FFT_AVX 1
#endif

namespace bailando::audio {
namespace {

// e^{-2 pi i k / n}, evaluated on the reduced angle so that large k lose no accuracy.
Complex UnitRoot(long k, long n) {
  const double angle = -2.0 * M_PI * static_cast<double>(k % n) / static_cast<double>(n);
  return {std::cos(angle), std::sin(angle)};
}

#if defined(BAILANDO_FFT_AVX)
// One radix-4 pass of ComplexFft::Transform (half-lengths h and 2h, h even) doing two butterflies
// per 256-bit register. Per element it performs exactly the SSE2 pass's operations, so the result
// does not depend on which path ran. paired: twiddles as (wr_j, wr_j, wr_j+1, wr_j+1, -wi_j, wi_j,
// -wi_j+1, wi_j+1) for the half-length-h stage, followed by the half-length-2h stage.
// Two complex products a * w at once (w as paired above).
__attribute__((target("avx"))) inline __m256d ComplexMulAvx(__m256d a, const double* w) {
  const __m256d swapped = _mm256_permute_pd(a, 0x5);  // (ai, ar) in each complex
  return _mm256_add_pd(_mm256_mul_pd(a, _mm256_loadu_pd(w)),
                       _mm256_mul_pd(swapped, _mm256_loadu_pd(w + 4)));
}

__attribute__((target("avx"))) void RadixFourPassAvx(double* d, int n, int h, const double* pair2,
                                                     const double* pair4, bool inverse) {
  const __m256d neg_imag = _mm256_set_pd(-0.0, 0.0, -0.0, 0.0);
  const __m256d negate = _mm256_set1_pd(inverse ? -0.0 : 0.0);
  for (int start = 0; start < n; start += 4 * h) {
    double* p0 = d + 2 * start;
    double* p1 = p0 + 2 * h;
    double* p2 = p1 + 2 * h;
    double* p3 = p2 + 2 * h;
    for (int j = 0; j < h; j += 2) {
      const __m256d a0 = _mm256_loadu_pd(p0 + 2 * j), a1 = _mm256_loadu_pd(p1 + 2 * j);
      const __m256d a2 = _mm256_loadu_pd(p2 + 2 * j), a3 = _mm256_loadu_pd(p3 + 2 * j);
      const __m256d t1 = ComplexMulAvx(a1, pair2 + 4 * j), t3 = ComplexMulAvx(a3, pair2 + 4 * j);
      const __m256d b0 = _mm256_add_pd(a0, t1), b1 = _mm256_sub_pd(a0, t1);
      const __m256d b2 = _mm256_add_pd(a2, t3), b3 = _mm256_sub_pd(a2, t3);
      const __m256d u2 = ComplexMulAvx(b2, pair4 + 4 * j), v3 = ComplexMulAvx(b3, pair4 + 4 * j);
      const __m256d u3 = _mm256_xor_pd(_mm256_xor_pd(_mm256_permute_pd(v3, 0x5), neg_imag), negate);
      _mm256_storeu_pd(p0 + 2 * j, _mm256_add_pd(b0, u2));
      _mm256_storeu_pd(p2 + 2 * j, _mm256_sub_pd(b0, u2));
      _mm256_storeu_pd(p1 + 2 * j, _mm256_add_pd(b1, u3));
      _mm256_storeu_pd(p3 + 2 * j, _mm256_sub_pd(b1, u3));
    }
  }
}

bool CpuHasAvx() {
  static const bool has_avx = __builtin_cpu_supports("avx");
  return has_avx;
}
#endif

}  // namespace

bool IsPowerOfTwo(int n) { return n > 0 && (n & (n - 1)) == 0; }

ComplexFft::ComplexFft(int n) : n_(n) {
  assert(IsPowerOfTwo(n));
  int bits = 0;
  while ((1 << bits) < n) ++bits;
  bits_ = bits;
  for (int i = 0; i < n; ++i) {
    int r = 0;
    for (int b = 0; b < bits; ++b) r |= ((i >> b) & 1) << (bits - 1 - b);
    if (r > i) swaps_.emplace_back(i, r);
  }
  twiddles_.reserve(n > 1 ? n - 1 : 0);
  for (int h = 1; h < n; h *= 2) {
    for (int j = 0; j < h; ++j) twiddles_.push_back(UnitRoot(j, 2L * h));
  }
  for (const Complex& w : twiddles_) {
    for (auto [table, wi] :
         {std::pair{&split_forward_, w.imag()}, std::pair{&split_inverse_, -w.imag()}}) {
      table->insert(table->end(), {w.real(), w.real(), -wi, wi});
    }
  }
  // The same twiddles paired for the AVX pass: stage h occupies entries h - 1 .. 2h - 2, i.e.
  // doubles 4 (h - 1) .. 4 (2h - 1); each pair (j, j + 1) of an even-length stage fills its 8
  // doubles.
  for (auto [table, sign] : {std::pair{&paired_forward_, 1.0}, std::pair{&paired_inverse_, -1.0}}) {
    table->assign(4 * twiddles_.size(), 0.0);
    for (int h = 2; h < n; h *= 2) {
      for (int j = 0; j < h; j += 2) {
        const Complex w0 = twiddles_[h - 1 + j], w1 = twiddles_[h - 1 + j + 1];
        const double wi0 = sign * w0.imag(), wi1 = sign * w1.imag();
        double* q = table->data() + 4 * (h - 1 + j);
        const double values[8] = {w0.real(), w0.real(), w1.real(), w1.real(), -wi0, wi0, -wi1, wi1};
        std::copy(values, values + 8, q);
      }
    }
  }
}

void ComplexFft::Forward(Complex* data) const { Transform(data, false); }
void ComplexFft::Inverse(Complex* data) const { Transform(data, true); }

void ComplexFft::Transform(Complex* data, bool inverse) const {
  for (const auto& [i, r] : swaps_) std::swap(data[i], data[r]);
  // Raw doubles: std::complex's operator* goes through the NaN-checking __muldc3 slow path.
  double* d = reinterpret_cast<double*>(data);
  const double sign = inverse ? -1.0 : 1.0;
  int h = 1;
  const Complex* stage = twiddles_.data();  // twiddles of the stage with half-length h
  if (bits_ % 2 == 1) {                     // one radix-2 stage first when log2(n) is odd
    for (int start = 0; start < n_; start += 2) {
      double* a = d + 2 * start;
      const double br = a[2], bi = a[3];
      a[2] = a[0] - br;
      a[3] = a[1] - bi;
      a[0] += br;
      a[1] += bi;
    }
    stage += h;
    h = 2;
  }
  if (h == 1 && n_ >= 4) {  // first radix-4 pass: all twiddles are 1
    for (int start = 0; start < n_; start += 4) {
      double* a = d + 2 * start;
      const double b0r = a[0] + a[2], b0i = a[1] + a[3];
      const double b1r = a[0] - a[2], b1i = a[1] - a[3];
      const double b2r = a[4] + a[6], b2i = a[5] + a[7];
      const double b3r = a[4] - a[6], b3i = a[5] - a[7];
      const double u3r = sign * b3i, u3i = -sign * b3r;  // -i b3 (forward), +i b3 (inverse)
      a[0] = b0r + b2r;
      a[1] = b0i + b2i;
      a[4] = b0r - b2r;
      a[5] = b0i - b2i;
      a[2] = b1r + u3r;
      a[3] = b1i + u3i;
      a[6] = b1r - u3r;
      a[7] = b1i - u3i;
    }
    stage += 3;
    h = 4;
  }
  // Two radix-2 stages (half-lengths h and 2h) fused into one radix-4 pass:
  //   b0,1 = a0 +- w2 a1, b2,3 = a2 +- w2 a3       (w2 = e^{-2 pi i j / 2h})
  //   out0,2 = b0 +- w4 b2, out1,3 = b1 +- (-i) w4 b3  (w4 = e^{-2 pi i j / 4h})
  // The SSE2 path holds one complex per register and performs the same operations in the same
  // order as the scalar one, so both give identical results.
  for (; h < n_; h *= 4) {
#if defined(BAILANDO_FFT_AVX)
    if (h >= 2 && CpuHasAvx()) {
      const double* paired = (inverse ? paired_inverse_ : paired_forward_).data();
      const size_t offset = 4 * static_cast<size_t>(stage - twiddles_.data());
      RadixFourPassAvx(d, n_, h, paired + offset, paired + offset + 4 * h, inverse);
      stage += h + 2 * h;
      continue;
    }
#endif
#if defined(__SSE2__)
    // Twiddles pre-split per direction as (wr, wr, -wi, wi): a * w = a wr + swap(a) (-wi, wi),
    // i.e. (ar wr - ai wi, ai wr + ar wi).
    const double* split = (inverse ? split_inverse_ : split_forward_).data();
    const double* s2 = split + 4 * (stage - twiddles_.data());
    const double* s4 = s2 + 4 * h;
    const __m128d neg_imag = _mm_set_pd(-0.0, 0.0);
    auto cmul = [](__m128d a, const double* w) {
      const __m128d swapped = _mm_shuffle_pd(a, a, 1);  // (ai, ar)
      return _mm_add_pd(_mm_mul_pd(a, _mm_load_pd(w)), _mm_mul_pd(swapped, _mm_load_pd(w + 2)));
    };
    for (int start = 0; start < n_; start += 4 * h) {
      double* p0 = d + 2 * start;
      double* p1 = p0 + 2 * h;
      double* p2 = p1 + 2 * h;
      double* p3 = p2 + 2 * h;
      for (int j = 0; j < h; ++j) {
        const __m128d a0 = _mm_loadu_pd(p0 + 2 * j), a1 = _mm_loadu_pd(p1 + 2 * j);
        const __m128d a2 = _mm_loadu_pd(p2 + 2 * j), a3 = _mm_loadu_pd(p3 + 2 * j);
        const __m128d t1 = cmul(a1, s2 + 4 * j), t3 = cmul(a3, s2 + 4 * j);
        const __m128d b0 = _mm_add_pd(a0, t1), b1 = _mm_sub_pd(a0, t1);
        const __m128d b2 = _mm_add_pd(a2, t3), b3 = _mm_sub_pd(a2, t3);
        const __m128d u2 = cmul(b2, s4 + 4 * j), v3 = cmul(b3, s4 + 4 * j);
        // u3 = -i v3 = (v3i, -v3r) forward, +i v3 = (-v3i, v3r) inverse
        __m128d u3 = _mm_xor_pd(_mm_shuffle_pd(v3, v3, 1), neg_imag);
        if (inverse) u3 = _mm_xor_pd(u3, _mm_set1_pd(-0.0));
        _mm_storeu_pd(p0 + 2 * j, _mm_add_pd(b0, u2));
        _mm_storeu_pd(p2 + 2 * j, _mm_sub_pd(b0, u2));
        _mm_storeu_pd(p1 + 2 * j, _mm_add_pd(b1, u3));
        _mm_storeu_pd(p3 + 2 * j, _mm_sub_pd(b1, u3));
      }
    }
#else
    const double* w2 = reinterpret_cast<const double*>(stage);
    const double* w4 = reinterpret_cast<const double*>(stage + h);
    for (int start = 0; start < n_; start += 4 * h) {
      double* p0 = d + 2 * start;
      double* p1 = p0 + 2 * h;
      double* p2 = p1 + 2 * h;
      double* p3 = p2 + 2 * h;
      for (int j = 0; j < h; ++j) {
        const double w2r = w2[2 * j], w2i = sign * w2[2 * j + 1];
        const double w4r = w4[2 * j], w4i = sign * w4[2 * j + 1];
        const double a0r = p0[2 * j], a0i = p0[2 * j + 1];
        const double a1r = p1[2 * j], a1i = p1[2 * j + 1];
        const double a2r = p2[2 * j], a2i = p2[2 * j + 1];
        const double a3r = p3[2 * j], a3i = p3[2 * j + 1];
        const double t1r = a1r * w2r - a1i * w2i, t1i = a1i * w2r + a1r * w2i;
        const double t3r = a3r * w2r - a3i * w2i, t3i = a3i * w2r + a3r * w2i;
        const double b0r = a0r + t1r, b0i = a0i + t1i;
        const double b1r = a0r - t1r, b1i = a0i - t1i;
        const double b2r = a2r + t3r, b2i = a2i + t3i;
        const double b3r = a2r - t3r, b3i = a2i - t3i;
        const double u2r = b2r * w4r - b2i * w4i, u2i = b2i * w4r + b2r * w4i;
        const double v3r = b3r * w4r - b3i * w4i, v3i = b3i * w4r + b3r * w4i;
        const double u3r = sign * v3i, u3i = -sign * v3r;  // -i v3 (forward), +i v3 (inverse)
        p0[2 * j] = b0r + u2r;
        p0[2 * j + 1] = b0i + u2i;
        p2[2 * j] = b0r - u2r;
        p2[2 * j + 1] = b0i - u2i;
        p1[2 * j] = b1r + u3r;
        p1[2 * j + 1] = b1i + u3i;
        p3[2 * j] = b1r - u3r;
        p3[2 * j + 1] = b1i - u3i;
      }
    }
#endif
    stage += h + 2 * h;  // this pass used the stages of half-lengths h and 2h
  }
}

RealFft::RealFft(int n) : n_(n), half_(n / 2) {
  assert(IsPowerOfTwo(n) && n >= 2);
  twiddles_.resize(n / 4 + 1);
  for (int k = 0; k <= n / 4; ++k) twiddles_[k] = UnitRoot(k, n);
  for (const Complex& w : twiddles_)
    split_.insert(split_.end(), {w.real(), w.real(), -w.imag(), w.imag()});
}

// With z[m] = x[2m] + i x[2m+1] and Z = FFT_{n/2}(z):
//   E_k = (Z_k + conj Z_{n/2-k}) / 2   (spectrum of the even samples)
//   O_k = -i (Z_k - conj Z_{n/2-k}) / 2 (spectrum of the odd samples)
//   X_k = E_k + W^k O_k,  X_{n/2-k} = conj(E_k - W^k O_k),  W = e^{-2 pi i / n}.
void RealFft::Forward(const double* in, Complex* out) const {
  const int half = n_ / 2;
  std::copy(in, in + n_, reinterpret_cast<double*>(out));  // z[m] = x[2m] + i x[2m+1]
  half_.Forward(out);
  const Complex z0 = out[0];
  out[0] = Complex(z0.real() + z0.imag(), 0.0);
  out[half] = Complex(z0.real() - z0.imag(), 0.0);
#if defined(__SSE2__)
  // The scalar loop below, one complex per register, same operations in the same order.
  double* d = reinterpret_cast<double*>(out);
  const __m128d conj = _mm_set_pd(-0.0, 0.0), half_v = _mm_set1_pd(0.5);
  for (int k = 1; k <= half / 2; ++k) {
    const __m128d zk = _mm_loadu_pd(d + 2 * k);
    const __m128d zc = _mm_xor_pd(_mm_loadu_pd(d + 2 * (half - k)), conj);
    const __m128d e = _mm_mul_pd(half_v, _mm_add_pd(zk, zc));
    const __m128d diff = _mm_sub_pd(zk, zc);
    const __m128d o =
        _mm_mul_pd(half_v, _mm_xor_pd(_mm_shuffle_pd(diff, diff, 1), conj));  // -i diff / 2
    const double* w = split_.data() + 4 * k;
    const __m128d p = _mm_add_pd(_mm_mul_pd(o, _mm_load_pd(w)),
                                 _mm_mul_pd(_mm_shuffle_pd(o, o, 1), _mm_load_pd(w + 2)));  // W^k O
    _mm_storeu_pd(d + 2 * k, _mm_add_pd(e, p));
    _mm_storeu_pd(d + 2 * (half - k), _mm_xor_pd(_mm_sub_pd(e, p), conj));
  }
#else
  for (int k = 1; k <= half / 2; ++k) {
    const Complex zk = out[k];
    const Complex zc = std::conj(out[half - k]);
    const double er = 0.5 * (zk.real() + zc.real()), ei = 0.5 * (zk.imag() + zc.imag());
    // O = -i (zk - zc) / 2
    const double orr = 0.5 * (zk.imag() - zc.imag()), oi = 0.5 * -(zk.real() - zc.real());
    const double wr = twiddles_[k].real(), wi = twiddles_[k].imag();
    const double pr = orr * wr - oi * wi, pi = oi * wr + orr * wi;  // W^k O
    out[k] = Complex(er + pr, ei + pi);
    out[half - k] = Complex(er - pr, -(ei - pi));
  }
#endif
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
    work[k] = Complex(er - oi, ei + orr);          // E + i O
    work[half - k] = Complex(er + oi, -ei + orr);  // conj(E) + i conj(O)
  }
  half_.Inverse(work);
  const double scale = 2.0 / n_;
  for (int m = 0; m < half; ++m) {
    out[2 * m] = work[m].real() * scale;
    out[2 * m + 1] = work[m].imag() * scale;
  }
}

}  // namespace bailando::audio
