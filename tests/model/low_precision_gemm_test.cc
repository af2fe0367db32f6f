// The bf16 and int8 kernels (low_precision_gemm.h): each output is the product of its own input
// row and weight row (bit for bit whatever the other rows, their number or the column split),
// bf16 equals float64 arithmetic on bf16-rounded operands to float32 accumulation error, int8's
// error stays within its quantisation bound, and the VNNI and portable int8 kernels agree bit for
// bit. No LibTorch.
#include "core/model/low_precision_gemm.h"

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <random>
#include <vector>

#include "gtest/gtest.h"

namespace bailando::model {
namespace {

// The full model's linear shapes (out, in): QKV, proj, MLP in / out, heads, cond_emb (odd K).
const std::vector<std::pair<int64_t, int64_t>> kShapes = {
    {2304, 768}, {768, 768}, {3072, 768}, {768, 3072}, {1024, 768}, {768, 438}, {13, 5}};

struct Problem {
  int64_t rows, n, k;
  std::vector<float> x, w, bias;
};

Problem MakeProblem(int64_t rows, int64_t n, int64_t k, uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> normal;
  Problem p{
      rows, n, k, std::vector<float>(rows * k), std::vector<float>(n * k), std::vector<float>(n)};
  for (float& v : p.x) v = normal(rng);
  for (float& v : p.w) v = 0.02f * normal(rng);
  for (float& v : p.bias) v = 0.1f * normal(rng);
  return p;
}

std::vector<float> Multiply(const Problem& p, const PackedWeights& w, const float* x, int64_t rows,
                            int64_t split) {
  std::vector<float> y(rows * p.n, std::nanf(""));
  const PackedActivations a = PackActivations(x, p.k, rows, p.k, w.padded_k, w.precision);
  PackedGemm(a, w, p.bias.data(), 0, split, y.data(), p.n);
  PackedGemm(a, w, p.bias.data(), split, p.n, y.data(), p.n);
  return y;
}

float RoundToBf16(float v) {
  uint32_t bits;
  std::memcpy(&bits, &v, sizeof(bits));
  bits += 0x7fff + ((bits >> 16) & 1);
  bits &= 0xffff0000u;
  std::memcpy(&v, &bits, sizeof(v));
  return v;
}

std::vector<Precision> AvailablePrecisions() {
  std::vector<Precision> list = {Precision::kInt8};
  if (CpuHasBf16()) list.push_back(Precision::kBf16);
  return list;
}

TEST(LowPrecisionGemmTest, RowsAreIndependentOfTheirCompanionsAndTheColumnSplit) {
  for (Precision precision : AvailablePrecisions()) {
    for (const auto& [n, k] : kShapes) {
      Problem p = MakeProblem(37, n, k, 11);
      const PackedWeights w = PackedWeights::Pack(p.w.data(), n, k, precision);
      const std::vector<float> all = Multiply(p, w, p.x.data(), p.rows, n);
      for (int64_t row : {int64_t{0}, int64_t{5}, int64_t{36}}) {
        // The row alone, with the columns split elsewhere (splits fall on 16-output panels).
        const std::vector<float> alone =
            Multiply(p, w, p.x.data() + row * k, 1, std::min<int64_t>(n, 16 * (n / 48 + 1)));
        ASSERT_EQ(std::memcmp(alone.data(), all.data() + row * n, n * sizeof(float)), 0)
            << PrecisionName(precision) << " " << n << "x" << k << " row " << row;
      }
      // Output features [16, n) as their own weights equal those columns of the whole.
      if (n > 16) {
        const PackedWeights part = w.Rows(16, n - 16);
        const PackedActivations a = PackActivations(p.x.data(), k, 2, k, w.padded_k, precision);
        std::vector<float> y(2 * (n - 16));
        PackedGemm(a, part, p.bias.data() + 16, 0, n - 16, y.data(), n - 16);
        for (int64_t r = 0; r < 2; ++r) {
          ASSERT_EQ(std::memcmp(y.data() + r * (n - 16), all.data() + r * n + 16,
                                (n - 16) * sizeof(float)),
                    0);
        }
      }
    }
  }
}

TEST(LowPrecisionGemmTest, Bf16IsFloat32AccumulationOfRoundedOperands) {
  if (!CpuHasBf16()) GTEST_SKIP() << "this CPU has no AVX512-BF16 (the engine runs fp32 instead)";
  for (const auto& [n, k] : kShapes) {
    Problem p = MakeProblem(9, n, k, 3);
    const PackedWeights w = PackedWeights::Pack(p.w.data(), n, k, Precision::kBf16);
    EXPECT_EQ(w.padded_k % 2, 0);
    const std::vector<float> y = Multiply(p, w, p.x.data(), p.rows, n);
    for (int64_t r = 0; r < p.rows; ++r) {
      for (int64_t c = 0; c < n; ++c) {
        double exact = p.bias[c], magnitude = std::fabs(p.bias[c]);
        for (int64_t i = 0; i < k; ++i) {
          const double term =
              static_cast<double>(RoundToBf16(p.x[r * k + i])) * RoundToBf16(p.w[c * k + i]);
          exact += term;
          magnitude += std::fabs(term);
        }
        // float32 accumulation of k products: error well below k * 2^-24 * sum |terms|.
        ASSERT_NEAR(y[r * n + c], exact, 1e-6 * magnitude + 1e-7 * k * magnitude / 64)
            << n << "x" << k << " [" << r << ", " << c << "]";
      }
    }
  }
}

TEST(LowPrecisionGemmTest, Int8ErrorStaysWithinTheQuantisationBound) {
  for (const auto& [n, k] : kShapes) {
    Problem p = MakeProblem(9, n, k, 4);
    const PackedWeights w = PackedWeights::Pack(p.w.data(), n, k, Precision::kInt8);
    EXPECT_EQ(w.padded_k % 4, 0);
    const std::vector<float> y = Multiply(p, w, p.x.data(), p.rows, n);
    for (int64_t r = 0; r < p.rows; ++r) {
      float x_max = 0;
      for (int64_t i = 0; i < k; ++i) x_max = std::max(x_max, std::fabs(p.x[r * k + i]));
      for (int64_t c = 0; c < n; ++c) {
        float w_max = 0;
        double exact = p.bias[c], bound = 0;
        for (int64_t i = 0; i < k; ++i) w_max = std::max(w_max, std::fabs(p.w[c * k + i]));
        for (int64_t i = 0; i < k; ++i) {
          const double xi = p.x[r * k + i], wi = p.w[c * k + i];
          exact += xi * wi;
          // Each operand is off by at most half a quantisation step.
          bound += std::fabs(xi) * (w_max / 254.0) + std::fabs(wi) * (x_max / 254.0) +
                   (x_max / 254.0) * (w_max / 254.0);
        }
        ASSERT_LE(std::fabs(y[r * n + c] - exact), bound * 1.001 + 1e-6)
            << n << "x" << k << " [" << r << ", " << c << "]";
      }
    }
  }
}

TEST(LowPrecisionGemmTest, Int8VnniAndPortableKernelsAgreeBitForBit) {
  if (!CpuHasVnni()) GTEST_SKIP() << "this CPU has no AVX512-VNNI: only the portable kernel runs";
  for (const auto& [n, k] : kShapes) {
    Problem p = MakeProblem(11, n, k, 5);
    const PackedWeights w = PackedWeights::Pack(p.w.data(), n, k, Precision::kInt8);
    EXPECT_STREQ(Int8GemmKernel(), "avx512-vnni");
    const std::vector<float> vnni = Multiply(p, w, p.x.data(), p.rows, n);
    setenv("BAILANDO_CPU_NO_VNNI", "1", 1);
    EXPECT_STREQ(Int8GemmKernel(), "portable");
    const std::vector<float> portable = Multiply(p, w, p.x.data(), p.rows, n);
    unsetenv("BAILANDO_CPU_NO_VNNI");
    ASSERT_EQ(std::memcmp(vnni.data(), portable.data(), vnni.size() * sizeof(float)), 0)
        << n << "x" << k;
  }
}

TEST(LowPrecisionGemmTest, ZeroInputsGiveTheBiasAndZeroWeightsAreSafe) {
  for (Precision precision : AvailablePrecisions()) {
    Problem p = MakeProblem(3, 20, 70, 6);
    std::fill(p.x.begin() + 70, p.x.begin() + 140, 0.0f);  // row 1 all zero
    std::fill(p.w.begin(), p.w.begin() + 70, 0.0f);        // weight row 0 all zero
    const PackedWeights w = PackedWeights::Pack(p.w.data(), 20, 70, precision);
    const std::vector<float> y = Multiply(p, w, p.x.data(), 3, 20);
    for (int64_t c = 0; c < 20; ++c) EXPECT_EQ(y[20 + c], p.bias[c]) << PrecisionName(precision);
    for (int64_t r = 0; r < 3; ++r) EXPECT_EQ(y[r * 20], p.bias[0]) << PrecisionName(precision);
    for (float v : y) EXPECT_TRUE(std::isfinite(v));
  }
}

}  // namespace
}  // namespace bailando::model
