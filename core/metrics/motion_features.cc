// The AIST++ kinetic and geometric motion features, as Bailando's evaluation computes them.
#include "core/metrics/motion_features.h"

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "core/common/constants.h"
#include "core/common/smpl_skeleton.h"
#include "core/common/status_macros.h"

namespace bailando::metrics {
namespace {

absl::Status CheckPositions(absl::Span<const float> positions, int64_t frames, int64_t min_frames,
                            const char* what) {
  if (frames < min_frames) {
    return absl::InvalidArgumentError(
        absl::StrCat(what, " need at least ", min_frames, " frames, got ", frames));
  }
  if (static_cast<int64_t>(positions.size()) != frames * kPoseChannels) {
    return absl::InvalidArgumentError(absl::StrCat(what, ": ", positions.size(), " values for ",
                                                   frames, " frames of ", kNumJoints, " x 3"));
  }
  return absl::OkStatus();
}

// ---------------------------------------------------------------------------------------------
// Kinetic features. The arithmetic follows numpy's types in kinetic.py / utils.py: frame steps
// are float32 differences summed into float64 (np.zeros is float64); the acceleration terms are
// float32 throughout (float32 arrays divided by a Python float stay float32, the float dividing
// as float32(1/60)) and summed into float64.

struct KineticOfJoint {
  double horizontal = 0, vertical = 0, energy = 0;
};

KineticOfJoint KineticFeaturesOfJoint(const float* p, int64_t frames, int joint) {
  constexpr int kWindow = 2;  // KineticFeatures.sliding_window
  const float dt32 = static_cast<float>(kKineticFrameTime);
  auto at = [&](int64_t frame, int c) { return p[frame * kPoseChannels + 3 * joint + c]; };
  KineticOfJoint sum;
  for (int64_t i = 1; i < frames; ++i) {
    // calc_average_velocity_{horizontal,vertical}: the mean step over the window, per second.
    double v[3] = {0, 0, 0};
    int count = 0;
    for (int w = -kWindow; w <= kWindow; ++w) {
      const int64_t k = i + w;
      if (k - 1 < 0 || k >= frames) continue;
      for (int c = 0; c < 3; ++c) v[c] += static_cast<double>(at(k, c) - at(k - 1, c));
      ++count;
    }
    const double per = count * kKineticFrameTime;
    const double hx = v[0] / per, hz = v[2] / per, vy = v[1] / per;
    const double horizontal = std::sqrt(hx * hx + hz * hz);  // np.linalg.norm
    const double vertical = std::sqrt(vy * vy);
    sum.horizontal += horizontal * horizontal;
    sum.vertical += vertical * vertical;
    // calc_average_acceleration, whose v1 reads `p[k] - p[k-1] / frame_time` (the division binds
    // first): (v2 - v1) / dt = ((p[k+1] - p[k]) / dt - p[k] + p[k-1] / dt) / dt.
    double a[3] = {0, 0, 0};
    int terms = 0;
    for (int w = -kWindow; w <= kWindow; ++w) {
      const int64_t k = i + w;
      if (k - 1 < 0 || k + 1 >= frames) continue;
      for (int c = 0; c < 3; ++c) {
        const float v2 = (at(k + 1, c) - at(k, c)) / dt32;
        const float v1 = at(k, c) - at(k - 1, c) / dt32;
        const float acceleration = (v2 - v1) / dt32;
        a[c] += static_cast<double>(acceleration);
      }
      ++terms;
    }
    double norm2 = 0;
    for (double& c : a) {
      c /= terms;
      norm2 += c * c;
    }
    sum.energy += std::sqrt(norm2);
  }
  const double steps = static_cast<double>(frames) - 1.0;
  return {sum.horizontal / steps, sum.vertical / steps, sum.energy / steps};
}

// ---------------------------------------------------------------------------------------------
// Geometric features (manual_new.py ManualFeatures with the predicates of utils.py), in float64.

using Eigen::Vector3d;

// The body scale of ManualFeatures.__init__: distances between joints of one fixed SMPL rest pose
// (metres; the original's literals), whatever the dancer's own proportions.
const Vector3d kRestLeftShoulder(1.99113488e-01, 2.36807942e-01, -1.80702247e-02);
const Vector3d kRestLeftElbow(4.54445392e-01, 2.21158922e-01, -4.10167128e-02);
const Vector3d kRestRightShoulder(-1.91692337e-01, 2.36928746e-01, -1.23055102e-02);
const Vector3d kRestLeftHip(5.64076714e-02, -3.23069185e-01, 1.09197125e-02);
const Vector3d kRestRightHip(-6.24834076e-02, -3.31302464e-01, 1.50412619e-02);

// The points a relation may name besides the 24 joints (manual_new.py
// transform_and_fetch_position): the origin, +y, -y, and (0, lowest joint height of the frame, 0).
enum Point : int { kZero = kNumJoints, kYUnit, kMinusYUnit, kYMin };

enum class Relation {
  kMove,    // f_move(j1, j2, j3, _): velocity of j3 relative to j1 along j2 - j1 > threshold
  kNMove,   // f_nmove(j1, j2, j3, j4): velocity of j4 relative to j1 along (j3-j1) x (j2-j1)
  kPlane,   // f_plane(j1, j2, j3, j4): j4 in front of the plane (j1, j2, j3) by > threshold
  kNPlane,  // f_nplane(j1, j2, j3, j4): (j4 - j3) along the normal j2 - j1 > threshold
  kAngle,   // f_angle(j1, j2, j3, j4): angle(j2 - j1, j4 - j3) in (low, high) degrees
  kFast,    // f_fast(j1): speed of j1 > threshold
};
enum class Scale { kHumerus, kShoulderWidth, kHipWidth };

struct GeometricRelation {
  Relation relation;
  std::array<int, 4> points;  // unused slots: -1
  double factor = 0;          // threshold = factor x scale (kAngle: unused)
  Scale scale = Scale::kHumerus;
  double low = 0, high = 0;  // kAngle only, degrees (exclusive)
};

// manual_new.py's names -> SMPL: root pelvis, belly spine1, spine spine2, chest spine3, ltoes /
// rtoes left / right foot, linshoulder / rinshoulder collars, lshoulder / rshoulder shoulders.
// f_move ignores its fourth joint (features 4 and 5 both measure the chest, not the wrists); the
// last name is kept below as the original writes it.
const std::array<GeometricRelation, kGeometricFeatureDim>& GeometricRelations() {
  using R = Relation;
  using S = Scale;
  static const std::array<GeometricRelation, kGeometricFeatureDim> relations = {{
      {R::kNMove, {kNeck, kRightHip, kLeftHip, kRightWrist}, 1.8},  // 0
      {R::kNMove, {kNeck, kLeftHip, kRightHip, kLeftWrist}, 1.8},   // 1
      {R::kNPlane, {kSpine3, kNeck, kNeck, kRightWrist}, 0.2},      // 2
      {R::kNPlane, {kSpine3, kNeck, kNeck, kLeftWrist}, 0.2},       // 3
      {R::kMove, {kSpine1, kSpine3, kSpine3, kRightWrist}, 1.8},    // 4
      {R::kMove, {kSpine1, kSpine3, kSpine3, kLeftWrist}, 1.8},     // 5
      {R::kAngle, {kRightElbow, kRightShoulder, kRightElbow, kRightWrist}, 0, S::kHumerus, 0, 110},
      {R::kAngle, {kLeftElbow, kLeftShoulder, kLeftElbow, kLeftWrist}, 0, S::kHumerus, 0, 110},
      {R::kNPlane,
       {kLeftShoulder, kRightShoulder, kLeftWrist, kRightWrist},
       2.5,  // 8
       S::kShoulderWidth},
      {R::kMove, {kLeftWrist, kRightWrist, kRightWrist, kLeftWrist}, 1.4},              // 9
      {R::kMove, {kRightWrist, kPelvis, kLeftWrist, kPelvis}, 1.4},                     // 10
      {R::kMove, {kLeftWrist, kPelvis, kRightWrist, kPelvis}, 1.4},                     // 11
      {R::kFast, {kRightWrist, -1, -1, -1}, 2.5},                                       // 12
      {R::kFast, {kLeftWrist, -1, -1, -1}, 2.5},                                        // 13
      {R::kPlane, {kPelvis, kLeftHip, kLeftFoot, kRightAnkle}, 0.38},                   // 14
      {R::kPlane, {kPelvis, kRightHip, kRightFoot, kLeftAnkle}, 0.38},                  // 15
      {R::kNPlane, {kZero, kYUnit, kYMin, kRightAnkle}, 1.2},                           // 16
      {R::kNPlane, {kZero, kYUnit, kYMin, kLeftAnkle}, 1.2},                            // 17
      {R::kNPlane, {kLeftHip, kRightHip, kLeftAnkle, kRightAnkle}, 2.1, S::kHipWidth},  // 18
      {R::kAngle, {kRightKnee, kRightHip, kRightKnee, kRightAnkle}, 0, S::kHumerus, 0, 110},
      {R::kAngle, {kLeftKnee, kLeftHip, kLeftKnee, kLeftAnkle}, 0, S::kHumerus, 0, 110},
      {R::kFast, {kRightAnkle, -1, -1, -1}, 2.5},  // 21
      {R::kFast, {kLeftAnkle, -1, -1, -1}, 2.5},   // 22
      {R::kAngle, {kNeck, kPelvis, kRightShoulder, kRightElbow}, 0, S::kHumerus, 25, 180},
      {R::kAngle, {kNeck, kPelvis, kLeftShoulder, kLeftElbow}, 0, S::kHumerus, 25, 180},
      {R::kAngle, {kNeck, kPelvis, kRightHip, kRightKnee}, 0, S::kHumerus, 50, 180},
      {R::kAngle, {kNeck, kPelvis, kLeftHip, kLeftKnee}, 0, S::kHumerus, 50, 180},
      {R::kPlane, {kRightAnkle, kNeck, kLeftAnkle, kPelvis}, 0.5},            // 27
      {R::kAngle, {kNeck, kPelvis, kZero, kYUnit}, 0, S::kHumerus, 70, 110},  // 28
      {R::kNPlane, {kZero, kMinusYUnit, kYMin, kRightWrist}, -1.2},           // 29
      {R::kNPlane, {kZero, kMinusYUnit, kYMin, kLeftWrist}, -1.2},            // 30
      {R::kFast, {kPelvis, -1, -1, -1}, 2.3},                                 // 31
  }};
  return relations;
}

class GeometricFrame {
 public:
  // The relations between frame `frame` and its predecessor.
  GeometricFrame(const float* positions, int64_t frame)
      : now_(positions + frame * kPoseChannels), prev_(now_ - kPoseChannels) {
    y_min_ = now_[1];
    for (int j = 1; j < kNumJoints; ++j) y_min_ = std::min(y_min_, now_[3 * j + 1]);
  }

  bool Holds(const GeometricRelation& r, double scale) const {
    const double threshold = r.factor * scale;
    const auto& q = r.points;
    switch (r.relation) {
      case Relation::kMove: {
        // velocity_direction_above_threshold(j1, j1_prev, j2, j2_prev, j3, j3_prev)
        const Vector3d velocity = (Now(q[2]) - Now(q[0])) - (Prev(q[2]) - Prev(q[0]));
        const Vector3d direction = Now(q[1]) - Now(q[0]);
        return velocity.dot(direction) / direction.norm() / kGeometricFrameTime > threshold;
      }
      case Relation::kNMove: {
        // velocity_direction_above_threshold_normal(j1, j1_prev, j2, j3, j4, j4_prev)
        const Vector3d velocity = (Now(q[3]) - Now(q[0])) - (Prev(q[3]) - Prev(q[0]));
        const Vector3d direction = (Now(q[2]) - Now(q[0])).cross(Now(q[1]) - Now(q[0]));
        return velocity.dot(direction) / direction.norm() / kGeometricFrameTime > threshold;
      }
      case Relation::kPlane: {
        // distance_from_plane(a, b, c, p): cross(c - a, b - a) . (p - a) / |cross|
        const Vector3d a = Now(q[0]);
        const Vector3d cross = (Now(q[2]) - a).cross(Now(q[1]) - a);
        return cross.dot(Now(q[3]) - a) / cross.norm() > threshold;
      }
      case Relation::kNPlane: {
        // distance_from_plane_normal(n1, n2, a, p): (n2 - n1) . (p - a) / |n2 - n1|
        const Vector3d normal = Now(q[1]) - Now(q[0]);
        return normal.dot(Now(q[3]) - Now(q[2])) / normal.norm() > threshold;
      }
      case Relation::kAngle: {
        // angle_within_range: arccos of the cosine, in degrees, strictly inside the range. A
        // zero vector gives NaN, which is inside no range (as in numpy).
        const Vector3d j = Now(q[1]) - Now(q[0]);
        const Vector3d k = Now(q[3]) - Now(q[2]);
        const double angle = RadToDeg(std::acos(j.dot(k) / (j.norm() * k.norm())));
        return angle > r.low && angle < r.high;
      }
      case Relation::kFast:
        // velocity_above_threshold
        return (Now(q[0]) - Prev(q[0])).norm() / kGeometricFrameTime > threshold;
    }
    return false;
  }

 private:
  Vector3d Now(int point) const {
    switch (point) {
      case kZero:
        return {0, 0, 0};
      case kYUnit:
        return {0, 1, 0};
      case kMinusYUnit:
        return {0, -1, 0};
      case kYMin:
        return {0, y_min_, 0};
      default:
        return {now_[3 * point], now_[3 * point + 1], now_[3 * point + 2]};
    }
  }
  Vector3d Prev(int joint) const {
    return {prev_[3 * joint], prev_[3 * joint + 1], prev_[3 * joint + 2]};
  }

  const float* now_;
  const float* prev_;
  float y_min_;
};

}  // namespace

std::vector<float> PrepareFeatureInput(absl::Span<const float> joints, int64_t frames) {
  const int64_t kept = std::min(frames, kFeatureFrames);
  std::vector<float> out(joints.begin(), joints.begin() + kept * kPoseChannels);
  if (kept == 0) return out;
  const float root[3] = {joints[0], joints[1], joints[2]};
  for (int64_t i = 0; i < kept * kNumJoints; ++i) {
    for (int c = 0; c < 3; ++c) out[3 * i + c] -= root[c];
  }
  return out;
}

absl::StatusOr<std::vector<float>> KineticFeatures(absl::Span<const float> positions,
                                                   int64_t frames) {
  RETURN_IF_ERROR(CheckPositions(positions, frames, kMinFeatureFrames, "kinetic features"));
  std::vector<float> out(kKineticFeatureDim);
  for (int j = 0; j < kNumJoints; ++j) {
    const KineticOfJoint f = KineticFeaturesOfJoint(positions.data(), frames, j);
    out[3 * j] = static_cast<float>(f.horizontal);
    out[3 * j + 1] = static_cast<float>(f.vertical);
    out[3 * j + 2] = static_cast<float>(f.energy);
  }
  return out;
}

absl::StatusOr<std::vector<float>> GeometricFeatures(absl::Span<const float> positions,
                                                     int64_t frames) {
  RETURN_IF_ERROR(CheckPositions(positions, frames, 2, "geometric features"));
  const double humerus = (kRestLeftShoulder - kRestLeftElbow).norm();
  const double shoulders = (kRestLeftShoulder - kRestRightShoulder).norm();
  const double hips = (kRestLeftHip - kRestRightHip).norm();
  const auto& relations = GeometricRelations();
  std::array<int64_t, kGeometricFeatureDim> counts{};
  for (int64_t f = 1; f < frames; ++f) {
    const GeometricFrame frame(positions.data(), f);
    for (int i = 0; i < kGeometricFeatureDim; ++i) {
      const GeometricRelation& r = relations[i];
      const double scale = r.scale == Scale::kHumerus         ? humerus
                           : r.scale == Scale::kShoulderWidth ? shoulders
                                                              : hips;
      if (frame.Holds(r, scale)) ++counts[i];
    }
  }
  // np.array(features, float32).mean(axis=0): a float32 sum of 0/1 (exact) over a float32 count.
  std::vector<float> out(kGeometricFeatureDim);
  for (int i = 0; i < kGeometricFeatureDim; ++i) {
    out[i] = static_cast<float>(counts[i]) / static_cast<float>(frames - 1);
  }
  return out;
}

absl::StatusOr<MotionFeatures> ExtractMotionFeatures(absl::Span<const float> joints,
                                                     int64_t frames) {
  RETURN_IF_ERROR(CheckPositions(joints, frames, kMinFeatureFrames, "motion features"));
  const std::vector<float> positions = PrepareFeatureInput(joints, frames);
  const int64_t kept = std::min(frames, kFeatureFrames);
  MotionFeatures out;
  ASSIGN_OR_RETURN(out.kinetic, KineticFeatures(positions, kept));
  ASSIGN_OR_RETURN(out.geometric, GeometricFeatures(positions, kept));
  return out;
}

}  // namespace bailando::metrics
