// Biovision Hierarchy (.bvh) text of an animation on a RestSkeleton: the SMPL hierarchy named as
// StreamHeader.joint_names, OFFSETs from the rest skeleton in metres, the root with 6 channels
// (Xposition Yposition Zposition Zrotation Xrotation Yrotation), every other joint with 3
// (Zrotation Xrotation Yrotation), rotations in degrees. A joint's channels compose as
// R = Rz * Rx * Ry (Z outermost), in its parent's frame: the local rotations of kinematics.h.
// Leaf joints (head, hands, feet) end in an End Site a short way along their bone.
#pragma once

#include <string>

#include "core/motion/kinematics.h"

namespace bailando::motion {

std::string BvhText(const RestSkeleton& skeleton, const MotionFrames& motion, double fps);

// Z, X, Y angles in radians with R = Rz(z) * Rx(x) * Ry(y) for the unit quaternion
// (x, y, z, w); x in [-pi/2, pi/2].
std::array<double, 3> QuaternionToEulerZxy(const float* xyzw);

}  // namespace bailando::motion
