// Distances between sets of motion features as Bailando's utils/metrics_new.py computes them:
// normalisation by the reference set, the Frechet distance (FID_k, FID_g) and the average pairwise
// distance (Div_k, Div_g). Plain types; Eigen stays inside the .cc.
#pragma once

#include <cstdint>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/types/span.h"

namespace bailando::metrics {

// One feature vector per clip: (rows, cols) float32, row-major (numpy's np.stack of the clips'
// float32 feature vectors).
struct FeatureMatrix {
  int64_t rows = 0;
  int64_t cols = 0;
  std::vector<float> values;

  absl::Span<const float> row(int64_t i) const {
    return absl::Span<const float>(values).subspan(i * cols, cols);
  }
};

// Stacks equally long vectors; INVALID_ARGUMENT for none or for unequal lengths.
absl::StatusOr<FeatureMatrix> StackFeatures(const std::vector<std::vector<float>>& rows);

// metrics_new.normalize(reference, generated): both sets standardised by the reference set's
// per-column mean and population standard deviation (ddof 0), (x - mean) / (std + 1e-10), in
// float32 as numpy does it (sequential float32 sums over the rows). A column that is constant in
// the reference divides by 1e-10: any difference of the generated set there becomes huge (the
// original's behaviour; ConstantColumns counts them). Needs reference.rows >= 1, equal cols.
struct NormalizedFeatures {
  FeatureMatrix generated;
  FeatureMatrix reference;
};
absl::StatusOr<NormalizedFeatures> NormalizeByReference(const FeatureMatrix& generated,
                                                        const FeatureMatrix& reference);

// Columns whose values are all equal (standard deviation 0).
int64_t ConstantColumns(const FeatureMatrix& features);

struct FidResult {
  double fid = 0;
  // The original's fallback: sqrtm(sigma1 sigma2) was not finite, so it was recomputed with 1e-5
  // added to both covariance diagonals.
  bool eps_fallback = false;
  // The largest |imaginary part| on the diagonal of the complex matrix square root (the original
  // checks it against 1e-3 and then keeps only the real part either way).
  double max_abs_imag_diagonal = 0;
};

inline constexpr double kFidEps = 1e-5;

// calc_fid(generated, reference): |mu1 - mu2|^2 + tr(S1) + tr(S2) - 2 tr(sqrtm(S1 S2)), with the
// means (float32, as np.mean of float32 features) and the sample covariances (ddof 1, float64) of
// the two sets; sqrtm is the principal square root of the complex matrix (Eigen's
// MatrixFunctions), of which the real part of the trace counts. Indices whose row and column of
// S1 S2 are exactly zero (a feature constant in both sets) contribute 0, as in scipy 1.10, instead
// of Eigen's 0 / 0; a root that is still not finite takes the original's eps fallback (kFidEps on
// both diagonals; FidResult::eps_fallback). Both sets need >= 2 rows (the covariance divides by
// rows - 1) and the same cols; fewer rows than cols give singular covariances, which the formula
// handles (the paper's 20-40 generated clips). INVALID_ARGUMENT when the inputs or the result are
// not finite.
absl::StatusOr<FidResult> Fid(const FeatureMatrix& generated, const FeatureMatrix& reference);

// The same from the moments: mu (d,), sigma (d, d) row-major float64.
absl::StatusOr<FidResult> FidFromMoments(absl::Span<const double> mu1,
                                         absl::Span<const double> sigma1,
                                         absl::Span<const double> mu2,
                                         absl::Span<const double> sigma2);

// calculate_avg_distance(features): the mean Euclidean distance over the rows * (rows - 1) / 2
// unordered pairs of rows. Needs rows >= 2.
absl::StatusOr<double> AverageDistance(const FeatureMatrix& features);

}  // namespace bailando::metrics
