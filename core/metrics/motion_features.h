// The AIST++ motion features Bailando's FID and diversity use (utils/metrics_new.py): the 72-d
// kinetic features (utils/features/kinetic.py) and the 32-d geometric ("manual") features
// (utils/features/manual_new.py), with the original's preprocessing. docs/metrics.md has the
// definitions and the original's quirks this code reproduces.
#pragma once

#include <cstdint>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/types/span.h"
#include "core/common/constants.h"

namespace bailando::metrics {

// calc_and_save_feats keeps the first 1200 frames (20 s at 60 fps) of every clip.
inline constexpr int64_t kFeatureFrames = 1200;
inline constexpr int kKineticFeatureDim = kPoseChannels;  // 24 joints x 3
inline constexpr int kGeometricFeatureDim = 32;  // boolean pose features, averaged over frames
// The fewest frames with finite kinetic features (the acceleration window needs three frames).
inline constexpr int64_t kMinFeatureFrames = 3;
// Seconds per frame the two feature sets assume: kinetic.py's 1/60 (the data's rate) and
// utils.py's default 1/120, which manual_new.py never overrides (its speeds are twice the real
// ones on 60 fps data).
inline constexpr double kKineticFrameTime = 1.0 / 60.0;
inline constexpr double kGeometricFrameTime = 1.0 / 120.0;

// The original's preprocessing: joints (frames, 24, 3) float32 world positions (metres, y up,
// SMPL order) -> (min(frames, 1200), 24, 3) float32, every position minus the first frame's root
// (all three coordinates; float32 subtraction as numpy does it).
std::vector<float> PrepareFeatureInput(absl::Span<const float> joints, int64_t frames);

// extract_kinetic_features(positions): positions (frames, 24, 3) float32, frames >= 3 -> 72
// float32, for joint j = 0..23 in SMPL order: [3j] the mean squared horizontal (x, z) speed,
// [3j + 1] the mean squared vertical (y) speed (m^2/s^2), [3j + 2] the "energy expenditure" (the
// mean norm of a windowed acceleration with the original's precedence slip, see docs/metrics.md).
// Speeds are averages of the frame steps in a 5-frame window (truncated at the ends), over the
// frames 1..frames-1.
absl::StatusOr<std::vector<float>> KineticFeatures(absl::Span<const float> positions,
                                                   int64_t frames);

// extract_manual_features(positions): positions (frames, 24, 3) float32, frames >= 2 -> 32
// float32 in [0, 1], each the share of the frames 1..frames-1 where one boolean pose relation
// holds (the 32 relations of manual_new.py, in its order; thresholds in units of the humerus
// length, shoulder width and hip width of a fixed SMPL rest pose).
absl::StatusOr<std::vector<float>> GeometricFeatures(absl::Span<const float> positions,
                                                     int64_t frames);

struct MotionFeatures {
  std::vector<float> kinetic;    // (72,)
  std::vector<float> geometric;  // (32,)
};

// PrepareFeatureInput, then both feature sets: what calc_and_save_feats saves for one clip.
// joints (frames, 24, 3), frames >= 3.
absl::StatusOr<MotionFeatures> ExtractMotionFeatures(absl::Span<const float> joints,
                                                     int64_t frames);

}  // namespace bailando::metrics
