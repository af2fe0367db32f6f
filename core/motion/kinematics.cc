// Inverse and forward kinematics on the SMPL skeleton (see kinematics.h).
#include "core/motion/kinematics.h"

#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>

#include "absl/strings/str_cat.h"
#include "core/common/smpl_skeleton.h"
#include "core/common/status_macros.h"
#include "core/motion/continuity.h"
#include "core/motion/forward_kinematics.h"

namespace bailando::motion {
namespace {

using Eigen::Matrix3d;
using Eigen::Quaterniond;
using Eigen::Vector3d;

// Limb bend (sine of the angle between the bone and its child) below which the limb plane says
// nothing about twist, and above which it alone decides; smoothstep between the two.
const double kBendIgnored = std::sin(DegToRad(5.0));
const double kBendTrusted = std::sin(DegToRad(20.0));
// How fast the limb plane regains its say after the limb was straight, per 60 fps frame: a twist
// that changed unseen while the limb was straight is caught up over at least 10 frames (1/6 s)
// instead of in the frame the limb bends again.
constexpr double kTrustPerFrame = 0.1;
// Bends up to this angle may be hyperextensions (the limb bent backwards), so the limb plane's
// normal is read with either sign, whichever keeps the twist closest to what it was; larger
// bends are read as bends forwards.
const double kMaxHyperextension = DegToRad(25.0);
// The best-fit rotation of the joints with several children (pelvis, spine3) is ill-defined
// when their children lie nearly on one line (the generated hips slide towards the middle and
// even cross): its gap (the second singular value plus the signed third, per child: how much
// worse the next-best rotation fits) falls towards zero, and the fit could swing by up to 180
// degrees between frames whose joints barely move. Under kGapTrusted the previous frame's
// rotation is added as a prior, with full weight kPriorWeight (per child) under kGapIgnored and
// a smoothstep between: well-posed frames are fitted exactly, degenerate ones lean on the previous
// frame (and the guard below bounds what is left). The rest pose's gap is 0.26 at the pelvis and
// 0.18 at spine3 (unit rest directions: bone lengths do not enter).
constexpr double kGapIgnored = 0.02;
constexpr double kGapTrusted = 0.08;
constexpr double kPriorWeight = 0.5;
// The last resort against pops (continuity.h): a local rotation turns from the previous frame
// by at most its allowance (AllowedTurnDegrees of the bones it is read from) less this margin
// (slerp towards the fitted one), so that it never pops further than the joints jump; the margin
// keeps float rounding of the output from crossing the allowance.
constexpr double kGuardMarginDegrees = 0.5;

// The rest normal of the limb plane for the joints whose twist follows their limb: hips (the
// knee bends the shin backwards, about +x) and shoulders (the elbow brings the forearm forwards,
// about -y on the left and +y on the right). Zero for every other joint.
Vector3d LimbPlaneNormal(int joint) {
  switch (joint) {
    case kLeftHip:
    case kRightHip:
      return {1, 0, 0};
    case kLeftShoulder:
      return {0, -1, 0};
    case kRightShoulder:
      return {0, 1, 0};
    default:
      return Vector3d::Zero();
  }
}

double SmoothStep(double x, double lo, double hi) {
  const double t = std::clamp((x - lo) / (hi - lo), 0.0, 1.0);
  return t * t * (3 - 2 * t);
}

// The rotation R maximising trace(R^T h^T) (Kabsch, SVD; h = sum rest_i observed_i^T plus any
// prior), and its gap: sigma_2 + sign * sigma_3, where sign corrects a reflection.
struct Fit {
  Quaterniond rotation;
  double gap = 0;
};
Fit KabschFit(const Matrix3d& h) {
  Eigen::JacobiSVD<Matrix3d> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Matrix3d u = svd.matrixU(), v = svd.matrixV();
  const double sign = (v * u.transpose()).determinant() < 0 ? -1.0 : 1.0;
  Matrix3d correction = Matrix3d::Identity();
  correction(2, 2) = sign;
  return {Quaterniond(v * correction * u.transpose()).normalized(),
          svd.singularValues()[1] + sign * svd.singularValues()[2]};
}

// The rotation that best maps the unit directions `rest` onto `observed` (Kabsch); near a
// degenerate fit (kGapTrusted), pulled towards `previous` (null on a stream's first frame).
Quaterniond BestFitRotation(const std::vector<Vector3d>& rest,
                            const std::vector<Vector3d>& observed, const Quaterniond* previous) {
  Matrix3d h = Matrix3d::Zero();
  for (size_t i = 0; i < rest.size(); ++i) h += rest[i] * observed[i].transpose();
  const Fit fit = KabschFit(h);
  const double n = static_cast<double>(rest.size());
  const double weight = 1.0 - SmoothStep(fit.gap / n, kGapIgnored, kGapTrusted);
  if (previous == nullptr || weight == 0) return fit.rotation;
  // trace(R^T P) is largest at R = P: the prior is the previous rotation's matrix, transposed as
  // h is (h = sum rest observed^T, so R = P maximises trace(R h) when h = P^T).
  h += n * kPriorWeight * weight * previous->toRotationMatrix().transpose();
  return KabschFit(h).rotation;
}

// `to` turned back towards `from` so that the two differ by at most `max_degrees`.
Quaterniond LimitTurn(const Quaterniond& from, const Quaterniond& to, double max_degrees) {
  const double degrees = RadToDeg(from.angularDistance(to));
  if (degrees <= max_degrees) return to;
  return from.slerp(max_degrees / degrees, to).normalized();
}

// The direction from `root` in which an upper bone of length l1 must point so that it and a
// lower bone of length l2 (aimed at `end` from the upper bone's tip) put the middle joint and the
// end as close as they can to `middle` and `end`: least squares over both joints, by alternating
// the two directions (each step is that direction's exact optimum; 8 steps converge to well
// under a millimetre here, and exact input is a fixed point from the first step).
Vector3d LimbAim(const Vector3d& root, const Vector3d& middle, const Vector3d& end, double l1,
                 double l2, const Vector3d& fallback) {
  Vector3d upper = fallback;
  Vector3d lower = end - middle;
  lower = lower.norm() >= kMinBoneLength ? Vector3d(lower.normalized()) : upper;
  for (int step = 0; step < 8; ++step) {
    const Vector3d sum = (middle - root) + (end - l2 * lower - root);
    if (sum.norm() < kMinBoneLength) break;
    upper = sum.normalized();
    const Vector3d to_end = end - (root + l1 * upper);
    if (to_end.norm() >= kMinBoneLength) lower = to_end.normalized();
  }
  return upper;
}

// `angle` minus the multiple of 2 pi that brings it into (-pi, pi].
double WrapAngle(double angle) { return angle - 2 * kPi * std::ceil((angle - kPi) / (2 * kPi)); }

}  // namespace

InverseKinematics::InverseKinematics(const RestSkeleton& skeleton) : skeleton_(skeleton) {}

namespace {

// One frame as observed: joint positions and the unit direction of each bone parent(j) -> j.
struct ObservedFrame {
  std::array<Vector3d, kNumJoints> p;
  std::array<Vector3d, kNumJoints> bone;  // by child joint; bone[0] unused
};

// INVALID_ARGUMENT naming frame `index` and the joint or bone for a non-finite value or a bone
// shorter than kMinBoneLength.
absl::StatusOr<ObservedFrame> ReadFrame(const float* frame, int64_t index) {
  ObservedFrame o;
  for (int j = 0; j < kNumJoints; ++j) {
    o.p[j] = Vector3d(frame[3 * j], frame[3 * j + 1], frame[3 * j + 2]);
    if (!o.p[j].allFinite()) {
      return absl::InvalidArgumentError(
          absl::StrCat("joints: frame ", index, ", joint ", kSmplJointNames[j], " is not finite"));
    }
  }
  for (int j = 1; j < kNumJoints; ++j) {
    const Vector3d d = o.p[j] - o.p[kSmplParents[j]];
    if (!(d.norm() >= kMinBoneLength)) {
      return absl::InvalidArgumentError(
          absl::StrCat("joints: frame ", index, ", the bone ", kSmplJointNames[kSmplParents[j]],
                       " -> ", kSmplJointNames[j], " has zero length (", d.norm(), " m)"));
    }
    o.bone[j] = d / d.norm();
  }
  return o;
}

// How far each bone turned since the previous frame (degrees; 0 on the stream's first frame).
std::array<double, kNumJoints> BoneTurns(
    const ObservedFrame& o, const std::array<std::array<double, 3>, kNumJoints>& before,
    bool first) {
  std::array<double, kNumJoints> turn{};
  for (int j = 1; j < kNumJoints && !first; ++j) {
    const Vector3d b(before[j][0], before[j][1], before[j][2]);
    turn[j] = RadToDeg(std::atan2(b.cross(o.bone[j]).norm(), b.dot(o.bone[j])));
  }
  return turn;
}

// The twist about `target` (the limb's upper bone) that gives the observed bend plane of a hip or
// shoulder the rest normal (knees bend about +x), from the minimal-twist `swing`. A straight limb
// shows no twist: it keeps the twist it last showed (`angle`), and the plane regains its say
// gradually (`trust`) when the limb bends again. Both are updated.
Quaterniond TwistLimb(const Quaterniond& swing, const Vector3d& rest, const Vector3d& target,
                      const Vector3d& normal_rest, const Vector3d& upper, const Vector3d& lower,
                      double& angle, double& trust) {
  // The bend normal, taken perpendicular to the bone.
  Vector3d bend = upper.cross(lower);
  bend -= bend.dot(target) * target;
  trust = std::min(SmoothStep(bend.norm(), kBendIgnored, kBendTrusted), trust + kTrustPerFrame);
  if (trust > 0) {
    const Vector3d minimal = swing * (normal_rest - normal_rest.dot(rest) * rest).normalized();
    const Vector3d normal = bend.normalized();
    // The twist that turns the minimal frame's normal onto the observed one.
    double observed = std::atan2(minimal.cross(normal).dot(target), minimal.dot(normal));
    const double bend_angle = std::atan2(upper.cross(lower).norm(), upper.dot(lower));
    if (bend_angle <= kMaxHyperextension &&
        std::fabs(WrapAngle(observed + kPi - angle)) < std::fabs(WrapAngle(observed - angle))) {
      observed = WrapAngle(observed + kPi);  // read as bent backwards
    }
    angle = WrapAngle(angle + trust * WrapAngle(observed - angle));
  }
  return (Quaterniond(Eigen::AngleAxisd(angle, target)) * swing).normalized();
}

// Writes frame f's local rotations (x, y, z, w) from its world rotations, each in the hemisphere
// of the previous frame's (the first frame: w >= 0), and remembers them in `previous`.
void WriteLocalRotations(const std::array<Quaterniond, kNumJoints>& world, bool first,
                         std::array<std::array<double, 4>, kNumJoints>& previous, float* out) {
  for (int j = 0; j < kNumJoints; ++j) {
    Quaterniond local = j == 0 ? world[0] : world[kSmplParents[j]].conjugate() * world[j];
    local.normalize();
    std::array<double, 4> q = {local.x(), local.y(), local.z(), local.w()};
    const double dot = first ? q[3]
                             : q[0] * previous[j][0] + q[1] * previous[j][1] +
                                   q[2] * previous[j][2] + q[3] * previous[j][3];
    if (dot < 0) {
      for (double& v : q) v = -v;
    }
    previous[j] = q;
    for (int k = 0; k < 4; ++k) out[j * 4 + k] = static_cast<float>(q[k]);
  }
}

// Joints are placed where the skeleton's fixed bones put them (`placed`), and each rotation aims a
// bone from its parent's placed position at the observed child: errors of the bone lengths then
// stay per bone instead of adding up along the limbs. Root first, parents before children.
std::array<Quaterniond, kNumJoints> SolveWorldRotations(
    const RestSkeleton& skeleton, const ObservedFrame& o,
    const std::array<double, kNumJoints>& bone_turn, bool first,
    InverseKinematics::FrameState& state) {
  static const std::array<std::vector<int>, kNumJoints> children = [] {
    std::array<std::vector<int>, kNumJoints> c;
    for (int j = 0; j < kNumJoints; ++j) c[j] = SmplChildren(j);
    return c;
  }();
  // The bones each joint's local rotation is read from (continuity.h).
  static const std::array<std::vector<int>, kNumJoints> read = [] {
    std::array<std::vector<int>, kNumJoints> r;
    for (int j = 0; j < kNumJoints; ++j) r[j] = BonesDecidingLocalRotation(j);
    return r;
  }();
  std::array<Quaterniond, kNumJoints> world;
  std::array<Vector3d, kNumJoints> placed;
  placed[0] = o.p[0];
  for (int j = 0; j < kNumJoints; ++j) {
    const Quaterniond base = j == 0 ? Quaterniond::Identity() : world[kSmplParents[j]];
    const std::vector<int>& kids = children[j];
    // Where each child should point from here: at its observed position, or along the observed
    // bone when the placed parent sits on the child.
    auto aim = [&](int c) -> Vector3d {
      const Vector3d d = o.p[c] - placed[j];
      return d.norm() >= kMinBoneLength ? Vector3d(d.normalized()) : o.bone[c];
    };
    if (kids.empty()) {
      world[j] = base;
    } else if (kids.size() > 1) {
      std::vector<Vector3d> rest, observed;
      for (int c : kids) {
        rest.push_back(RestDirection(c));
        observed.push_back(aim(c));
      }
      const std::array<double, 4>& w = state.world[j];
      const Quaterniond prior(w[3], w[0], w[1], w[2]);
      world[j] = BestFitRotation(rest, observed, first ? nullptr : &prior);
    } else {
      const int c = kids[0];
      const Vector3d rest = RestDirection(c);
      const Vector3d normal_rest = LimbPlaneNormal(j);
      // A limb (hip or shoulder): aim the upper bone so that the fixed-length chain of thigh and
      // shin (upper arm and forearm) lands the knee and ankle (elbow and wrist) as close as it
      // can to the observed ones; generated limbs stretch, and this spreads the difference over
      // both joints instead of leaving it all at the end.
      const Vector3d target =
          normal_rest.isZero()
              ? aim(c)
              : LimbAim(placed[j], o.p[c], o.p[children[c][0]], skeleton.BoneLength(c),
                        skeleton.BoneLength(children[c][0]), aim(c));
      // Minimal twist: turn the bone from where the parent's rotation puts it.
      const Quaterniond swing = Quaterniond::FromTwoVectors(base * rest, target) * base;
      world[j] = swing.normalized();
      if (!normal_rest.isZero()) {
        world[j] = TwistLimb(swing, rest, target, normal_rest, o.bone[c], o.bone[children[c][0]],
                             state.twist_angle[j], state.twist_trust[j]);
      }
    }
    // The guard: where the joints do not jump, the local rotation does not pop either.
    double observed_turn = 0;
    for (int c : read[j]) observed_turn = std::max(observed_turn, bone_turn[c]);
    if (!first) {
      const std::array<double, 4>& q = state.local[j];
      const Quaterniond limited =
          LimitTurn(Quaterniond(q[3], q[0], q[1], q[2]), base.conjugate() * world[j],
                    AllowedTurnDegrees(observed_turn) - kGuardMarginDegrees);
      world[j] = (base * limited).normalized();
    }
    state.world[j] = {world[j].x(), world[j].y(), world[j].z(), world[j].w()};
    for (int c : kids) placed[c] = placed[j] + world[j] * skeleton.offsets[c];
  }
  return world;
}

}  // namespace

absl::StatusOr<MotionFrames> InverseKinematics::Convert(absl::Span<const float> joints,
                                                        int64_t frames) {
  if (frames < 0 || joints.size() != static_cast<size_t>(frames) * kPoseChannels) {
    return absl::InvalidArgumentError(
        absl::StrCat("joints hold ", joints.size(), " values, expected ", frames, " x 24 x 3"));
  }
  MotionFrames out;
  out.num_frames = frames;
  out.local_rotations.resize(static_cast<size_t>(frames) * kNumJoints * 4);
  out.root_positions.resize(static_cast<size_t>(frames) * 3);
  FrameState state = state_;
  for (int64_t f = 0; f < frames; ++f) {
    const float* frame = &joints[f * kPoseChannels];
    ASSIGN_OR_RETURN(const ObservedFrame observed, ReadFrame(frame, frames_converted_ + f));
    const bool first = frames_converted_ + f == 0;
    const std::array<double, kNumJoints> bone_turn = BoneTurns(observed, state.bones, first);
    const std::array<Quaterniond, kNumJoints> world =
        SolveWorldRotations(skeleton_, observed, bone_turn, first, state);
    for (int j = 1; j < kNumJoints; ++j) {
      state.bones[j] = {observed.bone[j].x(), observed.bone[j].y(), observed.bone[j].z()};
    }
    WriteLocalRotations(world, first, state.local, &out.local_rotations[f * kNumJoints * 4]);
    for (int c = 0; c < 3; ++c) out.root_positions[f * 3 + c] = frame[c];
  }
  state_ = state;
  frames_converted_ += frames;
  return out;
}

std::vector<float> ForwardKinematics(const RestSkeleton& skeleton, const MotionFrames& motion) {
  std::vector<float> joints(static_cast<size_t>(motion.num_frames) * kPoseChannels);
  std::array<Quaterniond, kNumJoints> local;
  for (int64_t f = 0; f < motion.num_frames; ++f) {
    for (int j = 0; j < kNumJoints; ++j) {
      const float* q = &motion.local_rotations[(f * kNumJoints + j) * 4];
      local[j] = Quaterniond(q[3], q[0], q[1], q[2]).normalized();
    }
    const float* root = &motion.root_positions[f * 3];
    const std::array<Vector3d, kNumJoints> p =
        JointPositions(Vector3d(root[0], root[1], root[2]), local, skeleton.offsets);
    for (int j = 0; j < kNumJoints; ++j) {
      for (int c = 0; c < 3; ++c)
        joints[(f * kNumJoints + j) * 3 + c] = static_cast<float>(p[j][c]);
    }
  }
  return joints;
}

PositionError MeasurePositionError(absl::Span<const float> a, absl::Span<const float> b) {
  PositionError error;
  if (a.size() != b.size() || a.empty()) return error;
  std::vector<double> mm(a.size() / 3);
  double sum = 0;
  for (size_t i = 0; i < mm.size(); ++i) {
    double d2 = 0;
    for (int c = 0; c < 3; ++c) d2 += std::pow(static_cast<double>(a[3 * i + c]) - b[3 * i + c], 2);
    mm[i] = 1000.0 * std::sqrt(d2);
    sum += mm[i];
  }
  error.mean_mm = sum / static_cast<double>(mm.size());
  std::sort(mm.begin(), mm.end());
  error.p99_mm = mm[std::min(mm.size() - 1, static_cast<size_t>(0.99 * (mm.size() - 1) + 0.5))];
  error.max_mm = mm.back();
  return error;
}

double RotationAngleDegrees(const float* a, const float* b) {
  // The quaternions, as 4-vectors, are phi = 2 atan2(|a - b|, |a + b|) apart (for the sign that
  // makes them closest; accurate near zero, where acos of a float dot product is not), and the
  // rotations they stand for differ by twice that: 4 atan2(|a - b|, |a + b|).
  double sum = 0, difference = 0, dot = 0;
  for (int k = 0; k < 4; ++k) dot += static_cast<double>(a[k]) * b[k];
  const double sign = dot < 0 ? -1.0 : 1.0;
  for (int k = 0; k < 4; ++k) {
    sum += std::pow(a[k] + sign * b[k], 2);
    difference += std::pow(a[k] - sign * b[k], 2);
  }
  return RadToDeg(4.0 * std::atan2(std::sqrt(difference), std::sqrt(sum)));
}

RotationJumps MeasureRotationJumps(const MotionFrames& motion, double pop_degrees) {
  RotationJumps jumps;
  for (int64_t f = 1; f < motion.num_frames; ++f) {
    bool pop = false;
    for (int j = 0; j < kNumJoints; ++j) {
      const float* a = &motion.local_rotations[((f - 1) * kNumJoints + j) * 4];
      const float* b = &motion.local_rotations[(f * kNumJoints + j) * 4];
      const double degrees = RotationAngleDegrees(a, b);
      if (degrees > jumps.max_degrees) {
        jumps.max_degrees = degrees;
        jumps.worst_frame = f;
        jumps.worst_joint = j;
      }
      pop |= degrees > pop_degrees;
    }
    jumps.pops += pop;
  }
  return jumps;
}

}  // namespace bailando::motion
