// Analysis windows, as scipy.signal.get_window builds them for librosa.
#pragma once

#include <vector>

namespace bailando::audio {

// Periodic Hann (get_window('hann', length, fftbins=True)): 0.5 - 0.5 cos(2 pi n / length).
std::vector<double> HannPeriodic(int length);

// Symmetric Hann (scipy.signal.hann(length)): 0.5 - 0.5 cos(2 pi n / (length - 1)).
std::vector<double> HannSymmetric(int length);

}  // namespace bailando::audio
