// Joint positions <-> skeleton rotations on a RestSkeleton (rest_skeleton.h).
//
// Convention (the same in every output: BVH, glTF, the stream's MotionChunk.local_rotations):
//   - a rotation is a unit quaternion stored as (x, y, z, w), an active rotation of vectors;
//   - the local rotation of joint j is expressed in its parent's frame:
//       R_world[j] = R_world[parent(j)] * R_local[j],   R_world[root] = R_local[root];
//   - a joint's rotation turns the rest offsets of its children:
//       p[child] = p[j] + R_world[j] * offset[child],   p[root] = root_position;
//   - units are metres, +y up, the rest pose a T-pose facing +z.
//
// Inverse kinematics reads each joint's world rotation from its children's positions:
//   - joints with several children (pelvis, spine3): the rotation that best maps the rest
//     directions onto the observed ones (Kabsch), twist included;
//   - hips and shoulders: the bone direction plus the plane of the limb (the knee's or elbow's
//     bend), so the thigh's and upper arm's twist follow the limb: the twist turns the plane onto
//     the rest one (knees bend about +x, elbows forwards). The plane is trusted fully for bends
//     over 20 degrees. A straighter limb (the plane is ignored under 5 degrees) keeps the twist it
//     last showed, and when it bends again the plane regains its say over at least 10 frames.
//     Bends up to 25 degrees may be backwards (hyperextension), so there the plane is read with
//     the sign that keeps the twist continuous. So the twist does not jump, and poses whose limbs
//     bend forwards by 25 degrees or more are recovered exactly;
//   - every other joint with one child: the smallest rotation that turns the bone from where its
//     parent's rotation puts it to where it is (minimal twist: knees and elbows become hinges);
//   - hands, feet and the head (no children): the parent's rotation (local identity).
// Continuity (continuity.h, docs/motion.md "Continuity"): quaternion signs continue from frame to
// frame (no flips); a degenerate best fit (children nearly collinear) leans on the previous
// frame's rotation; and no local rotation turns further than the joints allow (a guard limits it).
// The state between frames (the previous frame's local and world rotations, bone directions and
// limb twists) is carried by the converter: converting a clip in chunks gives exactly the
// whole-clip result.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/types/span.h"
#include "core/motion/rest_skeleton.h"

namespace bailando::motion {

// An animation on a rest skeleton.
struct MotionFrames {
  int64_t num_frames = 0;
  std::vector<float> local_rotations;  // (num_frames, 24, 4): x, y, z, w
  std::vector<float> root_positions;   // (num_frames, 3): the pelvis, world metres
};

class InverseKinematics {
 public:
  explicit InverseKinematics(const RestSkeleton& skeleton);

  // The next `frames` frames of a stream: (frames, 24, 3) world joint positions, metres, SMPL
  // order. Fails (INVALID_ARGUMENT, naming the frame and bone) on wrong sizes, non-finite values
  // and bones shorter than kMinBoneLength; a failed call leaves the stream's state unchanged.
  absl::StatusOr<MotionFrames> Convert(absl::Span<const float> joints, int64_t frames);

  const RestSkeleton& skeleton() const { return skeleton_; }
  int64_t frames_converted() const { return frames_converted_; }

  // What one frame hands to the next. Convert works on a copy, so that a failed call leaves the
  // stream's state unchanged.
  struct FrameState {
    // The previous frame's local rotations (x, y, z, w), for sign continuity and the guard
    // against pops; its world rotations, the prior of a degenerate best fit; its observed unit
    // bone directions (by child joint), to tell whether the joints jumped.
    std::array<std::array<double, 4>, kNumJoints> local{};
    std::array<std::array<double, 4>, kNumJoints> world{};
    std::array<std::array<double, 3>, kNumJoints> bones{};
    // What the hips and shoulders last took from their limb plane: the twist (radians, from the
    // minimal-twist frame) and how much the plane was trusted (0..1; 1 before the first frame).
    std::array<double, kNumJoints> twist_angle{};
    std::array<double, kNumJoints> twist_trust = Filled(1.0);

   private:
    static std::array<double, kNumJoints> Filled(double v) {
      std::array<double, kNumJoints> a;
      a.fill(v);
      return a;
    }
  };

 private:
  RestSkeleton skeleton_;
  int64_t frames_converted_ = 0;
  FrameState state_;
};

// World joint positions (num_frames, 24, 3), metres, of an animation.
std::vector<float> ForwardKinematics(const RestSkeleton& skeleton, const MotionFrames& motion);

// Per-joint distance between two joint sequences of the same size, in millimetres.
struct PositionError {
  double mean_mm = 0;
  double p99_mm = 0;
  double max_mm = 0;
};
PositionError MeasurePositionError(absl::Span<const float> a, absl::Span<const float> b);

// A pop: a local rotation turning by more than this between consecutive frames (30 degrees in
// 1/60 s is 1800 degrees a second, far beyond a dancer's). continuity.h tells pops the joints
// explain from those the inverse kinematics would make.
inline constexpr double kPopDegrees = 30.0;

// The largest rotation (degrees) any joint's local rotation makes between consecutive frames,
// and how many frames turn some joint by more than `pop_degrees`.
struct RotationJumps {
  double max_degrees = 0;
  int64_t pops = 0;
  int64_t worst_frame = 0;  // where the largest turn ends
  int worst_joint = 0;
};
RotationJumps MeasureRotationJumps(const MotionFrames& motion, double pop_degrees = kPopDegrees);

// The angle (degrees) between two rotations given as (x, y, z, w), whatever their signs.
double RotationAngleDegrees(const float* a, const float* b);

}  // namespace bailando::motion
