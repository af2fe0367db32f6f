// Shared helpers of the metrics tests: the reference data of tests/data/metrics (README there)
// and the relative-error bookkeeping that prints the measured agreement.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <iostream>
#include <string>
#include <vector>

#include "core/metrics/feature_distance.h"
#include "tests/support/test_data.h"

namespace bailando::metrics {

// The tolerance of every comparison with the original code: relative, 1e-4.
inline constexpr double kReferenceTolerance = 1e-4;

inline double RelativeError(double value, double expected) {
  if (expected == 0) return std::abs(value);
  return std::abs(value - expected) / std::abs(expected);
}

// The largest relative error of a quantity over its comparisons, printed at the end of a test
// ("agreement <name>: max relative error ...") for docs/metrics.md.
class Agreement {
 public:
  explicit Agreement(std::string name) : name_(std::move(name)) {}
  ~Agreement() {
    std::cout << "agreement " << name_ << ": max relative error " << max_ << " over " << count_
              << " values\n";
  }
  double Add(double value, double expected) {
    const double e = RelativeError(value, expected);
    max_ = std::max(max_, e);
    ++count_;
    return e;
  }

 private:
  std::string name_;
  double max_ = 0;
  int64_t count_ = 0;
};

// A float32 (rows, cols) array of tests/data/metrics as a FeatureMatrix.
inline absl::StatusOr<FeatureMatrix> ReadFeatureMatrix(const std::string& relative) {
  absl::StatusOr<NpyArray> a = testing::ReadTestNpy(relative);
  if (!a.ok()) return a.status();
  if (a->shape.size() != 2) return absl::InvalidArgumentError(relative + ": not 2-D");
  FeatureMatrix m;
  m.rows = a->shape[0];
  m.cols = a->shape[1];
  m.values = a->ToFloat();
  return m;
}

inline FeatureMatrix FirstRows(const FeatureMatrix& m, int64_t rows) {
  FeatureMatrix out;
  out.rows = rows;
  out.cols = m.cols;
  out.values.assign(m.values.begin(), m.values.begin() + rows * m.cols);
  return out;
}

}  // namespace bailando::metrics
