// power_to_db with numpy 1.24's dtype rules (see header).
#include "core/audio/power_to_db.h"

#include <algorithm>
#include <cmath>

namespace bailando::audio {

void PowerToDbInPlace(absl::Span<float> values, DbReference ref, double amin, double top_db) {
  if (values.empty()) return;
  // `ref` is evaluated on the input magnitudes; as numpy scalars it is computed in double.
  double ref_db = 0.0;
  if (ref == DbReference::kMax) {
    const float max_power = *std::max_element(values.begin(), values.end());
    ref_db = 10.0 * std::log10(std::max(amin, static_cast<double>(max_power)));
  }
  // Array-with-scalar operations run in float32 (numpy value-based casting).
  const float amin_f = static_cast<float>(amin);
  const float ref_db_f = static_cast<float>(ref_db);
  float max_db = -INFINITY;
  for (float& v : values) {
    v = 10.0f * std::log10(std::max(amin_f, v));
    v -= ref_db_f;
    max_db = std::max(max_db, v);
  }
  const float floor_db = static_cast<float>(static_cast<double>(max_db) - top_db);
  for (float& v : values) v = std::max(v, floor_db);
}

}  // namespace bailando::audio
