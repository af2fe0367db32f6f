// librosa.power_to_db on a float32 array, with numpy's float32 arithmetic at each step (spec
// sections 4 and 9): the onset's zero/non-zero decision depends on the exact dB floor and clip.
#pragma once

#include "absl/types/span.h"

namespace bailando::audio {

enum class DbReference {
  kOne,  // ref=1.0 (onset_strength)
  kMax,  // ref=np.max (Bailando's get_melspectrogram)
};

// In place: x <- 10 log10(max(amin, x)) - 10 log10(max(amin, ref)), then x <- max(x, max(x) -
// top_db).
void PowerToDbInPlace(absl::Span<float> values, DbReference ref, double amin = 1e-10,
                      double top_db = 80.0);

// The same on part of an array (one frame of a live stream) given the largest power of the whole
// array, `max_power` (the running maximum, for a live stream): both the reference (kMax) and the
// top_db floor derive from it, so with the true maximum the values equal PowerToDbInPlace's.
void PowerToDbWithMaxInPlace(absl::Span<float> values, DbReference ref, float max_power,
                             double amin = 1e-10, double top_db = 80.0);

}  // namespace bailando::audio
