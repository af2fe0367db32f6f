// Canonical rest directions and bone-length estimation (see rest_skeleton.h).
#include "core/motion/rest_skeleton.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/common/smpl_skeleton.h"

namespace bailando::motion {
namespace {

Eigen::Vector3d Normalized(const std::array<double, 3>& a) {
  const Eigen::Vector3d v(a[0], a[1], a[2]);
  const double n = v.norm();
  return n > 0 ? Eigen::Vector3d(v / n) : Eigen::Vector3d::Zero();
}

}  // namespace

std::array<Eigen::Vector3d, kNumJoints> ZeroJointVectors() {
  std::array<Eigen::Vector3d, kNumJoints> zero;
  zero.fill(Eigen::Vector3d::Zero());
  return zero;
}

Eigen::Vector3d RestDirection(int joint) {
  switch (joint) {
    case kPelvis:
      return Eigen::Vector3d::Zero();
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

std::array<Eigen::Vector3d, kNumJoints> RestSkeleton::RestPositions() const {
  std::array<Eigen::Vector3d, kNumJoints> positions = ZeroJointVectors();
  for (int j = 1; j < kNumJoints; ++j) positions[j] = positions[kSmplParents[j]] + offsets[j];
  return positions;
}

RestSkeleton MakeRestSkeleton(const std::array<double, kNumJoints>& lengths) {
  RestSkeleton skeleton;
  for (int j = 1; j < kNumJoints; ++j) skeleton.offsets[j] = RestDirection(j) * lengths[j];
  return skeleton;
}

const RestSkeleton& SmplRestSkeleton() {
  static const RestSkeleton skeleton = [] {
    RestSkeleton s;
    for (int j = 1; j < kNumJoints; ++j) {
      const std::array<double, 3> o = SmplRestOffset(j);
      s.offsets[j] = Eigen::Vector3d(o[0], o[1], o[2]);
    }
    return s;
  }();
  return skeleton;
}

double BoneLength(const float* frame, int child) {
  const float* a = &frame[child * 3];
  const float* b = &frame[kSmplParents[child] * 3];
  double d2 = 0;
  for (int c = 0; c < 3; ++c) {
    const double d = static_cast<double>(a[c]) - b[c];
    d2 += d * d;
  }
  return std::sqrt(d2);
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
      samples[f] = BoneLength(&joints[f * kPoseChannels], j);
      if (!std::isfinite(samples[f])) {  // float coordinates cannot overflow the squares
        return absl::InvalidArgumentError(
            absl::StrCat("joints: frame ", f, " has a non-finite coordinate"));
      }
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
