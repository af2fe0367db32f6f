// glTF 2.0 binary (.glb) of an animation on a RestSkeleton, written with tinygltf (Debian
// libtinygltf): 24 joint nodes in the SMPL hierarchy (named as StreamHeader.joint_names, rest
// offsets as translations), a skin whose bind pose is the rest T-pose (inverse bind matrices),
// a skinned figure (one capsule per bone and a head, each bound rigidly to the joint that moves
// it, coloured by side: left blue, right orange) so that any viewer shows a body, and one
// animation: a rotation per joint (the local rotations of kinematics.h, LINEAR) and the root's
// translation, keyed at every frame. glTF is +y up, metres, the figure faces +z.
#pragma once

#include <string>

#include "absl/status/statusor.h"
#include "core/motion/kinematics.h"

namespace bailando::motion {

// The .glb bytes. Fails (INTERNAL) only if tinygltf cannot serialise the model.
absl::StatusOr<std::string> GlbBytes(const RestSkeleton& skeleton, const MotionFrames& motion,
                                     double fps);

}  // namespace bailando::motion
