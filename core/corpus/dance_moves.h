// The move library of the procedural choreography: lower-body moves (bounce, sway, step-touch,
// squat, kick, lunge, turn) and upper-body moves (relaxed swing, arm swing, raises, clap, punch,
// twist, raise-the-roof), each as one key pose per beat of a phrase. Keys are deltas of joint
// angles (and root offsets) added to the dancer's base posture; a key is reached exactly on its
// beat, which is what makes the beats the motion's accents.
#pragma once

#include <vector>

#include "core/corpus/skeleton.h"

namespace bailando::corpus {

enum class LowerMove { kBounce, kSway, kStepTouch, kSquat, kKick, kLunge, kTurn };
enum class UpperMove { kRelaxed, kArmSwing, kArmRaise, kClap, kPunch, kTwist, kRaiseTheRoof };
inline constexpr int kNumLowerMoves = 7;
inline constexpr int kNumUpperMoves = 7;
const char* LowerMoveName(LowerMove move);  // "bounce", "step_touch", ...
const char* UpperMoveName(UpperMove move);

// One beat of a move. `delta` is reached on the beat. `lift` is added during the transition to
// the next key with weight sin^2(pi * phase), which is 0 (with zero slope) on both beats, e.g. a
// stepping leg that leaves the floor between beats.
struct MoveKey {
  SkeletonPose delta;  // euler: radians added to the base; root_position: metres in the dancer's
                       // frame (x left, z forward; y unused, the floor sets the height)
  SkeletonPose lift;
};

struct MoveParams {
  int num_beats = 4;  // phrase length
  int beats_per_bar = 4;
  // Per beat of the phrase: movement size, ~0.3 (quiet) .. ~1.2 (full energy, accented downbeat).
  std::vector<double> amplitude;
  bool mirror = false;     // start with the right side instead of the left
  int variant = 0;         // a sub-pattern: arm raise alternate / both / out; step-touch and lunge
                           // sideways (even) or forward-back (odd)
  int turn_direction = 1;  // +1 anticlockwise seen from above, -1 clockwise
};

// Keys for one phrase (num_beats entries). A turn also reports its total yaw (radians) through
// `heading_change`, which the choreography carries into the following phrases.
std::vector<MoveKey> LowerMoveKeys(LowerMove move, const MoveParams& params,
                                   double* heading_change);
std::vector<MoveKey> UpperMoveKeys(UpperMove move, const MoveParams& params);

// The standing posture every delta is added to: soft knees, arms hanging, elbows bent by
// `elbow_carriage_rad`, the torso leaning forward by `lean_rad`.
SkeletonPose BasePosture(double elbow_carriage_rad, double lean_rad);

// Adds b * weight to a (angles and root offset).
void AddScaled(SkeletonPose& a, const SkeletonPose& b, double weight);

}  // namespace bailando::corpus
