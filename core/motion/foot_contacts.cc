// Foot contact detection (see foot_contacts.h).
#include "core/motion/foot_contacts.h"

#include <algorithm>
#include <cmath>

#include "absl/strings/str_cat.h"
#include "core/common/constants.h"

namespace bailando::motion {

FootContactDetector::FootContactDetector(const RestSkeleton& skeleton, double fps) : fps_(fps) {
  const std::array<Eigen::Vector3d, kNumJoints> rest = skeleton.RestPositions();
  double lowest = 0;
  for (const Eigen::Vector3d& p : rest) lowest = std::min(lowest, p[1]);
  for (int c = 0; c < kNumFootContacts; ++c) {
    rest_height_[c] = rest[kFootContactJoints[c]][1] - lowest;
  }
}

absl::StatusOr<std::vector<uint8_t>> FootContactDetector::Detect(absl::Span<const float> joints,
                                                                 int64_t frames) {
  if (frames < 0 || static_cast<int64_t>(joints.size()) != frames * kNumJoints * 3) {
    return absl::InvalidArgumentError(
        absl::StrCat("foot contacts: ", joints.size(), " joint values for ", frames, " frames"));
  }
  std::vector<uint8_t> contacts(frames * kNumFootContacts);
  for (int64_t f = 0; f < frames; ++f, ++frame_) {
    std::array<Eigen::Vector3d, kNumFootContacts> points;
    double lowest = 0;
    for (int c = 0; c < kNumFootContacts; ++c) {
      const float* p = &joints[(f * kNumJoints + kFootContactJoints[c]) * 3];
      points[c] = {p[0], p[1], p[2]};
      const double base = p[1] - rest_height_[c];
      lowest = c == 0 ? base : std::min(lowest, base);
    }
    // Sliding-window minimum: drop values this one undercuts, then those out of the window.
    while (!ground_.empty() && ground_.back().second >= lowest) ground_.pop_back();
    ground_.emplace_back(frame_, lowest);
    while (ground_.front().first <= frame_ - kGroundWindowFrames) ground_.pop_front();
    const double ground = ground_.front().second;
    for (int c = 0; c < kNumFootContacts; ++c) {
      const double height = points[c][1] - rest_height_[c] - ground;
      double speed = 0;  // the first frame of a stream has no previous one: taken as still
      if (previous_) {
        const Eigen::Vector3d& q = (*previous_)[c];
        speed = std::hypot(points[c][0] - q[0], points[c][1] - q[1], points[c][2] - q[2]) * fps_;
      }
      if (in_contact_[c]) {
        in_contact_[c] = height <= kContactHeightOff && speed <= kContactSpeedOff;
      } else {
        in_contact_[c] = height < kContactHeightOn && speed < kContactSpeedOn;
      }
      contacts[f * kNumFootContacts + c] = in_contact_[c] ? 1 : 0;
    }
    previous_ = points;
  }
  return contacts;
}

}  // namespace bailando::motion
