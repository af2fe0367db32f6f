// Plausibility measures of one dance (plausibility.h, docs/metrics.md "Plausibility").
#include "core/metrics/plausibility.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <deque>
#include <utility>
#include <vector>

#include "core/common/constants.h"
#include "core/common/smpl_skeleton.h"
#include "core/motion/kinematics.h"
#include "core/motion/rest_skeleton.h"

namespace bailando::metrics {
namespace {

// EDGE's frame time: its motion is 30 fps.
constexpr double kReferenceFrameSeconds = kReferenceFrameStep / kDanceFps;

// Coordinate `axis` (0 x, 1 y, 2 z) of joint `joint` in 60 fps frame `frame`.
float At(absl::Span<const float> joints, int64_t frame, int joint, int axis) {
  return joints[(frame * kNumJoints + joint) * 3 + axis];
}

// 30 fps frames in a 60 fps clip of `frames` frames: 0, 2, 4, ...
int64_t ReferenceFrames(int64_t frames) {
  return (frames + kReferenceFrameStep - 1) / kReferenceFrameStep;
}

// One foot's ankle and toe, and Lodge's contact / slide test on it at 30 fps frame s.
struct Foot {
  int ankle, toe;
};
constexpr Foot kLeftFootJoints = {kLeftAnkle, kLeftFoot};
constexpr Foot kRightFootJoints = {kRightAnkle, kRightFoot};

// Lodge computes in float32 (torch tensors of the float32 joints; the Python thresholds become
// float32 in the comparisons): so does this, so that the counts agree at the thresholds.
bool InContact(absl::Span<const float> joints, int64_t s, const Foot& foot, float floor) {
  const int64_t f = s * kReferenceFrameStep;
  return At(joints, f, foot.ankle, 1) - floor <= static_cast<float>(kLodgeAnkleContactHeight) &&
         At(joints, f, foot.toe, 1) - floor <= static_cast<float>(kLodgeToeContactHeight);
}

// Whether the ankle or the toe moves more than kLodgeSlideStep from 30 fps frame s to s + 1 by
// Lodge's measure |mean(dx, dz)| (the mean of the two components, not the horizontal distance).
bool Slides(absl::Span<const float> joints, int64_t s, const Foot& foot) {
  const int64_t f = s * kReferenceFrameStep, next = f + kReferenceFrameStep;
  for (const int joint : {foot.ankle, foot.toe}) {
    const float dx = At(joints, next, joint, 0) - At(joints, f, joint, 0);
    const float dz = At(joints, next, joint, 2) - At(joints, f, joint, 2);
    if (std::abs((dx + dz) / 2.0f) > static_cast<float>(kLodgeSlideStep)) return true;
  }
  return false;
}

std::optional<double> Ratio(int64_t part, int64_t whole) {
  if (whole == 0) return std::nullopt;
  return static_cast<double>(part) / static_cast<double>(whole);
}

// The horizontal (x, z) distance joint `joint` moves from 60 fps frame a to frame b, metres.
double HorizontalStep(absl::Span<const float> joints, int64_t a, int64_t b, int joint) {
  const double dx = static_cast<double>(At(joints, b, joint, 0)) - At(joints, a, joint, 0);
  const double dz = static_cast<double>(At(joints, b, joint, 2)) - At(joints, a, joint, 2);
  return std::sqrt(dx * dx + dz * dz);
}

}  // namespace

double LodgeFloorHeight(absl::Span<const float> joints) {
  // float32, as Lodge's torch code.
  const float left = At(joints, 0, kLeftFoot, 1), right = At(joints, 0, kRightFoot, 1);
  if (std::abs(left - right) < static_cast<float>(kLodgeToeTieHeight)) {
    return (left + right) / 2.0f;
  }
  return std::min(left, right);
}

FootSkating FootSkatingRatio(absl::Span<const float> joints, int64_t frames,
                             absl::Span<const float> floor_per_frame) {
  const int64_t n = ReferenceFrames(frames);
  FootSkating out;
  for (int64_t s = 0; s < n; ++s) {
    const float floor = floor_per_frame[s * kReferenceFrameStep];
    // Lodge's velocity of the last frame is 0: it never slides.
    const bool has_next = s + 1 < n;
    if (InContact(joints, s, kLeftFootJoints, floor)) {
      ++out.left_contacts;
      out.left_slides += has_next && Slides(joints, s, kLeftFootJoints);
    }
    if (InContact(joints, s, kRightFootJoints, floor)) {
      ++out.right_contacts;
      out.right_slides += has_next && Slides(joints, s, kRightFootJoints);
    }
  }
  out.left = Ratio(out.left_slides, out.left_contacts);
  out.right = Ratio(out.right_slides, out.right_contacts);
  if (out.left.has_value() && out.right.has_value()) {
    out.ratio = (*out.left + *out.right) / 2;
  } else if (out.left.has_value()) {
    out.ratio = out.left;
  } else {
    out.ratio = out.right;
  }
  return out;
}

std::vector<float> TrackingFloor(absl::Span<const float> joints, int64_t frames,
                                 int64_t half_window) {
  std::vector<float> lowest(frames), floor(frames);
  for (int64_t f = 0; f < frames; ++f) {
    lowest[f] = std::min(At(joints, f, kLeftFoot, 1), At(joints, f, kRightFoot, 1));
  }
  // Sliding minimum over [f - half_window, f + half_window]: a deque of frames whose lowest toes
  // increase from front to back (each frame enters and leaves once).
  std::deque<int64_t> window;
  int64_t next = 0;  // the next frame to enter
  for (int64_t f = 0; f < frames; ++f) {
    for (; next < frames && next <= f + half_window; ++next) {
      while (!window.empty() && lowest[window.back()] >= lowest[next]) window.pop_back();
      window.push_back(next);
    }
    while (window.front() < f - half_window) window.pop_front();
    floor[f] = lowest[window.front()];
  }
  return floor;
}

std::optional<double> PhysicalFootContactLoss(absl::Span<const float> joints, int64_t frames) {
  const int64_t n = ReferenceFrames(frames);  // EDGE's S
  if (n < 3) return std::nullopt;
  const int64_t step = kReferenceFrameStep;
  const double dt = kReferenceFrameSeconds;
  // The root's acceleration at 30 fps frame s + 1, s = 0..S-3: second difference / dt^2, its
  // upward component kept, its downward one clamped to 0 (gravity can pull the body down; only
  // pushing it up needs the feet), m/s^2.
  std::vector<double> accel(n - 2);
  for (int64_t s = 0; s + 2 < n; ++s) {
    std::array<double, 3> a{};
    for (int c = 0; c < 3; ++c) {
      const double p0 = At(joints, s * step, kPelvis, c);
      const double p1 = At(joints, (s + 1) * step, kPelvis, c);
      const double p2 = At(joints, (s + 2) * step, kPelvis, c);
      a[c] = ((p2 - p1) / dt - (p1 - p0) / dt) / dt;
    }
    a[1] = std::max(a[1], 0.0);
    accel[s] = std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
  }
  const double scale = *std::max_element(accel.begin(), accel.end());
  if (scale == 0) return 0.0;
  double sum = 0;
  for (int64_t s = 0; s + 2 < n; ++s) {
    // The feet's horizontal steps from frame s + 1 to s + 2 (metres per 30 fps frame, as EDGE's
    // foot_v, which is not divided by DT); each foot moves as little as its slower joint.
    const int64_t a = (s + 1) * step, b = (s + 2) * step;
    const double left =
        std::min(HorizontalStep(joints, a, b, kLeftAnkle), HorizontalStep(joints, a, b, kLeftFoot));
    const double right = std::min(HorizontalStep(joints, a, b, kRightAnkle),
                                  HorizontalStep(joints, a, b, kRightFoot));
    sum += left * right * (accel[s] / scale);
  }
  return sum / static_cast<double>(n - 2);
}

GroundPenetration MeasureGroundPenetration(absl::Span<const float> joints, int64_t frames,
                                           double floor_height) {
  GroundPenetration out;
  for (int64_t f = 0; f < frames; ++f) {
    double deepest = 0;
    for (int j = 0; j < kNumJoints; ++j) {
      const double depth_mm = (floor_height - At(joints, f, j, 1)) * 1000.0;
      deepest = std::max(deepest, depth_mm);
      if (depth_mm > out.max_mm) {
        out.max_mm = depth_mm;
        out.frame = f;
        out.joint = j;
      }
    }
    out.frames_beyond += deepest > kPenetrationToleranceMm;
  }
  return out;
}

BoneLengthVariation MeasureBoneLengthVariation(absl::Span<const float> joints, int64_t frames) {
  BoneLengthVariation out;
  const std::vector<std::pair<int, int>> bones = SmplBones();
  out.max_bone = bones.front().second;  // what a rigid clip names
  std::vector<double> lengths(frames);
  for (const auto& [parent, child] : bones) {
    double sum = 0;
    for (int64_t f = 0; f < frames; ++f) {
      lengths[f] = motion::BoneLength(&joints[f * kPoseChannels], child);
      sum += lengths[f];
    }
    const double n = static_cast<double>(frames);
    const double mean = sum / n;
    double squares = 0;  // two passes: a near-rigid bone's variance is far below mean^2
    for (const double length : lengths) squares += (length - mean) * (length - mean);
    const double variance = squares / n;  // population (ddof 0)
    const double cv = mean > 0 ? std::sqrt(variance) / mean : 0.0;
    out.mean_cv += cv / static_cast<double>(bones.size());
    if (cv > out.max_cv) {
      out.max_cv = cv;
      out.max_bone = child;
    }
  }
  return out;
}

absl::StatusOr<RotationTurn> MeasureRotationTurn(absl::Span<const float> joints, int64_t frames,
                                                 const motion::RestSkeleton* skeleton) {
  motion::RestSkeleton own;
  if (skeleton == nullptr) {
    absl::StatusOr<motion::RestSkeleton> estimated = motion::EstimateRestSkeleton(joints, frames);
    if (!estimated.ok()) return estimated.status();
    own = *estimated;
    skeleton = &own;
  }
  motion::InverseKinematics ik(*skeleton);
  absl::StatusOr<motion::MotionFrames> rotations = ik.Convert(joints, frames);
  if (!rotations.ok()) return rotations.status();
  const motion::RotationJumps jumps = motion::MeasureRotationJumps(*rotations, kRotationPopDegrees);
  RotationTurn out;
  out.max_degrees = jumps.max_degrees;
  out.joint = jumps.worst_joint;
  out.frame = jumps.worst_frame;
  out.pops = jumps.pops;
  return out;
}

Plausibility MeasurePlausibility(absl::Span<const float> joints, int64_t frames,
                                 const PlausibilityOptions& options) {
  Plausibility out;
  if (frames < 1) {  // nothing to measure (the clip readers require 3 frames)
    out.turn_error = "no frames";
    return out;
  }
  out.floor_height = options.floor_height.value_or(LodgeFloorHeight(joints));
  out.floor_window_seconds = options.floor_window_seconds;
  const std::vector<float> floor =
      out.floor_window_seconds > 0
          ? TrackingFloor(joints, frames, std::llround(out.floor_window_seconds * kDanceFps / 2))
          : std::vector<float>(frames, static_cast<float>(out.floor_height));
  out.skating = FootSkatingRatio(joints, frames, floor);
  const std::optional<double> loss = PhysicalFootContactLoss(joints, frames);
  if (loss.has_value()) out.pfc = *loss * kPfcScale;
  out.penetration = MeasureGroundPenetration(joints, frames, out.floor_height);
  out.bones = MeasureBoneLengthVariation(joints, frames);
  absl::StatusOr<RotationTurn> turn = MeasureRotationTurn(
      joints, frames, options.skeleton.has_value() ? &*options.skeleton : nullptr);
  if (turn.ok()) {
    out.turn = *turn;
  } else {
    out.turn_error = std::string(turn.status().message());
  }
  return out;
}

}  // namespace bailando::metrics
