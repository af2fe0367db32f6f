// Canonical rest directions and bone-length estimation (see rest_skeleton.h).
#include "core/motion/rest_skeleton.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/common/smpl_skeleton.h"

namespace bailando::motion {
namespace {

Vec3d Normalized(const Vec3d& v) {
  const double n = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
  return n > 0 ? Vec3d{v[0] / n, v[1] / n, v[2] / n} : Vec3d{0, 0, 0};
}

}  // namespace

Vec3d RestDirection(int joint) {
  switch (joint) {
    case kPelvis:
      return {0, 0, 0};
    case kLeftKnee:
    case kRightKnee:
    case kLeftAnkle:
    case kRightAnkle:
      return {0, -1, 0};  // straight legs
    case kLeftElbow:
    case kLeftWrist:
    case kLeftHand:
      return {1, 0, 0};  // arms straight out to the left...
    case kRightElbow:
    case kRightWrist:
    case kRightHand:
      return {-1, 0, 0};  // ...and to the right
    default:
      return Normalized(SmplRestOffset(joint));
  }
}

double RestSkeleton::BoneLength(int joint) const {
  const Vec3d& o = offsets[joint];
  return std::sqrt(o[0] * o[0] + o[1] * o[1] + o[2] * o[2]);
}

std::array<Vec3d, kNumJoints> RestSkeleton::RestPositions() const {
  std::array<Vec3d, kNumJoints> positions{};
  for (int j = 1; j < kNumJoints; ++j) {
    const Vec3d& p = positions[kSmplParents[j]];
    positions[j] = {p[0] + offsets[j][0], p[1] + offsets[j][1], p[2] + offsets[j][2]};
  }
  return positions;
}

RestSkeleton MakeRestSkeleton(const std::array<double, kNumJoints>& lengths) {
  RestSkeleton skeleton;
  for (int j = 1; j < kNumJoints; ++j) {
    const Vec3d d = RestDirection(j);
    skeleton.offsets[j] = {d[0] * lengths[j], d[1] * lengths[j], d[2] * lengths[j]};
  }
  return skeleton;
}

absl::StatusOr<RestSkeleton> EstimateRestSkeleton(absl::Span<const float> joints, int64_t frames) {
  if (frames < 1 || joints.size() != static_cast<size_t>(frames) * kPoseChannels) {
    return absl::InvalidArgumentError(absl::StrCat("joints hold ", joints.size(),
                                                   " values, expected frames x 24 x 3 with at "
                                                   "least one frame"));
  }
  std::array<double, kNumJoints> lengths{};
  std::vector<double> samples(static_cast<size_t>(frames));
  for (int j = 1; j < kNumJoints; ++j) {
    const int parent = kSmplParents[j];
    for (int64_t f = 0; f < frames; ++f) {
      const float* a = &joints[(f * kNumJoints + j) * 3];
      const float* b = &joints[(f * kNumJoints + parent) * 3];
      double d2 = 0;
      for (int c = 0; c < 3; ++c) {
        if (!std::isfinite(a[c]) || !std::isfinite(b[c])) {
          return absl::InvalidArgumentError(
              absl::StrCat("joints: frame ", f, " has a non-finite coordinate"));
        }
        d2 += (static_cast<double>(a[c]) - b[c]) * (static_cast<double>(a[c]) - b[c]);
      }
      samples[f] = std::sqrt(d2);
    }
    // The lower median, so the result is one of the samples (no averaging).
    auto middle = samples.begin() + (frames - 1) / 2;
    std::nth_element(samples.begin(), middle, samples.end());
    lengths[j] = *middle;
    if (!(lengths[j] >= kMinBoneLength)) {
      return absl::InvalidArgumentError(
          absl::StrCat("joints: the bone ", kSmplJointNames[parent], " -> ", kSmplJointNames[j],
                       " has zero length (median ", lengths[j], " m)"));
    }
  }
  return MakeRestSkeleton(lengths);
}

}  // namespace bailando::motion
