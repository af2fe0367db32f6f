// power_to_db with numpy 1.24's dtype rules (see header).
#include "core/audio/power_to_db.h"

#include <algorithm>
#include <cmath>

namespace bailando::audio {

void PowerToDbWithMaxInPlace(absl::Span<float> values, DbReference ref, float max_power,
                             double amin, double top_db) {
  // `ref` is evaluated on the input magnitudes; as numpy scalars it is computed in double.
  const double ref_db = ref == DbReference::kMax
                            ? 10.0 * std::log10(std::max(amin, static_cast<double>(max_power)))
                            : 0.0;
  // Array-with-scalar operations run in float32 (numpy value-based casting).
  const float amin_f = static_cast<float>(amin);
  const float ref_db_f = static_cast<float>(ref_db);
  const auto to_db = [&](float v) { return 10.0f * std::log10(std::max(amin_f, v)) - ref_db_f; };
  // The largest dB value is that of the largest power (log10 is monotonic).
  const float max_db = to_db(max_power);
  const float floor_db = static_cast<float>(static_cast<double>(max_db) - top_db);
  for (float& v : values) v = std::max(to_db(v), floor_db);
}

void PowerToDbInPlace(absl::Span<float> values, DbReference ref, double amin, double top_db) {
  if (values.empty()) return;
  const float max_power = *std::max_element(values.begin(), values.end());
  PowerToDbWithMaxInPlace(values, ref, max_power, amin, top_db);
}

}  // namespace bailando::audio
