// BVH writer (see bvh_writer.h).
#include "core/motion/bvh_writer.h"

#include <Eigen/Geometry>
#include <cmath>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/common/smpl_skeleton.h"

namespace bailando::motion {
namespace {

// End Sites: how far beyond a leaf joint its bone's tail sits, as a fraction of the leaf's own
// bone; gives importers (Blender) a visible last bone.
constexpr double kEndSiteFraction = 0.5;

// Joints in the order the HIERARCHY lists them (depth first), which is also the order of their
// channels in each MOTION line.
void DepthFirst(int joint, std::vector<int>* order) {
  order->push_back(joint);
  for (int child : SmplChildren(joint)) DepthFirst(child, order);
}

void WriteJoint(const RestSkeleton& skeleton, int joint, int depth, std::string* out) {
  const std::string indent(2 * depth, ' ');
  const Eigen::Vector3d& o = skeleton.offsets[joint];
  absl::StrAppend(out, indent, joint == 0 ? "ROOT " : "JOINT ", kSmplJointNames[joint], "\n",
                  indent, "{\n");
  absl::StrAppendFormat(out, "%s  OFFSET %.6f %.6f %.6f\n", indent, o[0], o[1], o[2]);
  absl::StrAppend(out, indent,
                  joint == 0 ? "  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation "
                               "Yrotation\n"
                             : "  CHANNELS 3 Zrotation Xrotation Yrotation\n");
  const std::vector<int> children = SmplChildren(joint);
  for (int child : children) WriteJoint(skeleton, child, depth + 1, out);
  if (children.empty()) {
    const Eigen::Vector3d d = RestDirection(joint);
    const double length = kEndSiteFraction * skeleton.BoneLength(joint);
    absl::StrAppend(out, indent, "  End Site\n", indent, "  {\n");
    absl::StrAppendFormat(out, "%s    OFFSET %.6f %.6f %.6f\n", indent, d[0] * length,
                          d[1] * length, d[2] * length);
    absl::StrAppend(out, indent, "  }\n");
  }
  absl::StrAppend(out, indent, "}\n");
}

// The angle equal to `a` modulo 2 pi that is closest to `previous`: keeps Euler curves continuous
// so that tools interpolating between frames do not spin a joint the long way round.
double Unwrap(double a, double previous) {
  return a - 2 * kPi * std::round((a - previous) / (2 * kPi));
}

}  // namespace

std::array<double, 3> QuaternionToEulerZxy(const float* xyzw) {
  const Eigen::Matrix3d r =
      Eigen::Quaterniond(xyzw[3], xyzw[0], xyzw[1], xyzw[2]).normalized().toRotationMatrix();
  // R = Rz Rx Ry has R(2,1) = sin x, R(2,0) = -cos x sin y, R(2,2) = cos x cos y,
  // R(0,1) = -sin z cos x, R(1,1) = cos z cos x.
  const double sx = std::clamp(r(2, 1), -1.0, 1.0);
  const double x = std::asin(sx);
  if (std::fabs(sx) < 1.0 - 1e-12) {
    return {std::atan2(-r(0, 1), r(1, 1)), x, std::atan2(-r(2, 0), r(2, 2))};
  }
  // Gimbal lock (x = +-90 degrees): only z +- y is defined; put it all in z.
  return {std::atan2(r(1, 0), r(0, 0)), x, 0.0};
}

std::string BvhText(const RestSkeleton& skeleton, const MotionFrames& motion, double fps) {
  std::string out = "HIERARCHY\n";
  WriteJoint(skeleton, kPelvis, 0, &out);
  std::vector<int> order;
  DepthFirst(kPelvis, &order);
  absl::StrAppendFormat(&out, "MOTION\nFrames: %d\nFrame Time: %.8f\n", motion.num_frames,
                        1.0 / fps);
  std::vector<std::array<double, 3>> previous(kNumJoints, {0, 0, 0});
  for (int64_t f = 0; f < motion.num_frames; ++f) {
    const float* root = &motion.root_positions[f * 3];
    absl::StrAppendFormat(&out, "%.6f %.6f %.6f", root[0], root[1], root[2]);
    for (int joint : order) {
      std::array<double, 3> zxy =
          QuaternionToEulerZxy(&motion.local_rotations[(f * kNumJoints + joint) * 4]);
      if (f > 0) {
        zxy[0] = Unwrap(zxy[0], previous[joint][0]);
        zxy[2] = Unwrap(zxy[2], previous[joint][2]);
      }
      previous[joint] = zxy;
      absl::StrAppendFormat(&out, " %.5f %.5f %.5f", RadToDeg(zxy[0]), RadToDeg(zxy[1]),
                            RadToDeg(zxy[2]));
    }
    out += "\n";
  }
  return out;
}

}  // namespace bailando::motion
