// Motion cleanup: rigid bones, foot lock, no sinking (see motion_cleanup.h).
#include "core/motion/motion_cleanup.h"

#include <algorithm>
#include <cmath>

#include "absl/strings/str_cat.h"
#include "core/common/constants.h"
#include "core/common/status_macros.h"
#include "core/motion/dance_file.h"

namespace bailando::motion {
namespace {

// One leg's SMPL joints and its contact points (indices into kFootContactJoints).
struct Leg {
  int hip, knee, ankle, toe;
  int ankle_contact, toe_contact;
};
constexpr std::array<Leg, 2> kLegs = {{{1, 4, 7, 10, 0, 2}, {2, 5, 8, 11, 1, 3}}};

Eigen::Vector3d At(const float* joints, int j) {
  return {joints[j * 3], joints[j * 3 + 1], joints[j * 3 + 2]};
}
void Store(float* joints, int j, const Eigen::Vector3d& p) {
  for (int c = 0; c < 3; ++c) joints[j * 3 + c] = static_cast<float>(p[c]);
}
Eigen::Vector3d Sub(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return {a[0] - b[0], a[1] - b[1], a[2] - b[2]};
}
Eigen::Vector3d AddScaled(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double s) {
  return {a[0] + b[0] * s, a[1] + b[1] * s, a[2] + b[2] * s};
}
double Dot(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}
double Norm(const Eigen::Vector3d& a) { return std::sqrt(Dot(a, a)); }

// Smoothstep of a blend's progress, so a pin's pull starts and ends with zero velocity.
double BlendWeight(int blend) {
  const double t = static_cast<double>(blend) / kLockBlendFrames;
  return t * t * (3 - 2 * t);
}

// Two-bone IK: moves the knee and ankle of hip-knee-ankle (bone lengths kept) so that the ankle
// reaches `target` (or the nearest point the leg reaches), the knee bending in the plane it bent
// in before (`bend_direction`, updated; kept for a straight leg). Returns the ankle's new place.
Eigen::Vector3d SolveLeg(const Eigen::Vector3d& hip, Eigen::Vector3d& knee,
                         const Eigen::Vector3d& ankle, const Eigen::Vector3d& target,
                         Eigen::Vector3d& bend_direction) {
  const double thigh = Norm(Sub(knee, hip));
  const double shin = Norm(Sub(ankle, knee));
  const Eigen::Vector3d to_target = Sub(target, hip);
  const double distance = Norm(to_target);
  if (distance < kMinBoneLength) return ankle;  // degenerate: leave the leg as it is
  const Eigen::Vector3d axis = AddScaled({0, 0, 0}, to_target, 1 / distance);
  const double reach = std::clamp(distance, std::abs(thigh - shin) + 1e-6, thigh + shin - 1e-6);
  const Eigen::Vector3d knee_offset = Sub(knee, hip);
  Eigen::Vector3d bend = AddScaled(knee_offset, axis, -Dot(knee_offset, axis));
  if (const double n = Norm(bend); n > 1e-6) {
    bend_direction = AddScaled({0, 0, 0}, bend, 1 / n);
  }
  bend = bend_direction;
  // Law of cosines: the knee's distance along the axis, then off it.
  const double along = (thigh * thigh - shin * shin + reach * reach) / (2 * reach);
  const double off = std::sqrt(std::max(0.0, thigh * thigh - along * along));
  knee = AddScaled(AddScaled(hip, axis, along), bend, off);
  return AddScaled(hip, axis, reach);
}

}  // namespace

absl::StatusOr<MotionCleanup> MotionCleanupFromName(std::string_view name) {
  if (name == "none") return MotionCleanup::kNone;
  if (name == "rigid") return MotionCleanup::kRigid;
  if (name == "foot-lock") return MotionCleanup::kFootLock;
  return absl::InvalidArgumentError(
      absl::StrCat("cleanup \"", std::string(name), "\" is not one of none, rigid, foot-lock"));
}

const char* MotionCleanupName(MotionCleanup cleanup) {
  switch (cleanup) {
    case MotionCleanup::kNone:
      return "none";
    case MotionCleanup::kRigid:
      return "rigid";
    case MotionCleanup::kFootLock:
      return "foot-lock";
  }
  return "none";
}

std::vector<std::string> MotionCleanupNames() {
  std::vector<std::string> names;
  for (MotionCleanup cleanup : kMotionCleanups) names.push_back(MotionCleanupName(cleanup));
  return names;
}

MotionCleaner::MotionCleaner(const RestSkeleton& skeleton, MotionCleanup cleanup, Outputs outputs,
                             double fps)
    : skeleton_(skeleton),
      cleanup_(cleanup),
      outputs_(outputs),
      floor_y_(-FloorHeight(skeleton)),
      ik_(skeleton) {
  if (cleanup == MotionCleanup::kFootLock) locked_ik_.emplace(skeleton);
  if (cleanup == MotionCleanup::kFootLock || outputs.foot_contacts)
    contacts_.emplace(skeleton, fps);
}

void MotionCleaner::LockFeet(float* joints, const uint8_t* contacts) {
  for (size_t l = 0; l < kLegs.size(); ++l) {
    const Leg& leg = kLegs[l];
    LegLock& lock = legs_[l];
    const Eigen::Vector3d ankle = At(joints, leg.ankle);
    const bool in_contact = contacts[leg.ankle_contact] != 0 || contacts[leg.toe_contact] != 0;
    if (lock.locked) {
      const double drift = std::hypot(ankle[0] - lock.pin_x, ankle[2] - lock.pin_z);
      if (!in_contact || drift > kMaxPinDrift) lock.locked = false;
    } else if (in_contact && lock.blend == 0) {
      lock.locked = true;  // touch-down: pin where the ankle is now
      lock.pin_x = ankle[0];
      lock.pin_z = ankle[2];
    }
    lock.blend = std::clamp(lock.blend + (lock.locked ? 1 : -1), 0, kLockBlendFrames);
    if (lock.blend == 0) continue;
    const double w = BlendWeight(lock.blend);
    const Eigen::Vector3d target = {ankle[0] + w * (lock.pin_x - ankle[0]), ankle[1],
                                    ankle[2] + w * (lock.pin_z - ankle[2])};
    Eigen::Vector3d knee = At(joints, leg.knee);
    const Eigen::Vector3d solved =
        SolveLeg(At(joints, leg.hip), knee, ankle, target, lock.bend_direction);
    // The foot moves with the ankle, keeping its orientation.
    const Eigen::Vector3d shift = Sub(solved, ankle);
    Store(joints, leg.knee, knee);
    Store(joints, leg.ankle, solved);
    Store(joints, leg.toe, AddScaled(At(joints, leg.toe), shift, 1));
  }
}

absl::StatusOr<CleanedMotion> MotionCleaner::Convert(absl::Span<const float> joints,
                                                     int64_t frames) {
  const bool need_rotations = outputs_.rotations || cleanup_ != MotionCleanup::kNone;
  CleanedMotion out;
  out.num_frames = frames;
  std::optional<MotionFrames> rotations;
  if (need_rotations) {
    ASSIGN_OR_RETURN(rotations, ik_.Convert(joints, frames));
  } else if (static_cast<int64_t>(joints.size()) != frames * kPoseChannels) {
    return absl::InvalidArgumentError(
        absl::StrCat("cleanup: ", joints.size(), " joint values for ", frames, " frames"));
  } else if (const auto bad = std::find_if(joints.begin(), joints.end(),
                                           [](float v) { return !std::isfinite(v); });
             bad != joints.end()) {
    // Without the IK's checks the contacts would carry a NaN into their state.
    return absl::InvalidArgumentError(absl::StrCat(
        "cleanup: frame ", (bad - joints.begin()) / kPoseChannels, " has a non-finite value"));
  }
  if (cleanup_ == MotionCleanup::kNone) {
    out.joints.assign(joints.begin(), joints.end());
  } else {
    out.joints = ForwardKinematics(skeleton_, *rotations);
  }
  if (contacts_) {
    ASSIGN_OR_RETURN(out.foot_contacts, contacts_->Detect(out.joints, frames));
  }
  if (cleanup_ == MotionCleanup::kFootLock) {
    for (int64_t f = 0; f < frames; ++f) {
      LockFeet(&out.joints[f * kPoseChannels], &out.foot_contacts[f * kNumFootContacts]);
    }
    ASSIGN_OR_RETURN(rotations, locked_ik_->Convert(out.joints, frames));
    // Raise the root wherever the locked pose reaches under the floor, then re-read the joints
    // from the rotations so that they are exactly its forward kinematics.
    std::vector<float> locked = ForwardKinematics(skeleton_, *rotations);
    for (int64_t f = 0; f < frames; ++f) {
      double lowest = floor_y_;
      for (int j = 0; j < kNumJoints; ++j) {
        lowest = std::min(lowest, static_cast<double>(locked[(f * kNumJoints + j) * 3 + 1]));
      }
      rotations->root_positions[f * 3 + 1] += static_cast<float>(floor_y_ - lowest);
    }
    out.joints = ForwardKinematics(skeleton_, *rotations);
  }
  if (!outputs_.foot_contacts) out.foot_contacts.clear();
  if (outputs_.rotations) out.rotations = std::move(rotations);
  return out;
}

}  // namespace bailando::motion
