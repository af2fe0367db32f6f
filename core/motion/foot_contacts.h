// Which feet touch the ground, frame by frame, from world joint positions (the stream's
// MotionChunk.foot_contacts, FOOT_LOCK's pins, docs/motion.md "Foot contacts").
//
// Four contact points, in this order (SMPL joints): left ankle (7), right ankle (8), left toe
// (10, L_Foot), right toe (11, R_Foot). A point is in contact while it is
//   - low: its height above the ground, less its own height in the rest pose (an ankle stands
//     higher than a toe), is under kContactHeightOn (it leaves contact above kContactHeightOff);
//   - not fast: its speed since the previous frame is under kContactSpeedOn (leaves above
//     kContactSpeedOff). Deliberately loose: a generated foot on the floor is rarely still, it
//     skates (the demo model's planted feet slide at 0.5-0.9 m/s, which Lodge's metric counts as
//     sliding from 0.3 m/s) and lands while still moving at 2-3 m/s; those are the contacts
//     FOOT_LOCK exists to pin. What the speed test excludes is a foot sweeping low through a fast
//     step or kick.
// The two thresholds of each test (hysteresis) keep a foot that hovers near a threshold from
// flickering in and out of contact.
//
// The ground is not a fixed plane: the generated root drifts up or down over a dance (the demo
// model's by ~0.1 m in 30 s), so a fixed floor would see no contact after a while. It is the
// lowest a contact point (less its rest height) has been over the last kGroundWindowFrames
// frames, this one included.
//
// Causal: a frame's contacts depend on it and the frames before it only, so converting a clip in
// chunks gives exactly the whole-clip result (the detector carries the state).
#pragma once

#include <array>
#include <cstdint>
#include <deque>
#include <optional>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/types/span.h"
#include "core/common/smpl_skeleton.h"
#include "core/motion/rest_skeleton.h"

namespace bailando::motion {

inline constexpr int kNumFootContacts = 4;
// SMPL joint of each contact point: the ankles, then the toes (SMPL's "foot" joints).
inline constexpr std::array<int, kNumFootContacts> kFootContactJoints = {kLeftAnkle, kRightAnkle,
                                                                         kLeftFoot, kRightFoot};

// Thresholds (metres above the ground, after the point's rest height; metres per second).
inline constexpr double kContactHeightOn = 0.05;
inline constexpr double kContactHeightOff = 0.07;
inline constexpr double kContactSpeedOn = 3.0;
inline constexpr double kContactSpeedOff = 4.0;
// 1 s at 60 fps: long enough to span a jump (both feet off the ground; a raised leg leaves the
// other on it), short enough to follow a root that drifts or bounces up and stays there (a
// held-out dance rose 0.1 m and slid on out of contact for as long as a 2 s window lasted).
inline constexpr int kGroundWindowFrames = 60;

class FootContactDetector {
 public:
  // `fps`: the frame rate the speeds are measured at (60 for the model's dances).
  FootContactDetector(const RestSkeleton& skeleton, double fps);

  // The next `frames` frames of a stream, (frames, 24, 3) world positions in metres; returns
  // (frames, 4) contacts, 1 = in contact. INVALID_ARGUMENT on a wrong size (state unchanged).
  absl::StatusOr<std::vector<uint8_t>> Detect(absl::Span<const float> joints, int64_t frames);

 private:
  double fps_;
  std::array<double, kNumFootContacts> rest_height_{};  // metres above the lowest rest joint
  // The last frame's points.
  std::optional<std::array<Eigen::Vector3d, kNumFootContacts>> previous_;
  std::array<bool, kNumFootContacts> in_contact_{};
  // The lowest (height - rest height) of the last kGroundWindowFrames frames, as a monotonic
  // deque of (frame, value): the front is the window's minimum.
  std::deque<std::pair<int64_t, double>> ground_;
  int64_t frame_ = 0;
};

}  // namespace bailando::motion
