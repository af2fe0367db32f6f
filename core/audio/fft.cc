// FFTW3-backed transforms (see fft.h).
#include "core/audio/fft.h"

#include <fftw3.h>

#include <cstring>
#include <mutex>

namespace bailando::audio {
namespace {

// FFTW's planner is not thread-safe; execution of a finished plan is.
std::mutex& PlannerMutex() {
  static std::mutex mutex;
  return mutex;
}

// FFTW memory (aligned as its SIMD codelets want), freed with fftw_free.
struct FftwFree {
  void operator()(void* p) const { fftw_free(p); }
};
template <typename T>
using FftwBuffer = std::unique_ptr<T[], FftwFree>;

template <typename T>
FftwBuffer<T> Allocate(size_t n) {
  return FftwBuffer<T>(static_cast<T*>(fftw_malloc(sizeof(T) * (n == 0 ? 1 : n))));
}

// Each thread's transform buffers, from fftw_malloc like the planning buffers, so that a plan
// always executes on its planned alignment (fftw_execute_dft's requirement) without a lock.
struct Scratch {
  FftwBuffer<fftw_complex> complex;
  FftwBuffer<double> real;
  size_t complex_size = 0, real_size = 0;

  fftw_complex* Complex(size_t n) {
    if (n > complex_size) complex = Allocate<fftw_complex>(complex_size = n);
    return complex.get();
  }
  double* Real(size_t n) {
    if (n > real_size) real = Allocate<double>(real_size = n);
    return real.get();
  }
};

Scratch& ThreadScratch() {
  thread_local Scratch scratch;
  return scratch;
}

}  // namespace

bool IsPowerOfTwo(int n) { return n > 0 && (n & (n - 1)) == 0; }

// A transform copies the caller's data into this thread's scratch buffer, executes there and
// copies back: callers may pass any memory, and the plan always runs on its planned alignment.
struct ComplexFft::Plans {
  fftw_plan forward = nullptr, inverse = nullptr;
  ~Plans() {
    std::lock_guard<std::mutex> lock(PlannerMutex());
    if (forward != nullptr) fftw_destroy_plan(forward);
    if (inverse != nullptr) fftw_destroy_plan(inverse);
  }
};

ComplexFft::ComplexFft(int n) : n_(n), plans_(std::make_unique<Plans>()) {
  const FftwBuffer<fftw_complex> buffer = Allocate<fftw_complex>(n);
  std::lock_guard<std::mutex> lock(PlannerMutex());
  plans_->forward = fftw_plan_dft_1d(n, buffer.get(), buffer.get(), FFTW_FORWARD, FFTW_ESTIMATE);
  plans_->inverse = fftw_plan_dft_1d(n, buffer.get(), buffer.get(), FFTW_BACKWARD, FFTW_ESTIMATE);
}

ComplexFft::~ComplexFft() = default;

void ComplexFft::Forward(Complex* data) const {
  fftw_complex* buffer = ThreadScratch().Complex(n_);
  std::memcpy(buffer, data, sizeof(Complex) * n_);
  fftw_execute_dft(plans_->forward, buffer, buffer);
  std::memcpy(data, buffer, sizeof(Complex) * n_);
}

void ComplexFft::Inverse(Complex* data) const {
  fftw_complex* buffer = ThreadScratch().Complex(n_);
  std::memcpy(buffer, data, sizeof(Complex) * n_);
  fftw_execute_dft(plans_->inverse, buffer, buffer);
  std::memcpy(data, buffer, sizeof(Complex) * n_);
}

struct RealFft::Plans {
  fftw_plan forward = nullptr, inverse = nullptr;
  ~Plans() {
    std::lock_guard<std::mutex> lock(PlannerMutex());
    if (forward != nullptr) fftw_destroy_plan(forward);
    if (inverse != nullptr) fftw_destroy_plan(inverse);
  }
};

RealFft::RealFft(int n) : n_(n), plans_(std::make_unique<Plans>()) {
  const FftwBuffer<double> real = Allocate<double>(n);
  const FftwBuffer<fftw_complex> bins = Allocate<fftw_complex>(n / 2 + 1);
  std::lock_guard<std::mutex> lock(PlannerMutex());
  // FFTW_DESTROY_INPUT is c2r's default; the scratch copy is what it may destroy.
  plans_->forward = fftw_plan_dft_r2c_1d(n, real.get(), bins.get(), FFTW_ESTIMATE);
  plans_->inverse = fftw_plan_dft_c2r_1d(n, bins.get(), real.get(), FFTW_ESTIMATE);
}

RealFft::~RealFft() = default;

void RealFft::Forward(const double* in, Complex* out) const {
  Scratch& scratch = ThreadScratch();
  double* real = scratch.Real(n_);
  fftw_complex* bins = scratch.Complex(n_ / 2 + 1);
  std::memcpy(real, in, sizeof(double) * n_);
  fftw_execute_dft_r2c(plans_->forward, real, bins);
  std::memcpy(out, bins, sizeof(Complex) * (n_ / 2 + 1));
}

void RealFft::Inverse(const Complex* in, double* out, Complex* /*work*/) const {
  Scratch& scratch = ThreadScratch();
  double* real = scratch.Real(n_);
  fftw_complex* bins = scratch.Complex(n_ / 2 + 1);
  std::memcpy(bins, in, sizeof(Complex) * (n_ / 2 + 1));
  // pocketfft's c2r ignores the imaginary parts of the DC and Nyquist bins.
  bins[0][1] = 0.0;
  bins[n_ / 2][1] = 0.0;
  fftw_execute_dft_c2r(plans_->inverse, bins, real);
  const double scale = 1.0 / n_;
  for (int i = 0; i < n_; ++i) out[i] = real[i] * scale;
}

}  // namespace bailando::audio
