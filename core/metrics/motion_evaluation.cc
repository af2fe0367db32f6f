// Folder reading and the whole evaluation of generated vs reference dances.
#include "core/metrics/motion_evaluation.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <system_error>

#include "absl/status/status.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "core/common/constants.h"
#include "core/common/npy.h"
#include "core/common/smpl_skeleton.h"
#include "core/common/status_macros.h"
#include "core/metrics/beat_align_score.h"
#include "core/metrics/collapse_metrics.h"
#include "core/metrics/motion_features.h"
#include "core/metrics/plausibility.h"
#include "nlohmann/json.hpp"

namespace bailando::metrics {
namespace {

constexpr char kCodesSuffix[] = ".codes.npy";

absl::Status ReadCodes(const std::string& path, MotionClip* clip) {
  ASSIGN_OR_RETURN(const NpyArray array, ReadNpy(path));
  if (array.dtype == NpyDtype::kFloat32 || array.dtype == NpyDtype::kFloat64 ||
      array.dtype == NpyDtype::kBool) {
    return absl::InvalidArgumentError(
        absl::StrCat(path, ": dtype ", NpyDtypeName(array.dtype), ", expected integer codes"));
  }
  // One layout (docs/motion.md, "Files"): (N, 2), one row per code, columns up and down. A
  // (2, N) array with N != 2 is the old `bailando generate` layout: say so rather than misread it.
  const bool columns = array.shape.size() == 2 && array.shape[1] == 2 && array.shape[0] >= 1;
  if (!columns) {
    const bool old_rows = array.shape.size() == 2 && array.shape[0] == 2;
    return absl::InvalidArgumentError(absl::StrCat(
        path, ": shape ", array.ShapeString(),
        old_rows ? " is (2, N), rows up and down; codes.npy is (N, 2), one row per code, columns "
                   "up and down (docs/motion.md, \"Files\")"
                 : ", expected (N, 2) codes: one row per code, columns up and down"));
  }
  ASSIGN_OR_RETURN(const std::vector<int64_t> codes, array.ToInt64());
  if (*std::min_element(codes.begin(), codes.end()) < 0) {
    return absl::InvalidArgumentError(absl::StrCat(path, ": negative code"));
  }
  clip->has_codes = true;
  clip->up_codes.clear();
  clip->down_codes.clear();
  for (size_t i = 0; i + 1 < codes.size(); i += 2) {
    clip->up_codes.push_back(codes[i]);
    clip->down_codes.push_back(codes[i + 1]);
  }
  return absl::OkStatus();
}

double Mean(double sum, int64_t count) {
  return count > 0 ? sum / static_cast<double>(count) : 0.0;
}

// A mean that is undefined over nothing.
struct OptionalMean {
  double sum = 0;
  int64_t count = 0;
  void Add(const std::optional<double>& v) {
    if (!v.has_value()) return;
    sum += *v;
    ++count;
  }
  std::optional<double> Get() const {
    if (count == 0) return std::nullopt;
    return sum / static_cast<double>(count);
  }
};

PlausibilitySummary SummarisePlausibility(const std::vector<ClipMeasures>& clips) {
  PlausibilitySummary out;
  OptionalMean left, right, pfc;
  double bone_cv = 0;
  for (const ClipMeasures& m : clips) {
    const Plausibility& p = m.report.plausibility;
    left.Add(p.skating.left);
    right.Add(p.skating.right);
    pfc.Add(p.pfc);
    if (p.penetration.max_mm > out.ground_penetration_mm) {  // the clip stays "" when none sinks
      out.ground_penetration_mm = p.penetration.max_mm;
      out.ground_penetration_clip = m.report.name;
    }
    out.penetration_frames += p.penetration.frames_beyond;
    out.frames += m.report.frames;
    bone_cv += p.bones.mean_cv;
    out.bone_length_cv_max = std::max(out.bone_length_cv_max, p.bones.max_cv);
    if (!p.turn.has_value()) {
      ++out.rotation_refused_clips;
      continue;
    }
    out.rotation_pops += p.turn->pops;
    if (!out.max_rotation_turn_deg.has_value() ||
        p.turn->max_degrees > *out.max_rotation_turn_deg) {
      out.max_rotation_turn_deg = p.turn->max_degrees;
      out.max_rotation_turn_clip = m.report.name;
    }
  }
  out.foot_skating_left = left.Get();
  out.foot_skating_right = right.Get();
  if (out.foot_skating_left.has_value() && out.foot_skating_right.has_value()) {
    out.foot_skating_ratio = (*out.foot_skating_left + *out.foot_skating_right) / 2;
  } else {
    out.foot_skating_ratio =
        out.foot_skating_left.has_value() ? out.foot_skating_left : out.foot_skating_right;
  }
  out.pfc = pfc.Get();
  out.bone_length_cv = Mean(bone_cv, static_cast<int64_t>(clips.size()));
  return out;
}

// The set's report and features from its clips' measures.
struct SetFeatures {
  SetReport report;
  std::vector<std::vector<float>> kinetic, geometric;
};

SetFeatures CollectSet(const std::vector<ClipMeasures>& clips) {
  SetFeatures out;
  SetReport& r = out.report;
  r.clips = static_cast<int64_t>(clips.size());
  double speed = 0, up = 0, down = 0, bas = 0;
  int64_t steps = 0;
  for (const ClipMeasures& m : clips) {
    const ClipReport& c = m.report;
    out.kinetic.push_back(m.kinetic);
    out.geometric.push_back(m.geometric);
    r.windows += c.windows;
    r.frozen_windows += c.frozen_windows;
    speed += m.speed_sum;
    steps += m.speed_steps;
    if (c.distinct_up.has_value()) {
      up += static_cast<double>(*c.distinct_up);
      down += static_cast<double>(*c.distinct_down);
      ++r.codes_clips;
    }
    if (c.has_music) ++r.music_clips;
    if (c.bas.has_value()) {
      bas += *c.bas;
      ++r.bas_clips;
    }
    r.per_clip.push_back(c);
  }
  r.frozen_fraction =
      r.windows > 0 ? static_cast<double>(r.frozen_windows) / static_cast<double>(r.windows) : 0;
  r.mean_joint_speed = Mean(speed, steps);
  r.distinct_up = Mean(up, r.codes_clips);
  r.distinct_down = Mean(down, r.codes_clips);
  if (r.bas_clips > 0) r.bas = bas / static_cast<double>(r.bas_clips);
  r.plausibility = SummarisePlausibility(clips);
  return out;
}

// FID and both diversities of one feature kind; `kind` names it in messages ("kinetic", ...).
absl::Status CompareFeatures(const std::vector<std::vector<float>>& generated,
                             const std::vector<std::vector<float>>& reference, const char* kind,
                             FidResult* fid, double* div_generated, double* div_reference,
                             int64_t* constant_columns) {
  auto in = [kind](const absl::Status& s) {
    return absl::Status(s.code(), absl::StrCat(kind, " features: ", s.message()));
  };
  absl::StatusOr<FeatureMatrix> g = StackFeatures(generated), r = StackFeatures(reference);
  if (!g.ok()) return in(g.status());
  if (!r.ok()) return in(r.status());
  *constant_columns = ConstantColumns(*r);
  absl::StatusOr<NormalizedFeatures> n = NormalizeByReference(*g, *r);
  if (!n.ok()) return in(n.status());
  absl::StatusOr<FidResult> f = Fid(n->generated, n->reference);
  if (!f.ok()) return in(f.status());
  *fid = *f;
  absl::StatusOr<double> dg = AverageDistance(n->generated), dr = AverageDistance(n->reference);
  if (!dg.ok()) return in(dg.status());
  if (!dr.ok()) return in(dr.status());
  *div_generated = *dg;
  *div_reference = *dr;
  return absl::OkStatus();
}

nlohmann::json OptionalNumber(const std::optional<double>& v) {
  return v.has_value() ? nlohmann::json(*v) : nlohmann::json(nullptr);
}

// A set's plausibility keys, each name + suffix ("" for the generated set, "_reference").
void AddPlausibility(const PlausibilitySummary& p, const std::string& suffix, nlohmann::json* j) {
  auto key = [&suffix](const char* name) { return std::string(name) + suffix; };
  (*j)[key("foot_skating_ratio")] = OptionalNumber(p.foot_skating_ratio);
  (*j)[key("foot_skating_ratio_left")] = OptionalNumber(p.foot_skating_left);
  (*j)[key("foot_skating_ratio_right")] = OptionalNumber(p.foot_skating_right);
  (*j)[key("pfc")] = OptionalNumber(p.pfc);
  (*j)[key("ground_penetration_mm")] = p.ground_penetration_mm;
  (*j)[key("ground_penetration_clip")] = p.ground_penetration_clip;
  (*j)[key("ground_penetration_frames")] = p.penetration_frames;
  (*j)[key("bone_length_cv")] = p.bone_length_cv;
  (*j)[key("bone_length_cv_max")] = p.bone_length_cv_max;
  (*j)[key("max_rotation_turn_deg")] = OptionalNumber(p.max_rotation_turn_deg);
  (*j)[key("max_rotation_turn_clip")] = p.max_rotation_turn_clip;
  (*j)[key("rotation_pops")] = p.rotation_pops;
  (*j)[key("rotation_refused_clips")] = p.rotation_refused_clips;
}

// One clip's plausibility keys (docs/metrics.md, "metrics.json").
void AddClipPlausibility(const Plausibility& p, nlohmann::json* j) {
  (*j)["floor_height"] = p.floor_height;
  if (p.floor_window_seconds > 0) (*j)["floor_window_s"] = p.floor_window_seconds;
  (*j)["foot_skating_ratio"] = OptionalNumber(p.skating.ratio);
  (*j)["foot_skating_ratio_left"] = OptionalNumber(p.skating.left);
  (*j)["foot_skating_ratio_right"] = OptionalNumber(p.skating.right);
  (*j)["foot_contact_frames_left"] = p.skating.left_contacts;
  (*j)["foot_contact_frames_right"] = p.skating.right_contacts;
  (*j)["pfc"] = OptionalNumber(p.pfc);
  (*j)["ground_penetration_mm"] = p.penetration.max_mm;
  if (p.penetration.max_mm > 0) {
    (*j)["ground_penetration_joint"] = kSmplJointNames[p.penetration.joint];
    (*j)["ground_penetration_frame"] = p.penetration.frame;
  }
  (*j)["ground_penetration_frames"] = p.penetration.frames_beyond;
  (*j)["bone_length_cv"] = p.bones.mean_cv;
  (*j)["bone_length_cv_max"] = p.bones.max_cv;
  (*j)["bone_length_cv_max_bone"] = kSmplJointNames[p.bones.max_bone];
  if (p.turn.has_value()) {
    (*j)["max_rotation_turn_deg"] = p.turn->max_degrees;
    (*j)["max_rotation_turn_joint"] = kSmplJointNames[p.turn->joint];
    (*j)["max_rotation_turn_frame"] = p.turn->frame;
    (*j)["rotation_pops"] = p.turn->pops;
  } else {
    (*j)["max_rotation_turn_deg"] = nullptr;
    (*j)["rotation_error"] = p.turn_error;
  }
}

}  // namespace

absl::StatusOr<MotionClip> ReadMotionClip(const std::string& path) {
  MotionClip clip;
  clip.path = path;
  const std::string file = std::filesystem::path(path).filename().string();
  clip.name = absl::EndsWith(file, ".npy") ? file.substr(0, file.size() - 4) : file;
  ASSIGN_OR_RETURN(FloatRows rows, ReadFloatRows(path, {kNumJoints, 3}, kMinFeatureFrames));
  clip.frames = rows.rows;
  clip.joints = std::move(rows.values);
  const std::string codes =
      (std::filesystem::path(path).parent_path() / (clip.name + kCodesSuffix)).string();
  std::error_code error;
  if (std::filesystem::exists(codes, error)) RETURN_IF_ERROR(ReadCodes(codes, &clip));
  return clip;
}

absl::StatusOr<std::vector<std::string>> ListMotionDir(const std::string& dir) {
  std::error_code error;
  const std::filesystem::file_status status = std::filesystem::status(dir, error);
  if (!std::filesystem::exists(status)) {
    return absl::NotFoundError(absl::StrCat(dir, ": no such folder"));
  }
  if (!std::filesystem::is_directory(status)) {
    return absl::InvalidArgumentError(absl::StrCat(dir, ": not a folder"));
  }
  std::vector<std::string> paths;
  for (const auto& entry : std::filesystem::directory_iterator(dir, error)) {
    const std::string file = entry.path().filename().string();
    if (!absl::EndsWith(file, ".npy") || absl::EndsWith(file, kCodesSuffix)) continue;
    if (entry.is_directory(error)) continue;
    paths.push_back(entry.path().string());
  }
  if (error) {
    return absl::InvalidArgumentError(absl::StrCat(dir, ": cannot list: ", error.message()));
  }
  if (paths.empty()) {
    return absl::InvalidArgumentError(
        absl::StrCat(dir, ": no .npy joint files ((T, 24, 3) float32, 60 fps)"));
  }
  std::sort(paths.begin(), paths.end());
  return paths;
}

absl::StatusOr<std::vector<MotionClip>> ReadMotionDir(const std::string& dir) {
  ASSIGN_OR_RETURN(const std::vector<std::string> paths, ListMotionDir(dir));
  std::vector<MotionClip> clips;
  for (const std::string& path : paths) {
    ASSIGN_OR_RETURN(MotionClip clip, ReadMotionClip(path));
    clips.push_back(std::move(clip));
  }
  return clips;
}

absl::StatusOr<ClipMeasures> MeasureClip(const MotionClip& clip,
                                         const PlausibilityOptions& options) {
  absl::StatusOr<MotionFeatures> features = ExtractMotionFeatures(clip.joints, clip.frames);
  if (!features.ok()) {
    return absl::Status(features.status().code(),
                        absl::StrCat(clip.path, ": ", features.status().message()));
  }
  ClipMeasures m;
  m.path = clip.path;
  m.kinetic = std::move(features->kinetic);
  m.geometric = std::move(features->geometric);
  ClipReport& c = m.report;
  c.name = clip.name;
  c.frames = clip.frames;
  const FrozenWindows frozen = CountFrozenWindows(clip.joints, clip.frames);
  c.windows = frozen.windows;
  c.frozen_windows = frozen.frozen;
  const SpeedSum s = JointSpeedSum(clip.joints, clip.frames);
  m.speed_sum = s.sum;
  m.speed_steps = s.steps;
  c.mean_joint_speed = Mean(s.sum, s.steps);
  if (clip.has_codes) {
    c.distinct_up = DistinctCodes(clip.up_codes);
    c.distinct_down = DistinctCodes(clip.down_codes);
  }
  c.has_music = clip.has_music;
  if (clip.has_music) {
    const BeatAlignResult b = DanceBeatAlignScore(clip.joints.data(), clip.frames, clip.beat60);
    if (b.defined) c.bas = b.score;
  }
  c.plausibility = MeasurePlausibility(clip.joints, clip.frames, options);
  return m;
}

absl::StatusOr<MotionEvaluation> EvaluateMeasured(const std::vector<ClipMeasures>& generated,
                                                  const std::vector<ClipMeasures>& reference) {
  if (generated.size() < 2 || reference.size() < 2) {
    return absl::InvalidArgumentError(absl::StrCat(
        "FID and diversity need at least 2 clips in each set (the covariance divides by clips - "
        "1); got ",
        generated.size(), " generated and ", reference.size(), " reference"));
  }
  const bool with_music = std::any_of(generated.begin(), generated.end(),
                                      [](const ClipMeasures& c) { return c.report.has_music; });
  for (const ClipMeasures& clip : generated) {
    if (with_music && !clip.report.has_music) {
      return absl::InvalidArgumentError(
          absl::StrCat(clip.path, ": no music for this generated clip"));
    }
  }
  SetFeatures g = CollectSet(generated), r = CollectSet(reference);
  MotionEvaluation out;
  RETURN_IF_ERROR(CompareFeatures(g.kinetic, r.kinetic, "kinetic", &out.fid_k, &g.report.div_k,
                                  &r.report.div_k, &out.reference_constant_k));
  RETURN_IF_ERROR(CompareFeatures(g.geometric, r.geometric, "geometric", &out.fid_g,
                                  &g.report.div_g, &r.report.div_g, &out.reference_constant_g));
  // The reference BAS only when all its clips have music (a partial mean would mislead).
  if (r.report.music_clips < r.report.clips) r.report.bas.reset();
  out.generated = std::move(g.report);
  out.reference = std::move(r.report);
  return out;
}

absl::StatusOr<MotionEvaluation> EvaluateMotion(const std::vector<MotionClip>& generated,
                                                const std::vector<MotionClip>& reference) {
  std::vector<ClipMeasures> g, r;
  for (const MotionClip& clip : generated) {
    ASSIGN_OR_RETURN(ClipMeasures m, MeasureClip(clip));
    g.push_back(std::move(m));
  }
  for (const MotionClip& clip : reference) {
    ASSIGN_OR_RETURN(ClipMeasures m, MeasureClip(clip));
    r.push_back(std::move(m));
  }
  return EvaluateMeasured(g, r);
}

std::string MotionEvaluationJson(const MotionEvaluation& e) {
  const SetReport& g = e.generated;
  const SetReport& r = e.reference;
  nlohmann::json j;
  j["fid_k"] = e.fid_k.fid;
  j["fid_g"] = e.fid_g.fid;
  j["div_k"] = g.div_k;
  j["div_g"] = g.div_g;
  j["div_k_reference"] = r.div_k;
  j["div_g_reference"] = r.div_g;
  j["frozen_fraction"] = g.frozen_fraction;
  j["frozen_fraction_reference"] = r.frozen_fraction;
  j["mean_joint_speed"] = g.mean_joint_speed;
  j["mean_joint_speed_reference"] = r.mean_joint_speed;
  j["generated_clips"] = g.clips;
  j["reference_clips"] = r.clips;
  j["frozen_windows"] = g.frozen_windows;
  j["windows"] = g.windows;
  j["frozen_windows_reference"] = r.frozen_windows;
  j["windows_reference"] = r.windows;
  if (g.music_clips > 0) {
    j["bas"] = OptionalNumber(g.bas);
    j["bas_clips"] = g.bas_clips;
  }
  if (r.music_clips == r.clips) {
    j["bas_reference"] = OptionalNumber(r.bas);
    j["bas_clips_reference"] = r.bas_clips;
  }
  j["codes_clips"] = g.codes_clips;
  if (g.codes_clips > 0) {
    j["distinct_codes_up"] = g.distinct_up;
    j["distinct_codes_down"] = g.distinct_down;
  }
  if (r.codes_clips > 0) {
    j["codes_clips_reference"] = r.codes_clips;
    j["distinct_codes_up_reference"] = r.distinct_up;
    j["distinct_codes_down_reference"] = r.distinct_down;
  }
  j["fid_k_eps_fallback"] = e.fid_k.eps_fallback;
  j["fid_g_eps_fallback"] = e.fid_g.eps_fallback;
  j["reference_constant_columns_k"] = e.reference_constant_k;
  j["reference_constant_columns_g"] = e.reference_constant_g;
  AddPlausibility(g.plausibility, "", &j);
  AddPlausibility(r.plausibility, "_reference", &j);
  j["settings"] = {{"fps", kDanceFps},
                   {"feature_frames", kFeatureFrames},
                   {"frozen_window_frames", kFrozenWindowFrames},
                   {"frozen_speed_mps", kFrozenSpeed},
                   {"plausibility_frame_step", kReferenceFrameStep},
                   {"lodge_ankle_contact_m", kLodgeAnkleContactHeight},
                   {"lodge_toe_contact_m", kLodgeToeContactHeight},
                   {"lodge_slide_step_m", kLodgeSlideStep},
                   {"penetration_tolerance_mm", kPenetrationToleranceMm},
                   {"rotation_pop_deg", kRotationPopDegrees}};
  nlohmann::json clips = nlohmann::json::array();
  for (const ClipReport& c : g.per_clip) {
    nlohmann::json cj = {{"name", c.name},
                         {"frames", c.frames},
                         {"windows", c.windows},
                         {"frozen_windows", c.frozen_windows},
                         {"mean_joint_speed", c.mean_joint_speed}};
    if (c.distinct_up.has_value()) {
      cj["distinct_codes_up"] = *c.distinct_up;
      cj["distinct_codes_down"] = *c.distinct_down;
    }
    if (g.music_clips > 0) cj["bas"] = OptionalNumber(c.bas);
    AddClipPlausibility(c.plausibility, &cj);
    clips.push_back(std::move(cj));
  }
  j["clips"] = std::move(clips);
  return j.dump(2) + "\n";
}

}  // namespace bailando::metrics
