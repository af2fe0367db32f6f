// Physical plausibility of one dance: foot skating (Lodge's calc_foot_skating_ratio), EDGE's
// Physical Foot Contact score, ground penetration, bone-length variation and the largest turn of
// a local joint rotation between frames. Definitions, units and how they compare with the
// reference code: docs/metrics.md ("Plausibility").
//
// Input everywhere: joints (frames, 24, 3) float32 world positions in metres, SMPL joint order,
// +y up (x and z horizontal), 60 fps: the project's convention (docs/motion.md); frames >= 1.
//
// Conversions to the reference code's conventions, made here explicitly:
//   - Lodge (metric/foot_skating.py) and EDGE (eval/eval_pfc.py) both work on 30 fps motion
//     (FineDance; EDGE's AIST++ resampled to 30 fps, DT = 1/30) and their thresholds and scores
//     are per 30 fps frame. Both metrics therefore read every second frame (0, 2, 4, ...):
//     kReferenceFrameStep.
//   - Lodge is y up, as this project. EDGE is z up (up_dir = 2); only "up" and "horizontal"
//     matter to it, so here up = y and horizontal = (x, z).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/types/span.h"
#include "core/motion/rest_skeleton.h"

namespace bailando::metrics {

// 60 fps -> the reference code's 30 fps: every second frame.
inline constexpr int64_t kReferenceFrameStep = 2;

// Lodge's thresholds (metres, at 30 fps). A foot is in contact in a frame when its ankle is at
// most 0.08 m and its toe (SMPL "foot") at most 0.05 m above the floor; it slides when the
// ankle's or the toe's |mean(dx, dz)| to the next frame exceeds 0.01 m (0.3 m/s at 30 fps).
inline constexpr double kLodgeAnkleContactHeight = 0.08;
inline constexpr double kLodgeToeContactHeight = 0.05;
inline constexpr double kLodgeSlideStep = 0.01;
// Lodge's floor (set_on_ground_139): the first frame's toes; their mean when within 0.02 m of
// each other, else the lower one.
inline constexpr double kLodgeToeTieHeight = 0.02;

// EDGE reports the mean loss times this.
inline constexpr double kPfcScale = 10000.0;

// A joint deeper than this under the floor counts as a penetrating frame (millimetres).
inline constexpr double kPenetrationToleranceMm = 5.0;

// A local rotation turning more than this between consecutive 60 fps frames is a pop (degrees;
// the same bound as motion::MeasureRotationJumps's default).
inline constexpr double kRotationPopDegrees = 30.0;

// The floor height (y, metres) Lodge's code puts under a clip: from frame 0's toes (above).
double LodgeFloorHeight(absl::Span<const float> joints);

// Lodge's calc_foot_skating_ratio per foot, on frames 0, 2, 4, ... with the floor of each 60 fps
// frame in `floor` ((frames,), y in metres: Lodge's is one height, LodgeFloorHeight, for every
// frame): the share of contact frames in which the foot slides. nullopt for a foot that is never
// in contact (Lodge divides 0 by 0).
struct FootSkating {
  int64_t left_contacts = 0, right_contacts = 0;  // 30 fps frames in contact
  int64_t left_slides = 0, right_slides = 0;      // of which slide
  std::optional<double> left, right;              // slides / contacts
  // The clip's ratio: the mean of the defined sides (nullopt when neither is).
  std::optional<double> ratio;
};
FootSkating FootSkatingRatio(absl::Span<const float> joints, int64_t frames,
                             absl::Span<const float> floor);

// A floor that follows the dancer (not Lodge's): at each 60 fps frame, the lowest toe (SMPL 10,
// 11) over the frames at most `half_window` frames before or after it ((frames,), metres). For
// dances whose root drifts vertically (the demo model rises by about 1 cm/s), on which a fixed
// floor finds contacts only in the first seconds.
std::vector<float> TrackingFloor(absl::Span<const float> joints, int64_t frames,
                                 int64_t half_window);

// EDGE's Physical Foot Contact loss of one clip (calc_physical_score's foot_loss, before the
// x 10000), on frames 0, 2, 4, ...: the mean over 30 fps frames s = 0..S-3 of
//   min(|dh left ankle|, |dh left toe|) * min(|dh right ankle|, |dh right toe|) * a[s] / max a
// with dh the horizontal displacement (metres per 30 fps frame) from frame s+1 to s+2 and a[s]
// the norm of the root's acceleration at s+1 with its downward part clamped to 0. nullopt with
// fewer than 3 frames at 30 fps; 0 when the root never accelerates (EDGE divides 0 by 0).
std::optional<double> PhysicalFootContactLoss(absl::Span<const float> joints, int64_t frames);

// The deepest any joint goes under the floor at `floor_height`, over all frames (60 fps).
struct GroundPenetration {
  double max_mm = 0;          // 0 when no joint is ever under the floor
  int64_t frame = 0;          // where (meaningful when max_mm > 0)
  int joint = 0;              // SMPL index
  int64_t frames_beyond = 0;  // frames with a joint deeper than kPenetrationToleranceMm
};
GroundPenetration MeasureGroundPenetration(absl::Span<const float> joints, int64_t frames,
                                           double floor_height);

// How much the 23 bones stretch: for each bone (parent -> child), the coefficient of variation of
// its length over all frames, population std / mean (unitless; 0 for a rigid skeleton).
struct BoneLengthVariation {
  double mean_cv = 0;  // over the 23 bones
  double max_cv = 0;
  int max_bone = 0;  // the worst bone, named by its child joint (SMPL index)
};
BoneLengthVariation MeasureBoneLengthVariation(absl::Span<const float> joints, int64_t frames);

// The largest turn of any joint's local rotation between consecutive frames (degrees), with the
// rotations from the project's inverse kinematics (core/motion/kinematics.h) on `skeleton` (a
// model's: what the service streams and `bailando export --model` writes), or when it is null on
// the clip's own median-length skeleton (motion::EstimateRestSkeleton), as `bailando export`
// without --model.
struct RotationTurn {
  double max_degrees = 0;
  int joint = 0;      // SMPL index
  int64_t frame = 0;  // the frame where the largest turn ends (it starts at frame - 1)
  int64_t pops = 0;   // frames in which some joint turns more than kRotationPopDegrees
};
// INVALID_ARGUMENT when the inverse kinematics refuses the clip (a bone shorter than 0.1 mm).
absl::StatusOr<RotationTurn> MeasureRotationTurn(absl::Span<const float> joints, int64_t frames,
                                                 const motion::RestSkeleton* skeleton = nullptr);

// What the measures may be told instead of what they assume.
struct PlausibilityOptions {
  // The floor (y, metres, in the joints' frame) for the skating and the penetration; nullopt:
  // Lodge's floor under frame 0's toes (LodgeFloorHeight), clip by clip.
  std::optional<double> floor_height;
  // > 0: the skating's floor is TrackingFloor over a window of this many seconds (centred;
  // the penetration keeps the fixed floor above).
  double floor_window_seconds = 0;
  // The skeleton for the rotation turn; nullopt: the clip's own (MeasureRotationTurn).
  std::optional<motion::RestSkeleton> skeleton;
};
struct Plausibility {
  double floor_height = 0;          // the fixed floor used, metres
  double floor_window_seconds = 0;  // > 0: the skating used a tracking floor
  FootSkating skating;
  std::optional<double> pfc;  // the clip's loss x kPfcScale
  GroundPenetration penetration;
  BoneLengthVariation bones;
  std::optional<RotationTurn> turn;  // nullopt when the inverse kinematics refused the clip
  std::string turn_error;            // then why
};
// Everything above for one clip.
Plausibility MeasurePlausibility(absl::Span<const float> joints, int64_t frames,
                                 const PlausibilityOptions& options = {});

}  // namespace bailando::metrics
