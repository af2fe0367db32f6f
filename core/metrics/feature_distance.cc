// Normalisation, Frechet distance and average pairwise distance of motion feature sets.
#include "core/metrics/feature_distance.h"

#include <cmath>
#include <complex>
#include <vector>

#include <Eigen/Dense>
#include <unsupported/Eigen/MatrixFunctions>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "core/common/status_macros.h"

namespace bailando::metrics {
namespace {

absl::Status CheckFinite(const FeatureMatrix& m, const char* what) {
  for (int64_t i = 0; i < m.rows * m.cols; ++i) {
    if (!std::isfinite(m.values[i])) {
      return absl::InvalidArgumentError(
          absl::StrCat(what, ": row ", i / m.cols, " column ", i % m.cols, " is not finite"));
    }
  }
  return absl::OkStatus();
}

absl::Status CheckShape(const FeatureMatrix& m, const char* what) {
  if (m.rows < 0 || m.cols <= 0 || static_cast<int64_t>(m.values.size()) != m.rows * m.cols) {
    return absl::InvalidArgumentError(absl::StrCat(what, ": ", m.values.size(), " values for a (",
                                                   m.rows, ", ", m.cols, ") matrix"));
  }
  return CheckFinite(m, what);
}

// np.mean(x, axis=0) of a float32 (rows, cols) array: a float32 sum over the rows in order (the
// reduced axis is not the contiguous one, so numpy does not sum pairwise), divided in float32.
std::vector<float> ColumnMeans(const FeatureMatrix& m) {
  std::vector<float> sum(m.cols, 0.0f);
  for (int64_t i = 0; i < m.rows; ++i) {
    for (int64_t j = 0; j < m.cols; ++j) sum[j] += m.values[i * m.cols + j];
  }
  for (float& s : sum) s /= static_cast<float>(m.rows);
  return sum;
}

// np.std(x, axis=0) (ddof 0), float32 as numpy's _var computes it.
std::vector<float> ColumnStds(const FeatureMatrix& m, const std::vector<float>& mean) {
  std::vector<float> sum(m.cols, 0.0f);
  for (int64_t i = 0; i < m.rows; ++i) {
    for (int64_t j = 0; j < m.cols; ++j) {
      const float d = m.values[i * m.cols + j] - mean[j];
      sum[j] += d * d;
    }
  }
  for (float& s : sum) s = std::sqrt(s / static_cast<float>(m.rows));
  return sum;
}

// np.cov(x, rowvar=False): float64, ddof 1.
Eigen::MatrixXd Covariance(const FeatureMatrix& m) {
  Eigen::MatrixXd x(m.rows, m.cols);
  for (int64_t i = 0; i < m.rows; ++i) {
    for (int64_t j = 0; j < m.cols; ++j) x(i, j) = m.values[i * m.cols + j];
  }
  const Eigen::RowVectorXd mean = x.colwise().mean();
  x.rowwise() -= mean;
  return (x.transpose() * x) / static_cast<double>(m.rows - 1);
}

// linalg.sqrtm of a real matrix: the principal square root, complex in general (scipy switches to
// the complex Schur form when the real one has 2x2 blocks or negative eigenvalues), by Eigen's
// MatrixFunctions. An index whose row and column are both exactly zero (a feature constant in
// both sets) is left out first: the root is zero there, and the rest is the root of the
// remaining block. scipy 1.10 gets the same by taking 0 / 0 as 0 in its triangular recurrence,
// where Eigen's gives NaN for two such indices (which would trigger the eps fallback needlessly).
Eigen::MatrixXcd ComplexSqrt(const Eigen::MatrixXd& a) {
  const int64_t n = a.rows();
  std::vector<int64_t> kept;
  for (int64_t i = 0; i < n; ++i) {
    if (a.row(i).cwiseAbs().maxCoeff() != 0.0 || a.col(i).cwiseAbs().maxCoeff() != 0.0) {
      kept.push_back(i);
    }
  }
  Eigen::MatrixXcd block(kept.size(), kept.size());
  for (size_t i = 0; i < kept.size(); ++i) {
    for (size_t j = 0; j < kept.size(); ++j) block(i, j) = a(kept[i], kept[j]);
  }
  const Eigen::MatrixXcd root = block.sqrt();
  Eigen::MatrixXcd out = Eigen::MatrixXcd::Zero(n, n);
  for (size_t i = 0; i < kept.size(); ++i) {
    for (size_t j = 0; j < kept.size(); ++j) out(kept[i], kept[j]) = root(i, j);
  }
  return out;
}

}  // namespace

absl::StatusOr<FeatureMatrix> StackFeatures(const std::vector<std::vector<float>>& rows) {
  if (rows.empty()) return absl::InvalidArgumentError("no feature vectors to stack");
  FeatureMatrix m;
  m.rows = static_cast<int64_t>(rows.size());
  m.cols = static_cast<int64_t>(rows[0].size());
  if (m.cols == 0) return absl::InvalidArgumentError("empty feature vectors");
  m.values.reserve(m.rows * m.cols);
  for (const std::vector<float>& r : rows) {
    if (static_cast<int64_t>(r.size()) != m.cols) {
      return absl::InvalidArgumentError(
          absl::StrCat("feature vectors of lengths ", m.cols, " and ", r.size()));
    }
    m.values.insert(m.values.end(), r.begin(), r.end());
  }
  return m;
}

absl::StatusOr<NormalizedFeatures> NormalizeByReference(const FeatureMatrix& generated,
                                                        const FeatureMatrix& reference) {
  RETURN_IF_ERROR(CheckShape(generated, "generated features"));
  RETURN_IF_ERROR(CheckShape(reference, "reference features"));
  if (reference.rows < 1) return absl::InvalidArgumentError("no reference features");
  if (generated.cols != reference.cols) {
    return absl::InvalidArgumentError(absl::StrCat("generated features have ", generated.cols,
                                                   " columns, reference ", reference.cols));
  }
  const std::vector<float> mean = ColumnMeans(reference);
  std::vector<float> scale = ColumnStds(reference, mean);
  for (float& s : scale) s += 1e-10f;  // float32 + the Python float 1e-10, in float32
  auto apply = [&](const FeatureMatrix& m) {
    FeatureMatrix out = m;
    for (int64_t i = 0; i < m.rows; ++i) {
      for (int64_t j = 0; j < m.cols; ++j) {
        float& v = out.values[i * m.cols + j];
        v = (v - mean[j]) / scale[j];
      }
    }
    return out;
  };
  return NormalizedFeatures{apply(generated), apply(reference)};
}

int64_t ConstantColumns(const FeatureMatrix& features) {
  int64_t constant = 0;
  for (int64_t j = 0; j < features.cols; ++j) {
    bool same = true;
    for (int64_t i = 1; i < features.rows && same; ++i) {
      same = features.values[i * features.cols + j] == features.values[j];
    }
    if (same) ++constant;
  }
  return constant;
}

absl::StatusOr<FidResult> FidFromMoments(absl::Span<const double> mu1,
                                         absl::Span<const double> sigma1,
                                         absl::Span<const double> mu2,
                                         absl::Span<const double> sigma2) {
  const int64_t d = static_cast<int64_t>(mu1.size());
  if (d == 0 || static_cast<int64_t>(mu2.size()) != d ||
      static_cast<int64_t>(sigma1.size()) != d * d ||
      static_cast<int64_t>(sigma2.size()) != d * d) {
    return absl::InvalidArgumentError(absl::StrCat("FID moments of inconsistent sizes: mu ",
                                                   mu1.size(), " and ", mu2.size(), ", sigma ",
                                                   sigma1.size(), " and ", sigma2.size()));
  }
  using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  const Eigen::MatrixXd s1 = Eigen::Map<const RowMajor>(sigma1.data(), d, d);
  const Eigen::MatrixXd s2 = Eigen::Map<const RowMajor>(sigma2.data(), d, d);
  if (!s1.allFinite() || !s2.allFinite()) {
    return absl::InvalidArgumentError("FID: a covariance is not finite");
  }
  double diff2 = 0;
  for (int64_t i = 0; i < d; ++i) diff2 += (mu1[i] - mu2[i]) * (mu1[i] - mu2[i]);

  FidResult result;
  Eigen::MatrixXcd covmean = ComplexSqrt(s1 * s2);
  if (!covmean.allFinite()) {
    // "fid calculation produces singular product; adding 1e-05 to diagonal of cov estimates"
    result.eps_fallback = true;
    const Eigen::MatrixXd offset = Eigen::MatrixXd::Identity(d, d) * kFidEps;
    covmean = ComplexSqrt((s1 + offset) * (s2 + offset));
  }
  for (int64_t i = 0; i < d; ++i) {
    result.max_abs_imag_diagonal =
        std::max(result.max_abs_imag_diagonal, std::abs(covmean(i, i).imag()));
  }
  // The original keeps the real part when the imaginary one is large and returns a complex number
  // (with the same real part) when it is small: either way the real part of the trace counts.
  const double tr_covmean = covmean.trace().real();
  result.fid = diff2 + s1.trace() + s2.trace() - 2.0 * tr_covmean;
  if (!std::isfinite(result.fid)) {
    return absl::InvalidArgumentError(
        "FID is not finite (the matrix square root failed even with the eps offset)");
  }
  return result;
}

absl::StatusOr<FidResult> Fid(const FeatureMatrix& generated, const FeatureMatrix& reference) {
  RETURN_IF_ERROR(CheckShape(generated, "generated features"));
  RETURN_IF_ERROR(CheckShape(reference, "reference features"));
  if (generated.cols != reference.cols) {
    return absl::InvalidArgumentError(absl::StrCat("generated features have ", generated.cols,
                                                   " columns, reference ", reference.cols));
  }
  if (generated.rows < 2 || reference.rows < 2) {
    return absl::InvalidArgumentError(
        absl::StrCat("FID needs at least 2 clips in each set (the covariance divides by clips - "
                     "1); got ",
                     generated.rows, " generated and ", reference.rows, " reference"));
  }
  // The means are float32 in the original (np.mean of float32 features).
  const std::vector<float> m1 = ColumnMeans(generated), m2 = ColumnMeans(reference);
  const std::vector<double> mu1(m1.begin(), m1.end()), mu2(m2.begin(), m2.end());
  const Eigen::MatrixXd s1 = Covariance(generated), s2 = Covariance(reference);
  using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  const RowMajor r1 = s1, r2 = s2;
  return FidFromMoments(mu1, absl::Span<const double>(r1.data(), r1.size()), mu2,
                        absl::Span<const double>(r2.data(), r2.size()));
}

absl::StatusOr<double> AverageDistance(const FeatureMatrix& features) {
  RETURN_IF_ERROR(CheckShape(features, "features"));
  const int64_t n = features.rows;
  if (n < 2) {
    return absl::InvalidArgumentError(
        absl::StrCat("the average distance needs at least 2 clips, got ", n));
  }
  // Each distance is a float32 norm of a float32 difference in the original, summed in float64.
  double dist = 0;
  for (int64_t i = 0; i < n; ++i) {
    for (int64_t j = i + 1; j < n; ++j) {
      double s = 0;
      for (int64_t c = 0; c < features.cols; ++c) {
        const float d =
            features.values[i * features.cols + c] - features.values[j * features.cols + c];
        s += static_cast<double>(d) * d;
      }
      dist += std::sqrt(s);
    }
  }
  return dist / (static_cast<double>(n * n - n) / 2.0);
}

}  // namespace bailando::metrics
