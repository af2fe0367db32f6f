// Motion cleanup: rigid bones, foot lock, no sinking (see motion_cleanup.h).
#include "core/motion/motion_cleanup.h"

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include "absl/strings/str_cat.h"
#include "core/common/constants.h"
#include "core/common/smpl_skeleton.h"
#include "core/common/status_macros.h"
#include "core/motion/dance_file.h"

namespace bailando::motion {
namespace {

// One leg's SMPL joints and its contact points (indices into kFootContactJoints).
struct Leg {
  int hip, knee, ankle, toe;
  int ankle_contact, toe_contact;
};
constexpr std::array<Leg, 2> kLegs = {{{kLeftHip, kLeftKnee, kLeftAnkle, kLeftFoot, 0, 2},
                                       {kRightHip, kRightKnee, kRightAnkle, kRightFoot, 1, 3}}};

using Eigen::Vector3d;

Vector3d At(const float* joints, int j) {
  return Eigen::Map<const Eigen::Vector3f>(joints + j * 3).cast<double>();
}
void Store(float* joints, int j, const Vector3d& p) {
  Eigen::Map<Eigen::Vector3f>(joints + j * 3) = p.cast<float>();
}

// Smoothstep of a release's progress (0..1), so that the catching up starts and ends with zero
// velocity.
double Smoothstep(double t) { return t * t * (3 - 2 * t); }

// The heading of a foot (radians about +y; 0 = +z) from its ankle -> toe.
double Heading(const Vector3d& foot) { return std::atan2(foot[0], foot[2]); }

// `angle` wrapped into (-pi, pi].
double WrapAngle(double angle) { return std::remainder(angle, 2 * M_PI); }

// Moves `lag` (how far the generated foot is ahead of its pin, in one coordinate or a distance)
// back by the pin's creep: nothing within `slack`, then at most `creep` per frame, and always
// enough to keep it within `max_lag`. Returns the new lag's length as a fraction of the old one
// (1 when the pin stays); `overdrawn` says whether `max_lag` had to pull it.
double CreepFraction(double lag, double slack, double creep, double max_lag, bool& overdrawn) {
  if (lag <= slack) return 1;
  double kept = std::max(slack, lag - creep);
  overdrawn = kept > max_lag;
  kept = std::min(kept, max_lag);
  return kept / lag;
}

// Keeps `target` (the ankle's goal) within the reach of a leg from `hip` (thigh + shin, a hair
// short of straight): the ankle rises over the pin as far as the leg needs (the heel lifts), and
// a pin further away horizontally than the leg reaches is pulled towards the hip. Returns
// whether it had to.
bool KeepWithinReach(const Vector3d& hip, double reach, Vector3d& target) {
  const double dx = target[0] - hip[0], dz = target[2] - hip[2];
  const double dy = target[1] - hip[1];
  const double horizontal = std::hypot(dx, dz);
  if (horizontal * horizontal + dy * dy <= reach * reach) return false;
  const double max_horizontal = 0.99 * reach;
  if (horizontal > max_horizontal) {
    target[0] = hip[0] + dx * max_horizontal / horizontal;
    target[2] = hip[2] + dz * max_horizontal / horizontal;
  }
  const double h = std::min(horizontal, max_horizontal);
  const double drop = std::sqrt(reach * reach - h * h);
  target[1] = std::max(target[1], hip[1] - drop);
  return true;
}

// The foot vector `foot` (ankle -> toe) of an ankle raised by `heel` metres over a toe that
// stays: as long, pointing further down.
Vector3d Pitched(const Vector3d& foot, double heel) {
  if (heel <= 0) return foot;
  const double length = foot.norm();
  const double horizontal = std::hypot(foot[0], foot[2]);
  const double down = std::max(foot[1] - heel, -length);
  const double along = std::sqrt(std::max(0.0, length * length - down * down));
  if (horizontal < 1e-9) return Vector3d(0, down, 0);
  return Vector3d(foot[0] * along / horizontal, down, foot[2] * along / horizontal);
}

// The horizontal length (metres) of the foot vector `foot` with its heel raised by `heel`: what a
// heading's turn moves the ankle round the toe by.
double ShownFootLength(const Vector3d& foot, double heel) {
  const Vector3d pitched = Pitched(foot, heel);
  return std::hypot(pitched[0], pitched[2]);
}

// The foot vector `foot` turned by `angle` radians about +y.
Vector3d TurnedAboutY(const Vector3d& foot, double angle) {
  const double c = std::cos(angle), s = std::sin(angle);
  return Vector3d(c * foot[0] + s * foot[2], foot[1], -s * foot[0] + c * foot[2]);
}

// The shortest distance between the segments a0-a1 and b0-b1 (metres), by the closest points'
// parameters clamped to the segments (Ericson, Real-Time Collision Detection, 5.1.9).
double SegmentDistance(const Vector3d& a0, const Vector3d& a1, const Vector3d& b0,
                       const Vector3d& b1) {
  const Vector3d d1 = a1 - a0, d2 = b1 - b0, r = a0 - b0;
  const double a = d1.squaredNorm(), e = d2.squaredNorm(), f = d2.dot(r);
  constexpr double kTiny = 1e-12;
  double s = 0, t = 0;
  if (a <= kTiny && e <= kTiny) return r.norm();
  if (a <= kTiny) {
    t = std::clamp(f / e, 0.0, 1.0);
  } else {
    const double c = d1.dot(r);
    if (e <= kTiny) {
      s = std::clamp(-c / a, 0.0, 1.0);
    } else {
      const double b = d1.dot(d2), denom = a * e - b * b;
      s = denom > kTiny ? std::clamp((b * f - c * e) / denom, 0.0, 1.0) : 0.0;
      t = (b * s + f) / e;
      if (t < 0) {
        t = 0;
        s = std::clamp(-c / a, 0.0, 1.0);
      } else if (t > 1) {
        t = 1;
        s = std::clamp((b - c) / a, 0.0, 1.0);
      }
    }
  }
  return ((a0 + d1 * s) - (b0 + d2 * t)).norm();
}

// How close the left and right legs' shins (knee -> ankle) and feet (ankle -> toe) of one frame
// come (metres, between centre lines).
double LegGap(const float* joints) {
  const Leg& l = kLegs[0];
  const Leg& r = kLegs[1];
  const std::array<std::pair<Vector3d, Vector3d>, 2> left = {
      std::pair{At(joints, l.knee), At(joints, l.ankle)},
      std::pair{At(joints, l.ankle), At(joints, l.toe)}};
  const std::array<std::pair<Vector3d, Vector3d>, 2> right = {
      std::pair{At(joints, r.knee), At(joints, r.ankle)},
      std::pair{At(joints, r.ankle), At(joints, r.toe)}};
  double gap = std::numeric_limits<double>::infinity();
  for (const auto& [a0, a1] : left) {
    for (const auto& [b0, b1] : right) gap = std::min(gap, SegmentDistance(a0, a1, b0, b1));
  }
  return gap;
}

// Two-bone IK: moves the knee and ankle of hip-knee-ankle (bone lengths kept) so that the ankle
// reaches `target` (or the nearest point the leg reaches), the knee bending in the plane it bent
// in before (`bend_direction`, updated; kept for a straight leg). Returns the ankle's new place.
Vector3d SolveLeg(const Vector3d& hip, Vector3d& knee, const Vector3d& ankle,
                  const Vector3d& target, Vector3d& bend_direction) {
  const double thigh = (knee - hip).norm();
  const double shin = (ankle - knee).norm();
  const Vector3d to_target = target - hip;
  const double distance = to_target.norm();
  if (distance < kMinBoneLength) return ankle;  // degenerate: leave the leg as it is
  const Vector3d axis = to_target / distance;
  const double reach = std::clamp(distance, std::abs(thigh - shin) + 1e-6, thigh + shin - 1e-6);
  const Vector3d knee_offset = knee - hip;
  const Vector3d bend = knee_offset - axis * knee_offset.dot(axis);
  if (const double n = bend.norm(); n > 1e-6) bend_direction = bend / n;
  // Law of cosines: the knee's distance along the axis, then off it.
  const double along = (thigh * thigh - shin * shin + reach * reach) / (2 * reach);
  const double off = std::sqrt(std::max(0.0, thigh * thigh - along * along));
  knee = hip + axis * along + bend_direction * off;
  return hip + axis * reach;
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
      fps_(fps),
      floor_y_(-FloorHeight(skeleton)),
      ik_(skeleton) {
  if (cleanup == MotionCleanup::kFootLock) locked_ik_.emplace(skeleton);
  if (cleanup == MotionCleanup::kFootLock || outputs.foot_contacts)
    contacts_.emplace(skeleton, fps);
}

MotionCleaner::FootOffset MotionCleaner::Shown(const LegLock& lock, double ankle_x, double ankle_z,
                                               double heading) {
  FootOffset shown;
  if (lock.locked) {
    shown = {lock.pin_x - ankle_x, lock.pin_z - ankle_z, WrapAngle(lock.pin_heading - heading)};
  } else if (lock.release_left > 0) {
    const double w = Smoothstep(lock.release_left);
    shown = {lock.released.x * w, lock.released.z * w, lock.released.heading * w};
    if (lock.stepping) shown.lift = kStepLift * std::sin(M_PI * lock.release_left);
  }
  shown.heel = lock.heel;
  return shown;
}

bool MotionCleaner::MovePin(LegLock& lock, double ankle_x, double ankle_z, double heading,
                            double foot_length) const {
  bool overdrawn = false, turned_too_far = false;
  const double lag = std::hypot(ankle_x - lock.pin_x, ankle_z - lock.pin_z);
  const double keep = CreepFraction(lag, kPinSlack, kPinCreepSpeed / fps_, kMaxPinDrift, overdrawn);
  lock.pin_x = ankle_x + (lock.pin_x - ankle_x) * keep;
  lock.pin_z = ankle_z + (lock.pin_z - ankle_z) * keep;
  const double turn = WrapAngle(lock.pin_heading - heading);
  const double keep_turn = CreepFraction(std::abs(turn), kHeadingSlack, kHeadingCreepSpeed / fps_,
                                         kMaxHeadingDrift, turned_too_far);
  const double old_heading = lock.pin_heading;
  lock.pin_heading = heading + turn * keep_turn;
  // A planted foot turns on its toe (the ball of the foot): the ankle's pin moves round it, and
  // while it turns fast the heel lifts.
  const double step = WrapAngle(lock.pin_heading - old_heading);
  lock.pin_x += foot_length * (std::sin(old_heading) - std::sin(lock.pin_heading));
  lock.pin_z += foot_length * (std::cos(old_heading) - std::cos(lock.pin_heading));
  const double heel_goal = std::abs(step) * fps_ > kPivotTurnSpeed ? kPivotHeelLift : 0.0;
  lock.heel += std::clamp(heel_goal - lock.heel, -kHeelSpeed / fps_, kHeelSpeed / fps_);
  return overdrawn;
}

// Starts the catch-up of a released foot from where it is `shown`; `stepping`: it steps (lifted).
// `foot_length` (metres) makes the heading's part of the gap a distance (the toe's arc).
void MotionCleaner::Release(LegLock& lock, const FootOffset& shown, double foot_length,
                            bool stepping) const {
  lock.locked = false;
  lock.stepping = stepping;
  lock.released = shown;
  lock.release_left = 1;
  lock.release_gap = std::max(
      {std::hypot(shown.x, shown.z), std::abs(shown.heading) * foot_length, kMinBoneLength});
}

// One frame of a catch-up: the gap closes by kCatchUpShare of the distance the generated ankle
// moved (`moved`, metres), at least kMinCatchUpSpeed x `pace`, a step over kMinStepSeconds at
// least, and the heading turns at most kMaxCatchUpTurnSpeed (the smoothstep turns it at up to 1.5
// times its mean rate).
void MotionCleaner::CatchUp(LegLock& lock, double moved, double pace) const {
  const double closed = std::max(kCatchUpShare * moved, kMinCatchUpSpeed * pace / fps_);
  double progress = closed / lock.release_gap;
  if (lock.stepping) progress = std::min(progress, 1 / (kMinStepSeconds * fps_));
  if (const double turn = std::abs(lock.released.heading); turn > 0) {
    progress = std::min(progress, kMaxCatchUpTurnSpeed / fps_ / (1.5 * turn));
  }
  lock.release_left = std::max(0.0, lock.release_left - progress);
}

MotionCleaner::FootOffset MotionCleaner::UpdatePin(LegLock& lock, bool in_contact, double ankle_x,
                                                   double ankle_z, double heading,
                                                   double foot_length, double pace,
                                                   FootLockStats& stats) const {
  const double moved = lock.seen ? std::hypot(ankle_x - lock.last_x, ankle_z - lock.last_z) : 0.0;
  lock.seen = true;
  lock.last_x = ankle_x;
  lock.last_z = ankle_z;
  const bool catching_up = !lock.locked && lock.release_left > 0;
  if (lock.locked && !in_contact) {  // lift-off: catch up with the generated foot
    Release(lock, Shown(lock, ankle_x, ankle_z, heading), foot_length, /*stepping=*/false);
  } else if (!lock.locked && in_contact && !(catching_up && lock.stepping)) {
    // Touch-down: pin the foot where it is shown.
    const FootOffset shown = Shown(lock, ankle_x, ankle_z, heading);
    lock.locked = true;
    lock.pin_x = ankle_x + shown.x;
    lock.pin_z = ankle_z + shown.z;
    lock.pin_heading = heading + shown.heading;
  }
  if (lock.locked) {
    ++stats.pinned;
    if (MovePin(lock, ankle_x, ankle_z, heading, foot_length)) {
      // The generated foot has stepped on: so does the shown one, lifted, and pins afresh.
      ++stats.stepped;
      Release(lock, Shown(lock, ankle_x, ankle_z, heading), foot_length, /*stepping=*/true);
    } else {
      stats.pivoting += lock.heel > 0 ? 1 : 0;
    }
  } else {
    lock.heel = std::max(0.0, lock.heel - kHeelSpeed / fps_);
  }
  if (!lock.locked && lock.release_left > 0) CatchUp(lock, moved, pace);
  return Shown(lock, ankle_x, ankle_z, heading);
}

double MotionCleaner::UpdatePace(const float* generated) {
  double pace = 1;
  if (last_generated_) {
    double speed = 0;  // metres this frame, the mean over the joints
    for (int j = 0; j < kNumJoints; ++j) {
      speed += (At(generated, j) - At(last_generated_->data(), j)).norm() / kNumJoints;
    }
    average_body_speed_ =
        average_body_speed_ > 0
            ? average_body_speed_ + (speed - average_body_speed_) / (kPaceAverageSeconds * fps_)
            : speed;
    if (average_body_speed_ > 0) {
      pace = std::clamp(speed / average_body_speed_, kMinCatchUpPace, 1.0);
    }
  }
  last_generated_.emplace();
  std::copy(generated, generated + kPoseChannels, last_generated_->begin());
  return pace;
}

void MotionCleaner::LockFeet(float* joints, const uint8_t* contacts, double pace,
                             FootLockStats& stats) {
  for (size_t l = 0; l < kLegs.size(); ++l) {
    const Leg& leg = kLegs[l];
    LegLock& lock = legs_[l];
    const Vector3d ankle = At(joints, leg.ankle);
    const Vector3d foot = At(joints, leg.toe) - ankle;
    const bool in_contact = contacts[leg.ankle_contact] != 0 || contacts[leg.toe_contact] != 0;
    const double foot_length = ShownFootLength(foot, lock.heel);  // as shown last frame
    const FootOffset offset =
        UpdatePin(lock, in_contact, ankle[0], ankle[2], Heading(foot), foot_length, pace, stats);
    if (offset.x == 0 && offset.z == 0 && offset.heading == 0 && offset.heel == 0 &&
        offset.lift == 0) {
      continue;
    }
    const Vector3d hip = At(joints, leg.hip);
    Vector3d knee = At(joints, leg.knee);
    Vector3d target(ankle[0] + offset.x, ankle[1] + offset.heel + offset.lift, ankle[2] + offset.z);
    const double reach = (knee - hip).norm() + (ankle - knee).norm() - 1e-4;
    if (KeepWithinReach(hip, reach, target)) {
      ++stats.out_of_reach;
      if (lock.locked) {  // the pin follows what the leg reaches
        lock.pin_x = target[0];
        lock.pin_z = target[2];
      }
    }
    const Vector3d solved = SolveLeg(hip, knee, ankle, target, lock.bend_direction);
    Store(joints, leg.knee, knee);
    Store(joints, leg.ankle, solved);
    // The foot turns with the pin's heading; a lifted heel pitches it down over its toe.
    Store(joints, leg.toe, solved + TurnedAboutY(Pitched(foot, offset.heel), offset.heading));
  }
}

void MotionCleaner::KeepLegsApart(const float* joints, const float* generated,
                                  FootLockStats& stats) {
  if (LegGap(joints) >= kMinLegGap || LegGap(generated) < kMinLegGap) return;
  // The pin that moved its foot furthest from the generated one lets go.
  int release = -1;
  double largest = -1;
  for (size_t l = 0; l < kLegs.size(); ++l) {
    if (!legs_[l].locked) continue;
    const double offset = (At(joints, kLegs[l].ankle) - At(generated, kLegs[l].ankle)).norm();
    if (offset > largest) {
      largest = offset;
      release = static_cast<int>(l);
    }
  }
  if (release < 0) return;  // no pin to let go: the feet already catch up
  const Leg& leg = kLegs[release];
  LegLock& lock = legs_[release];
  const Vector3d ankle = At(generated, leg.ankle);
  const Vector3d foot = At(generated, leg.toe) - ankle;
  Release(lock, Shown(lock, ankle[0], ankle[2], Heading(foot)), ShownFootLength(foot, lock.heel),
          /*stepping=*/true);
  ++stats.kept_apart;
}

void MotionCleaner::LiftRoot(MotionFrames& motion, const std::vector<float>& joints,
                             FootLockStats& stats) {
  const double fall = kLiftFallSpeed / fps_;
  for (int64_t f = 0; f < motion.num_frames; ++f) {
    double lowest = floor_y_;
    for (int j = 0; j < kNumJoints; ++j) {
      lowest = std::min(lowest, static_cast<double>(joints[(f * kNumJoints + j) * 3 + 1]));
    }
    lift_ = std::max(floor_y_ - lowest, std::max(0.0, lift_ - fall));
    stats.lifted_frames += lift_ > 0 ? 1 : 0;
    motion.root_positions[f * 3 + 1] += static_cast<float>(lift_);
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
    std::array<float, kPoseChannels> generated;
    for (int64_t f = 0; f < frames; ++f) {
      float* frame = &out.joints[f * kPoseChannels];
      std::copy(frame, frame + kPoseChannels, generated.begin());
      const double pace = UpdatePace(generated.data());
      LockFeet(frame, &out.foot_contacts[f * kNumFootContacts], pace, out.foot_lock);
      KeepLegsApart(frame, generated.data(), out.foot_lock);
    }
    ASSIGN_OR_RETURN(rotations, locked_ik_->Convert(out.joints, frames));
    // Lift the root wherever the locked pose reaches under the floor, then re-read the joints
    // from the rotations so that they are exactly its forward kinematics.
    LiftRoot(*rotations, ForwardKinematics(skeleton_, *rotations), out.foot_lock);
    out.joints = ForwardKinematics(skeleton_, *rotations);
  }
  if (!outputs_.foot_contacts) out.foot_contacts.clear();
  if (outputs_.rotations) out.rotations = std::move(rotations);
  return out;
}

}  // namespace bailando::motion
