// Continuity of a converted dance (docs/motion.md, "Continuity"): how far each local rotation
// turns between consecutive frames, and whether the joints explain it.
//
// The rule: a local rotation turns between consecutive frames by at most its allowance,
// AllowedTurnDegrees = max(kPopDegrees, kTurnPerBoneTurn x the largest turn of the bones it is
// read from, BonesDecidingLocalRotation). R_local[j] = R_world[parent]^-1 R_world[j], and each
// world rotation is read from the bones of its joint (BonesReadBy) and, through its parent's
// rotation, from those of every ancestor; when none of them turned by more than some angle, each
// world rotation has no reason to turn by more than about that much, and the local rotation by
// more than twice as much. The joints "jump" at joint j in frame f when one of those bones turns
// by more than kJumpDegrees (the allowance then exceeds kPopDegrees): a pop (a turn over
// kPopDegrees, kinematics.h) is allowed only there, and only as far as the bones went. A turn
// beyond the allowance is the inverse kinematics' own doing, not the dance's.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "absl/types/span.h"
#include "core/common/constants.h"
#include "core/motion/kinematics.h"

namespace bailando::motion {

inline constexpr double kTurnPerBoneTurn = 2.0;
inline constexpr double kJumpDegrees = kPopDegrees / kTurnPerBoneTurn;
// Bones turning this much in 1/60 s are a new pose rather than a motion (a world rotation read
// from directions that turned by 60 degrees can itself turn by 120 or more): any turn is allowed.
inline constexpr double kNewPoseDegrees = 60.0;

// max(kPopDegrees, kTurnPerBoneTurn x observed_bone_turn_degrees); 180 (anything) from
// kNewPoseDegrees on.
inline double AllowedTurnDegrees(double observed_bone_turn_degrees) {
  if (observed_bone_turn_degrees >= kNewPoseDegrees) return 180.0;
  return observed_bone_turn_degrees > kJumpDegrees ? kTurnPerBoneTurn * observed_bone_turn_degrees
                                                   : kPopDegrees;
}

// The bones (each named by its child joint c: the bone parent(c) -> c) whose directions decide
// joint j's world rotation: the bones to its children and, for the hips and shoulders, also the
// shin (forearm), whose plane gives the limb's twist. Empty for the leaves.
std::vector<int> BonesReadBy(int joint);

// BonesReadBy of the joint and of each of its ancestors.
std::vector<int> BonesDecidingLocalRotation(int joint);

// The largest turn (degrees) between frames f - 1 and f (1 <= f < frames) of the bones deciding
// joint j's local rotation, in (frames, 24, 3) joint positions.
double ObservedBoneTurnDegrees(absl::Span<const float> joints, int64_t f, int joint);

// One joint over a clip: the largest turn of its local rotation between consecutive frames
// (degrees; the frame where it ends; the observed bone turn in that frame), the largest turn in
// frames where its bones do not jump, and the frames that break the rule (turn beyond their
// allowance) with the largest excess (turn minus allowance, degrees).
struct JointContinuity {
  double max_turn_degrees = 0;
  int64_t max_turn_frame = 0;
  double bone_turn_at_max = 0;
  double max_turn_without_jump = 0;
  int64_t frames_beyond_allowance = 0;
  double max_excess_degrees = 0;
};

// Per joint, for rotations `motion` converted from `joints` ((num_frames, 24, 3)); all zero when
// the sizes disagree.
std::array<JointContinuity, kNumJoints> MeasureContinuity(const MotionFrames& motion,
                                                          absl::Span<const float> joints);

}  // namespace bailando::motion
