// Model-space poses -> world joint positions (docs/bailando-model.md, "Data layout"). A model-space
// frame is 72 floats: channels 0..2 are the root's per-frame velocity, joints 1..23 are relative to
// the root. No LibTorch here.
#pragma once

#include <cstdint>

namespace bailando::model {

// Replaces channels 0..2 of every frame by the root position: p[0] = root, p[i] = p[i-1] + v[i-1]
// (float32 running sum, as the original's loop). `root` (3 floats) is the position of the first
// frame on entry and of the frame after the last on return, so calls can continue a stream.
// pose: (frames, 72) in place.
void IntegrateRoot(float* pose, int64_t frames, float root[3]);

// World positions: joint 0 = root position, joint j = relative position + root position.
// pose: (frames, 72) model space (velocities) -> joints: (frames, 24, 3); `root` as above.
void ModelSpaceToWorld(const float* pose, int64_t frames, float root[3], float* joints);

}  // namespace bailando::model
