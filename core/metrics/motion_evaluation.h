// Evaluation of a folder of generated dances against a folder of reference dances: Bailando's
// FID_k, FID_g, Div_k, Div_g (utils/metrics_new.py), the Beat Align Score, the collapse
// measures (frozen windows, joint speed, distinct codes) and the plausibility measures (foot
// skating, PFC, ground penetration, bone stretch, rotation turns; plausibility.h). What `bailando
// evaluate-motion` runs; docs/metrics.md defines every number of its JSON.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/metrics/feature_distance.h"
#include "core/metrics/plausibility.h"

namespace bailando::metrics {

// One dance: what `bailando generate` writes, and optionally its codes and music beats.
struct MotionClip {
  std::string name;  // base name: the file name without ".npy"
  std::string path;
  int64_t frames = 0;
  std::vector<float> joints;  // (frames, 24, 3) float32 world positions, metres, y up, 60 fps
  // <base>.codes.npy beside the joints ((2, N) integers, row 0 up, row 1 down), when present.
  bool has_codes = false;
  std::vector<int64_t> up_codes, down_codes;
  // The 60 fps beat column of its music (1 on a beat frame), when the caller found the music.
  bool has_music = false;
  std::vector<float> beat60;
};

// One clip file: (T, 24, 3) or (T, 72), float32 or float64, finite, T >= 3, and its codes file
// (INVALID_ARGUMENT for a codes file that is not (2, N >= 1) of non-negative integers).
absl::StatusOr<MotionClip> ReadMotionClip(const std::string& path);

// The paths of every "<base>.npy" of a folder except "*.codes.npy", sorted by name. NOT_FOUND for
// a missing folder, INVALID_ARGUMENT for a folder without clips.
absl::StatusOr<std::vector<std::string>> ListMotionDir(const std::string& dir);

// ListMotionDir + ReadMotionClip of each (all joints in memory: for small folders and tests).
absl::StatusOr<std::vector<MotionClip>> ReadMotionDir(const std::string& dir);

struct ClipReport {
  std::string name;
  int64_t frames = 0;
  int64_t windows = 0, frozen_windows = 0;
  double mean_joint_speed = 0;  // m/s
  std::optional<int64_t> distinct_up, distinct_down;
  bool has_music = false;
  std::optional<double> bas;  // when the clip has music with a beat in it
  Plausibility plausibility;
};

// What the evaluation keeps of one clip: its report, its features, its speed sum. A folder is
// measured clip by clip, so that only one clip's joints are in memory at a time.
struct ClipMeasures {
  std::string path;
  ClipReport report;
  std::vector<float> kinetic, geometric;  // (72,), (32,)
  double speed_sum = 0;                   // m/s summed over the clip's frame steps
  int64_t speed_steps = 0;
};
// `options`: the floor and skeleton of the plausibility measures (plausibility.h).
absl::StatusOr<ClipMeasures> MeasureClip(const MotionClip& clip,
                                         const PlausibilityOptions& options = {});

// The plausibility measures of a set (docs/metrics.md, "Plausibility").
struct PlausibilitySummary {
  // Lodge's set figure: (mean over clips of the left ratio + mean of the right) / 2, each mean
  // over the clips where that foot touches the floor; nullopt when no clip has a contact.
  std::optional<double> foot_skating_ratio, foot_skating_left, foot_skating_right;
  std::optional<double> pfc;         // EDGE's: the mean over clips of the clip's loss x 10000
  double ground_penetration_mm = 0;  // the deepest over the clips
  std::string ground_penetration_clip;
  int64_t penetration_frames = 0;  // frames with a joint deeper than kPenetrationToleranceMm
  int64_t frames = 0;              // frames of the set
  double bone_length_cv = 0;       // the mean over clips of the clip's mean over bones
  double bone_length_cv_max = 0;   // the worst bone of any clip
  std::optional<double> max_rotation_turn_deg;  // the largest over the clips the IK accepted
  std::string max_rotation_turn_clip;
  int64_t rotation_pops = 0;           // frames with a turn over kRotationPopDegrees, summed
  int64_t rotation_refused_clips = 0;  // clips the inverse kinematics refused
};

struct SetReport {
  int64_t clips = 0;
  double div_k = 0, div_g = 0;  // on features normalised by the reference set
  int64_t windows = 0, frozen_windows = 0;
  double frozen_fraction = 0;   // frozen_windows / windows, pooled over the set's windows
  double mean_joint_speed = 0;  // m/s, pooled over every frame step of the set
  int64_t codes_clips = 0;      // clips with a codes file
  double distinct_up = 0, distinct_down = 0;  // means over those clips
  int64_t music_clips = 0;                    // clips with music
  int64_t bas_clips = 0;                      // of which have a music beat (BAS defined)
  std::optional<double> bas;                  // mean over those clips
  PlausibilitySummary plausibility;
  std::vector<ClipReport> per_clip;
};

struct MotionEvaluation {
  SetReport generated, reference;
  FidResult fid_k, fid_g;
  // Reference feature columns with zero spread (they make the normalisation divide by 1e-10).
  int64_t reference_constant_k = 0, reference_constant_g = 0;
};

// Everything above for two sets of measured clips (>= 2 each). BAS: a generated set with music
// needs music for every clip (INVALID_ARGUMENT naming the first clip without); the reference
// set's BAS is reported only when every reference clip has music.
absl::StatusOr<MotionEvaluation> EvaluateMeasured(const std::vector<ClipMeasures>& generated,
                                                  const std::vector<ClipMeasures>& reference);
// MeasureClip of every clip, then EvaluateMeasured.
absl::StatusOr<MotionEvaluation> EvaluateMotion(const std::vector<MotionClip>& generated,
                                                const std::vector<MotionClip>& reference);

// The metrics.json document (docs/metrics.md): fid_k, fid_g, div_k, div_g, div_k_reference, ...
std::string MotionEvaluationJson(const MotionEvaluation& evaluation);

}  // namespace bailando::metrics
