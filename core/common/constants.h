// The numbers every layer shares: the SMPL joint count, Bailando's music feature layout and the
// two frame rates. Defined here once; everything else includes this header.
#pragma once

namespace bailando {

// SMPL body joints; joint 0 (pelvis) is the root. Names and parents: core/common/smpl_skeleton.h.
inline constexpr int kNumJoints = 24;
// One dance frame as Bailando stores it: 24 joints x (x, y, z).
inline constexpr int kPoseChannels = kNumJoints * 3;

// Dance frames per second (Bailando's AIST++ data and every output of this project).
inline constexpr double kDanceFps = 60.0;
// Music feature frames (and GPT codes) per second: one per 8 dance frames.
inline constexpr double kMusicFps = 7.5;
// Dance frames per music frame, which is also the frames one VQ-VAE code decodes to (three
// stride-2 downsamplings; a model config must agree, model_config.cc checks it).
inline constexpr int kFramesPerCode = 8;
static_assert(kDanceFps == kMusicFps * kFramesPerCode);

// Bailando's 438-d music feature frame (docs/feature-spec.md section 12), columns in this order:
// mfcc 20 | mfcc delta 20 | chroma 12 | onset envelope 1 | beat one-hot 1 | tempogram 384.
inline constexpr int kMfccColumns = 20;
inline constexpr int kChromaColumns = 12;
inline constexpr int kTempogramColumns = 384;
inline constexpr int kMfccColumn = 0;
inline constexpr int kMfccDeltaColumn = kMfccColumn + kMfccColumns;            // 20
inline constexpr int kChromaColumn = kMfccDeltaColumn + kMfccColumns;          // 40
inline constexpr int kOnsetColumn = kChromaColumn + kChromaColumns;            // 52
inline constexpr int kBeatColumn = kOnsetColumn + 1;                           // 53
inline constexpr int kTempogramColumn = kBeatColumn + 1;                       // 54
inline constexpr int kMusicFeatureDim = kTempogramColumn + kTempogramColumns;  // 438
static_assert(kMusicFeatureDim == 438);

// Angles: the project computes in radians and shows degrees.
inline constexpr double kPi = 3.14159265358979323846;
constexpr double DegToRad(double degrees) { return degrees * (kPi / 180.0); }
constexpr double RadToDeg(double radians) { return radians * (180.0 / kPi); }

}  // namespace bailando
