// Normalisation, FID and diversity: against the original metrics_new.py on the reference feature
// sets (tests/data/metrics), and by hand (moments, the eps fallback, bad input).
#include "core/metrics/feature_distance.h"

#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <string>
#include <vector>

#include "tests/metrics/metrics_reference.h"
#include "tests/support/status_matchers.h"
#include "tests/support/test_data.h"

namespace bailando::metrics {
namespace {

using testing::StatusIs;

void ZeroColumns(const nlohmann::json& columns, FeatureMatrix* m) {
  for (int64_t c : columns.get<std::vector<int64_t>>()) {
    for (int64_t i = 0; i < m->rows; ++i) m->values[i * m->cols + c] = 0.0f;
  }
}

// quantized_metrics(generated, reference) of the original on the stored feature sets, in the
// cases of expected.json: the full 100 x 100 sets, the first 20 generated clips (a singular
// generated covariance, as in the paper's evaluation of 20-40 clips), geometric columns that are
// zero in both sets (exact zero rows and columns: the product is singular) and columns that are
// zero in the reference only (the normalisation's division by 1e-10).
TEST(FeatureDistance, EqualsTheOriginalOnTheReferenceSets) {
  ASSERT_OK_AND_ASSIGN(const nlohmann::json expected,
                       testing::ReadTestJson("metrics/expected.json"));
  Agreement fid_k("FID_k"), fid_g("FID_g"), div_k("Div_k"), div_g("Div_g");
  int cases = 0;
  for (const auto& [name, e] : expected.at("sets").items()) {
    if (name == "cli") continue;  // clip folders: motion_evaluation_test.cc
    SCOPED_TRACE(name);
    ++cases;
    const int64_t rows = e.at("generated_rows").get<int64_t>();
    for (const char* kind : {"kinetic", "geometric"}) {
      SCOPED_TRACE(kind);
      const bool k = std::string(kind) == "kinetic";
      ASSERT_OK_AND_ASSIGN(
          const FeatureMatrix all_generated,
          ReadFeatureMatrix(std::string("metrics/set_generated_") + kind + ".npy"));
      ASSERT_OK_AND_ASSIGN(
          FeatureMatrix reference,
          ReadFeatureMatrix(std::string("metrics/set_reference_") + kind + ".npy"));
      ASSERT_EQ(reference.rows, e.at("reference_clips").get<int64_t>());
      FeatureMatrix generated = FirstRows(all_generated, rows);
      if (!k) {
        ZeroColumns(e.at("zero_columns_both"), &generated);
        ZeroColumns(e.at("zero_columns_both"), &reference);
        ZeroColumns(e.at("zero_columns_reference"), &reference);
      }
      ASSERT_OK_AND_ASSIGN(const NormalizedFeatures n, NormalizeByReference(generated, reference));
      ASSERT_OK_AND_ASSIGN(const FidResult fid, Fid(n.generated, n.reference));
      ASSERT_OK_AND_ASSIGN(const double div, AverageDistance(n.generated));
      ASSERT_OK_AND_ASSIGN(const double div_reference, AverageDistance(n.reference));
      const std::string suffix = k ? "_k" : "_g";
      Agreement& fid_agreement = k ? fid_k : fid_g;
      Agreement& div_agreement = k ? div_k : div_g;
      EXPECT_LE(fid_agreement.Add(fid.fid, e.at("fid" + suffix).get<double>()), kReferenceTolerance)
          << fid.fid << " vs " << e.at("fid" + suffix);
      EXPECT_LE(div_agreement.Add(div, e.at("div" + suffix).get<double>()), kReferenceTolerance)
          << div;
      EXPECT_LE(div_agreement.Add(div_reference, e.at("div" + suffix + "_reference").get<double>()),
                kReferenceTolerance)
          << div_reference;
      // scipy 1.10's sqrtm sets 0 / 0 to 0 where Eigen's gives NaN, so the eps fallback may
      // differ (docs/metrics.md); the FID agrees within the tolerance either way.
      std::cout << name << " FID" << suffix << ": " << fid.fid << " (original "
                << e.at("fid" + suffix) << "), eps fallback " << fid.eps_fallback << " (original "
                << e.at("fid" + suffix + "_eps_fallback") << ")\n";
    }
  }
  EXPECT_GE(cases, 4);
}

TEST(NormalizeByReference, StandardisesBothSetsByTheReferenceMeanAndPopulationStd) {
  // Reference column 0: 1, 3 (mean 2, std 1); column 1 constant 5 (std 0 -> divided by 1e-10).
  FeatureMatrix reference{2, 2, {1, 5, 3, 5}};
  FeatureMatrix generated{1, 2, {6, 5.5f}};
  ASSERT_OK_AND_ASSIGN(const NormalizedFeatures n, NormalizeByReference(generated, reference));
  EXPECT_FLOAT_EQ(n.reference.values[0], -1.0f);
  EXPECT_FLOAT_EQ(n.reference.values[2], 1.0f);
  EXPECT_EQ(n.reference.values[1], 0.0f);
  EXPECT_FLOAT_EQ(n.generated.values[0], 4.0f);
  EXPECT_FLOAT_EQ(n.generated.values[1], 0.5f / 1e-10f);  // the original's blow-up
  EXPECT_EQ(ConstantColumns(reference), 1);
  EXPECT_THAT(NormalizeByReference(FeatureMatrix{1, 3, {1, 2, 3}}, reference),
              StatusIs(absl::StatusCode::kInvalidArgument));
}

TEST(Fid, OneDimensionIsTheGaussianFormula) {
  // d = 1: (mu1 - mu2)^2 + s1 + s2 - 2 sqrt(s1 s2) = (mu1 - mu2)^2 + (sd1 - sd2)^2.
  ASSERT_OK_AND_ASSIGN(const FidResult r, FidFromMoments({1.0}, {4.0}, {3.0}, {9.0}));
  EXPECT_NEAR(r.fid, 4.0 + 1.0, 1e-12);
  EXPECT_FALSE(r.eps_fallback);
  // Samples: generated 0, 2 (mean 1, variance 2 with ddof 1), reference 1, 5, 9 (mean 5, var 16).
  ASSERT_OK_AND_ASSIGN(const FidResult s,
                       Fid(FeatureMatrix{2, 1, {0, 2}}, FeatureMatrix{3, 1, {1, 5, 9}}));
  EXPECT_NEAR(s.fid, 16.0 + 2.0 + 16.0 - 2.0 * std::sqrt(32.0), 1e-9);
}

TEST(Fid, IdenticalSetsAreAtZeroAndNonSymmetricProductsWork) {
  // Two correlated columns; the product of two different covariances is not symmetric.
  FeatureMatrix a{4, 2, {0, 1, 1, 3, 2, 2, 4, 7}};
  FeatureMatrix b{5, 2, {1, 0, 0, 2, 3, 1, 2, 2, 5, 4}};
  ASSERT_OK_AND_ASSIGN(const FidResult same, Fid(a, a));
  EXPECT_NEAR(same.fid, 0.0, 1e-9);
  ASSERT_OK_AND_ASSIGN(const FidResult ab, Fid(a, b));
  ASSERT_OK_AND_ASSIGN(const FidResult ba, Fid(b, a));
  EXPECT_GT(ab.fid, 0.0);
  EXPECT_NEAR(ab.fid, ba.fid, 1e-9 * ab.fid);  // tr sqrt(S1 S2) = tr sqrt(S2 S1)
}

TEST(Fid, ANonexistentSquareRootTakesTheOriginalsEpsFallback) {
  // S1 S2 = [[0, 1], [0, 0]] (nilpotent) has no square root: the triangular recurrence divides 1
  // by 0 + 0, in scipy as in Eigen. The original then retries with 1e-5 on both diagonals, whose
  // product has eigenvalues of both signs; the real part of the complex root's trace counts.
  // scipy: trace(S1) + trace(S2) - 2 trace(sqrtm(...)) = 0.8874425031489774 - 0.1124 i.
  const std::vector<double> s1 = {0, 1, 1, 0}, s2 = {0, 0, 0, 1}, mu = {0, 0};
  ASSERT_OK_AND_ASSIGN(const FidResult r, FidFromMoments(mu, s1, mu, s2));
  EXPECT_TRUE(r.eps_fallback);
  EXPECT_NEAR(r.fid, 0.8874425031489774, 1e-9);
  EXPECT_GT(r.max_abs_imag_diagonal, 0.01);
}

TEST(Fid, FeaturesConstantInBothSetsDropOutWithoutTheFallback) {
  // S1 = S2 = diag(0, 0, 1): indices 0 and 1 have zero rows and columns; their root is 0 (scipy
  // 1.10 takes 0 / 0 as 0), so FID = 1 + 1 - 2 = 0 with no eps offset.
  const std::vector<double> mu = {0, 0, 0};
  const std::vector<double> s = {0, 0, 0, 0, 0, 0, 0, 0, 1};
  ASSERT_OK_AND_ASSIGN(const FidResult r, FidFromMoments(mu, s, mu, s));
  EXPECT_FALSE(r.eps_fallback);
  EXPECT_NEAR(r.fid, 0.0, 1e-12);
}

TEST(Fid, RejectsTooFewClipsMismatchesAndNonFiniteValues) {
  FeatureMatrix two{2, 2, {0, 1, 2, 3}};
  EXPECT_THAT(Fid(FeatureMatrix{1, 2, {0, 1}}, two),
              StatusIs(absl::StatusCode::kInvalidArgument, ::testing::HasSubstr("at least 2")));
  EXPECT_THAT(Fid(two, FeatureMatrix{2, 1, {0, 1}}), StatusIs(absl::StatusCode::kInvalidArgument));
  FeatureMatrix nan = two;
  nan.values[3] = std::nanf("");
  EXPECT_THAT(Fid(nan, two),
              StatusIs(absl::StatusCode::kInvalidArgument, ::testing::HasSubstr("not finite")));
  EXPECT_THAT(FidFromMoments({0.0}, {1.0, 0.0}, {0.0}, {1.0}),
              StatusIs(absl::StatusCode::kInvalidArgument));
}

TEST(AverageDistance, IsTheMeanOverUnorderedPairs) {
  // Rows (0, 0), (3, 4), (6, 8): distances 5, 10, 5.
  ASSERT_OK_AND_ASSIGN(const double d, AverageDistance(FeatureMatrix{3, 2, {0, 0, 3, 4, 6, 8}}));
  EXPECT_NEAR(d, 20.0 / 3.0, 1e-12);
  EXPECT_THAT(AverageDistance(FeatureMatrix{1, 2, {0, 0}}),
              StatusIs(absl::StatusCode::kInvalidArgument));
}

TEST(StackFeatures, NeedsEquallyLongVectors) {
  ASSERT_OK_AND_ASSIGN(const FeatureMatrix m, StackFeatures({{1, 2}, {3, 4}, {5, 6}}));
  EXPECT_EQ(m.rows, 3);
  EXPECT_EQ(m.cols, 2);
  EXPECT_EQ(m.values[4], 5.0f);
  EXPECT_THAT(StackFeatures({{1, 2}, {3}}), StatusIs(absl::StatusCode::kInvalidArgument));
  EXPECT_THAT(StackFeatures({}), StatusIs(absl::StatusCode::kInvalidArgument));
}

}  // namespace
}  // namespace bailando::metrics
