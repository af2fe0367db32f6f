// Cleanup of generated joints before they leave the project (the stream's
// OutputOptions.cleanup, `bailando generate/export --cleanup`; docs/motion.md "Cleanup"):
//   - kNone: the generated joints, exactly;
//   - kRigid: the joints become forward kinematics of their inverse-kinematics rotations on the
//     rest skeleton (fixed bone lengths), so joints, rotations and files agree exactly;
//   - kFootLock: kRigid, then each leg whose ankle or toe is in contact (foot_contacts.h) has its
//     ankle pinned horizontally where it touched down (two-bone IK hip-knee-ankle; the foot keeps
//     its orientation, the ankle its height), blended in and out over kLockBlendFrames; then the
//     root is raised wherever a joint is under the floor (y = -FloorHeight, where the files
//     stand). The rotations are re-read from the locked joints.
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

// How a pin blends in after touch-down and out after lift-off: 3 frames = 0.05 s at 60 fps
// (smoothstep; longer blends let a landing foot slide on while the pin takes hold).
inline constexpr int kLockBlendFrames = 3;
// A pin is released (and blends out) once the generated ankle has moved this far from it
// horizontally, metres: the dance has clearly stepped on, and a leg held back further would
// stretch or snap when released.
inline constexpr double kMaxPinDrift = 0.15;

struct CleanedMotion {
  int64_t num_frames = 0;
  std::vector<float> joints;              // (num_frames, 24, 3) world metres: what to send
  std::optional<MotionFrames> rotations;  // with Outputs::rotations: the rotations of `joints`
  std::vector<uint8_t> foot_contacts;     // with Outputs::foot_contacts: (num_frames, 4), 0 / 1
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
  struct LegLock {
    bool locked = false;
    int blend = 0;  // 0 .. kLockBlendFrames: how far the pin has blended in
    double pin_x = 0, pin_z = 0;
    Eigen::Vector3d bend_direction{0, 0, 1};  // the knee's last bend direction (for a straight leg)
  };
  // Pins the legs of one frame of rigid joints (24 x 3, modified in place) by its contacts.
  void LockFeet(float* joints, const uint8_t* contacts);

  RestSkeleton skeleton_;
  MotionCleanup cleanup_;
  Outputs outputs_;
  double floor_y_;                               // -FloorHeight(skeleton)
  InverseKinematics ik_;                         // the generated joints' rotations
  std::optional<InverseKinematics> locked_ik_;   // kFootLock: the locked joints' rotations
  std::optional<FootContactDetector> contacts_;  // foot contacts or kFootLock
  std::array<LegLock, 2> legs_{};                // left, right
};

}  // namespace bailando::motion
