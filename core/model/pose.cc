// Root integration and world-joint conversion.
#include "core/model/pose.h"

#include "core/common/constants.h"

namespace bailando::model {

void IntegrateRoot(float* pose, int64_t frames, float root[3]) {
  for (int64_t f = 0; f < frames; ++f) {
    float* frame = pose + f * kPoseChannels;
    for (int c = 0; c < 3; ++c) {
      const float velocity = frame[c];
      frame[c] = root[c];
      root[c] = root[c] + velocity;
    }
  }
}

void ModelSpaceToWorld(const float* pose, int64_t frames, float root[3], float* joints) {
  for (int64_t f = 0; f < frames; ++f) {
    const float* in = pose + f * kPoseChannels;
    float* out = joints + f * kPoseChannels;
    for (int c = 0; c < 3; ++c) out[c] = root[c];
    for (int j = 1; j < kNumJoints; ++j) {
      for (int c = 0; c < 3; ++c) out[3 * j + c] = in[3 * j + c] + root[c];
    }
    for (int c = 0; c < 3; ++c) root[c] = root[c] + in[c];
  }
}

}  // namespace bailando::model
