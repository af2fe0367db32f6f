// Cleanup of generated joints before they leave the project (the stream's
// OutputOptions.cleanup, `bailando generate/export --cleanup`; docs/motion.md "Cleanup"):
//   - kNone: the generated joints, exactly;
//   - kRigid: the joints become forward kinematics of their inverse-kinematics rotations on the
//     rest skeleton (fixed bone lengths), so joints, rotations and files agree exactly;
//   - kFootLock: kRigid, then each leg whose ankle or toe is in contact (foot_contacts.h) has its
//     ankle pinned horizontally, and its foot's heading, where it touched down (two-bone IK
//     hip-knee-ankle; the ankle keeps its height, the foot its pitch); the pin creeps, pivots on
//     the toe, steps and catches up as described below; then the root is lifted wherever a joint
//     is under the floor (y = -FloorHeight, where the files stand), falling back slowly. The
//     rotations are re-read from the locked joints.
//
// Every step is causal (a frame depends on it and the frames before it), so there is no
// lookahead and a clip converted in chunks equals the whole clip: the cleaner carries the state
// (the inverse kinematics', the contact detector's and each leg's lock).
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/types/span.h"
#include "core/motion/foot_contacts.h"
#include "core/motion/kinematics.h"
#include "core/motion/rest_skeleton.h"

namespace bailando::motion {

enum class MotionCleanup { kNone, kRigid, kFootLock };

// Every option, in the enum's order.
inline constexpr std::array<MotionCleanup, 3> kMotionCleanups = {
    MotionCleanup::kNone, MotionCleanup::kRigid, MotionCleanup::kFootLock};

// "none", "rigid", "foot-lock" (the command lines' spelling) and back; INVALID_ARGUMENT naming
// the accepted names otherwise.
absl::StatusOr<MotionCleanup> MotionCleanupFromName(std::string_view name);
const char* MotionCleanupName(MotionCleanup cleanup);
std::vector<std::string> MotionCleanupNames();  // of kMotionCleanups, in order

// FOOT_LOCK's pins (docs/motion.md "Cleanup"). A pin holds a locked leg's ankle horizontally
// (x, z) and its foot's heading (the yaw of ankle -> toe) where they were at touch-down:
//   - it holds still while the generated ankle stays within kPinSlack of it, then creeps after it
//     at kPinCreepSpeed, slower than a foot that slides (Lodge's skating threshold is 0.3 m/s), so
//     that a long contact does not pile up a lag to snap back at lift-off;
//   - it never lags more than kMaxPinDrift: beyond, the foot steps after the generated one
//     (kStepLift, below), so that the leg is never stretched further;
//   - the heading does the same with kHeadingSlack, kHeadingCreepSpeed and kMaxHeadingDrift.
// At lift-off the foot catches up with the generated one as the generated one moves: each frame
// the gap closes by kCatchUpShare of the generated ankle's own step, and by at least
// kMinCatchUpSpeed x the dance's pace (below; smoothstep over the gap), so the shown foot speeds
// up and slows down when the generated one does (a step over kMinStepSeconds at least); its heading
// turns no faster than kMaxCatchUpTurnSpeed. A new contact pins the foot where it is shown, so
// nothing jumps.
inline constexpr double kPinSlack = 0.10;          // metres
inline constexpr double kPinCreepSpeed = 0.2;      // metres per second
inline constexpr double kMaxPinDrift = 0.15;       // metres
inline constexpr double kHeadingSlack = 0.1;       // radians (the toe: ~13 mm)
inline constexpr double kHeadingCreepSpeed = 1.0;  // radians per second (the toe: ~0.13 m/s)
inline constexpr double kMaxHeadingDrift = 1.0;    // radians
inline constexpr double kCatchUpShare = 1.0;       // of the generated ankle's step
inline constexpr double kMinCatchUpSpeed = 2.0;    // metres per second
// The heading's part of a catch-up turns the foot at most this fast (radians per second, as fast as
// the generated feet spin): closing a 45 degree heading gap at kMinCatchUpSpeed snapped the foot
// round by 15-27 degrees a frame. Slower, a foot still turning comes in the other leg's way more
// often (8 rad/s: the legs within 6 cm in 0.17 % of the frames, 12: 0.09 %, no limit: 0.04 %).
inline constexpr double kMaxCatchUpTurnSpeed = 12.0;
// The dance's pace: the generated body's speed this frame (the mean over its 24 joints) over its
// exponential average over kPaceAverageSeconds, at most 1 and at least kMinCatchUpPace. Where the
// dance slows into a motion beat (a minimum of that speed, what the Beat Align Score counts) a
// catch-up at kMinCatchUpSpeed filled the minimum in and moved or removed the beat; scaled by the
// pace it slows down with the dance (docs/motion.md, "Cleanup", step 5). Never below a quarter, so
// a catch-up in a still passage still ends (in 0.3 s for kMaxPinDrift; a tenth let a dance skate
// again), and never above 1 (faster catch-ups where the dance speeds up snapped more shins).
inline constexpr double kPaceAverageSeconds = 0.5;
inline constexpr double kMinCatchUpPace = 0.25;
// A step (a catch-up that lifts the foot) takes at least this long (seconds). At kMinCatchUpSpeed
// a step closed its 0.15 m in 4-5 frames, and in fewer with a fast generated foot, the lift
// rising 30-40 mm in the first: the shin and thigh snapped round by more than 15 degrees a frame
// (docs/motion.md, "Leg bones that jump"). A lift-off's catch-up is not held back: the foot in the
// air would lag the generated one.
inline constexpr double kMinStepSeconds = 0.1;
// A pin's heading turns about the toe (the ankle's pin moves round it). While it turns faster than
// kPivotTurnSpeed the foot pivots on its ball: the heel rises to kPivotHeelLift at kHeelSpeed (and
// comes down as fast), the toe keeping its height.
inline constexpr double kPivotTurnSpeed = 2.0;  // radians per second
inline constexpr double kPivotHeelLift = 0.03;  // metres
inline constexpr double kHeelSpeed = 0.4;       // metres per second
// A generated foot that gets kMaxPinDrift away from its pin while still in contact has stepped:
// the shown foot follows it in a step, lifted by up to kStepLift (a sine arc over the catch-up),
// and pins afresh where it lands.
inline constexpr double kStepLift = 0.05;  // metres
// The root's lift (y only, so that no joint is under the floor) rises as soon as a joint would
// be under the floor but falls back at most this fast (metres per second), so that a jump or a
// bounce of a dance that sinks keeps its height and its timing instead of being pressed flat onto
// the floor frame by frame.
inline constexpr double kLiftFallSpeed = 0.05;
// A pin holds a foot where the generated one has left, so the other leg can come through that
// place. The generated legs seldom touch, the pinned ones did: shins and feet within 10 cm of
// each other (centre lines; a shin or a foot is about 10 cm thick) in 1.8-1.9 % of the demo
// model's frames, against 0.04 % generated. Where the two legs' shins or feet come within
// kMinLegGap while the generated legs are further apart, the pin that moved its foot furthest
// lets go and the foot steps back to the generated one (docs/motion.md, "Cleanup").
inline constexpr double kMinLegGap = 0.10;  // metres

// What FOOT_LOCK did, in leg-frames (a frame counts once per leg).
struct FootLockStats {
  int64_t pinned = 0;         // a leg held by a pin
  int64_t stepped = 0;        // pins the generated foot left kMaxPinDrift behind: the foot stepped
  int64_t out_of_reach = 0;   // of which the pin was beyond the leg's reach: pulled in, or the
                              // ankle raised to where the leg reaches over the pin
  int64_t pivoting = 0;       // of which the foot pivoted on its toe, the heel lifted
  int64_t kept_apart = 0;     // pins let go because the legs came within kMinLegGap
  int64_t lifted_frames = 0;  // frames whose root was lifted
};

struct CleanedMotion {
  int64_t num_frames = 0;
  std::vector<float> joints;              // (num_frames, 24, 3) world metres: what to send
  std::optional<MotionFrames> rotations;  // with Outputs::rotations: the rotations of `joints`
  std::vector<uint8_t> foot_contacts;     // with Outputs::foot_contacts: (num_frames, 4), 0 / 1
  FootLockStats foot_lock;                // kFootLock: these frames' counts
};

class MotionCleaner {
 public:
  struct Outputs {
    bool rotations = false;      // fill CleanedMotion::rotations
    bool foot_contacts = false;  // fill CleanedMotion::foot_contacts
  };
  MotionCleaner(const RestSkeleton& skeleton, MotionCleanup cleanup, Outputs outputs, double fps);

  // The next `frames` frames of a stream, (frames, 24, 3) generated world positions, metres.
  // Fails as InverseKinematics::Convert does (INVALID_ARGUMENT naming the frame and bone), before
  // any state changes; what follows that first check cannot fail on the joints it accepted.
  absl::StatusOr<CleanedMotion> Convert(absl::Span<const float> joints, int64_t frames);

  MotionCleanup cleanup() const { return cleanup_; }

 private:
  // Where a leg's foot is shown, against the generated one: horizontal (x, z, metres) and the
  // foot's heading (radians about +y).
  struct FootOffset {
    double x = 0, z = 0, heading = 0;
    double heel = 0;  // metres the ankle is raised over the toe (a pivot)
    double lift = 0;  // metres the whole foot is raised (a step)
  };
  struct LegLock {
    bool locked = false;
    double pin_x = 0, pin_z = 0, pin_heading = 0;  // while locked
    // A catch-up: the offset at release, the share of it still shown (1 -> 0; smoothstep) and
    // the gap it closes (metres).
    FootOffset released;
    double release_left = 0, release_gap = 0;
    // The generated ankle's last x, z (once seen), for how far it moves.
    bool seen = false;
    double last_x = 0, last_z = 0;
    bool stepping = false;  // the catch-up is a step: lifted, and no new pin before it lands
    double heel = 0;        // metres the heel is lifted (while the foot pivots)
    // The knee's last bend direction (unit, for a straight leg).
    Eigen::Vector3d bend_direction{0, 0, 1};
  };
  // This frame's offset of a leg's foot after its contact (`in_contact`) moved its pin or
  // released it; the ankle's x, z and the heading are the generated foot's.
  // `foot_length`: the generated foot's horizontal length (ankle -> toe), metres.
  // `pace`: the dance's pace this frame (UpdatePace).
  FootOffset UpdatePin(LegLock& lock, bool in_contact, double ankle_x, double ankle_z,
                       double heading, double foot_length, double pace, FootLockStats& stats) const;
  // Where a leg's foot is shown now against the generated one.
  static FootOffset Shown(const LegLock& lock, double ankle_x, double ankle_z, double heading);
  // A locked pin's creep after the generated foot, its pivot about the toe and the heel's lift;
  // true when the generated foot is further than kMaxPinDrift from it (it must step).
  bool MovePin(LegLock& lock, double ankle_x, double ankle_z, double heading,
               double foot_length) const;
  // Releases a pin: the foot, where it is `shown`, catches up with the generated one.
  void Release(LegLock& lock, const FootOffset& shown, double foot_length, bool stepping) const;
  void CatchUp(LegLock& lock, double moved, double pace) const;
  // The dance's pace at this frame of rigid generated joints (24 x 3; see kMinCatchUpPace), and
  // the body's speed carried on to the next frame.
  double UpdatePace(const float* generated);
  // Pins the legs of one frame of rigid joints (24 x 3, modified in place) by its contacts.
  void LockFeet(float* joints, const uint8_t* contacts, double pace, FootLockStats& stats);
  // After LockFeet's legs of one frame: `joints` the locked frame, `generated` its rigid joints.
  // Lets go of a pin that brought the legs within kMinLegGap (see there).
  void KeepLegsApart(const float* joints, const float* generated, FootLockStats& stats);
  // Lifts the root of each frame of `motion` so that no joint of its forward kinematics
  // (`joints`, (frames, 24, 3)) is under the floor, falling back at most kLiftFallSpeed.
  void LiftRoot(MotionFrames& motion, const std::vector<float>& joints, FootLockStats& stats);

  RestSkeleton skeleton_;
  MotionCleanup cleanup_;
  Outputs outputs_;
  double fps_;
  double floor_y_;                               // -FloorHeight(skeleton)
  InverseKinematics ik_;                         // the generated joints' rotations
  std::optional<InverseKinematics> locked_ik_;   // kFootLock: the locked joints' rotations
  std::optional<FootContactDetector> contacts_;  // foot contacts or kFootLock
  std::array<LegLock, 2> legs_{};                // left, right
  double lift_ = 0;                              // the last frame's root lift, metres
  // UpdatePace's state: the last generated frame (once seen) and the body's average speed
  // (metres a frame; 0 until it has moved).
  std::optional<std::array<float, kPoseChannels>> last_generated_;
  double average_body_speed_ = 0;
};

}  // namespace bailando::motion
