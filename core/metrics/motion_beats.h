// Motion beats as Bailando defines them (utils/beat_align_score.py calc_db and the reward's copy):
// local minima of the Gaussian-smoothed mean joint speed. Frame index i of the speed is the motion
// between frames i and i+1. The filters reproduce scipy's exactly.
#pragma once

#include <cstdint>
#include <vector>

namespace bailando::metrics {

// joints: (frames, 24, 3) -> (frames - 1): mean over the 24 joints of |p[i+1] - p[i]|
// (metres/frame).
std::vector<double> MeanJointSpeed(const float* joints, int64_t frames);

// scipy.ndimage.gaussian_filter1d(x, sigma) with its defaults: truncate 4 (radius int(4 sigma +
// 0.5)), mode 'reflect' (half-sample symmetric: d c b a | a b c d | d c b a), weights normalised to
// sum 1.
std::vector<double> GaussianFilter1d(const std::vector<double>& x, double sigma);

// scipy.signal.argrelextrema(x, np.less): i with x[i] < x[i-1] and x[i] < x[i+1]; the ends never
// qualify (mode 'clip' compares them with themselves).
std::vector<int64_t> StrictLocalMinima(const std::vector<double>& x);

inline constexpr double kMotionBeatSigma = 5.0;  // frames at 60 fps

// Minima of GaussianFilter1d(MeanJointSpeed(joints), 5): frame indices in [1, frames - 3].
std::vector<int64_t> MotionBeats(const float* joints, int64_t frames);

}  // namespace bailando::metrics
