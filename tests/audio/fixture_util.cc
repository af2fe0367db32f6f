// Implementation of the audio tests' fixture helpers.
#include "tests/audio/fixture_util.h"

#include <sys/stat.h>

#include <cmath>
#include <limits>

namespace bailando::audio::testing {

bool FixtureExists(const std::string& path) {
  struct stat st;
  return stat(path.c_str(), &st) == 0;
}

NpyArray LoadFixture(const std::string& dir, const std::string& name) {
  auto array = ReadNpy(dir + "/" + name + ".npy");
  EXPECT_TRUE(array.ok()) << array.status();
  return array.ok() ? *std::move(array) : NpyArray{};
}

double MaxAbsDiff(absl::Span<const double> a, absl::Span<const double> b) {
  if (a.size() != b.size()) return std::numeric_limits<double>::infinity();
  double m = 0.0;
  for (size_t i = 0; i < a.size(); ++i) {
    const double d = std::fabs(a[i] - b[i]);
    if (!(d <= m)) m = d;  // NaN propagates as a failure
  }
  return m;
}

}  // namespace bailando::audio::testing
