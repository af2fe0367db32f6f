// Reconstruction error and the Beat Align Score table.
#include "core/train/evaluator.h"

#include <cmath>
#include <random>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/common/status_macros.h"
#include "core/generation/dance_model.h"
#include "core/metrics/beat_align_score.h"
#include "core/metrics/motion_beats.h"
#include "core/train/clip_codes.h"
#include "core/train/training_model.h"
#include "core/train/window_sampler.h"
#include "nlohmann/json.hpp"

namespace bailando::train {
namespace {

// Accumulates the BAS row of one kind of dance over clips.
class RowBuilder {
 public:
  explicit RowBuilder(std::string name) { row_.name = std::move(name); }
  void Add(const float* joints, int64_t frames, const std::vector<float>& beat60) {
    metrics::BeatAlignResult r = metrics::DanceBeatAlignScore(joints, frames, beat60);
    if (r.defined) {
      bas_ += r.score;
      ++row_.clips;
    }
    motion_beats_ += r.motion_beats;
    seconds_ += static_cast<double>(frames) / 60.0;
    std::vector<double> speed = metrics::MeanJointSpeed(joints, frames);
    for (double s : speed) speed_sum_ += s;
    speed_frames_ += static_cast<int64_t>(speed.size());
  }
  BasRow Finish() {
    row_.bas = row_.clips > 0 ? bas_ / static_cast<double>(row_.clips) : NAN;
    row_.motion_beats_per_second = seconds_ > 0 ? static_cast<double>(motion_beats_) / seconds_ : 0;
    row_.mean_speed =
        speed_frames_ > 0 ? speed_sum_ / static_cast<double>(speed_frames_) * 60.0 : 0;
    return row_;
  }

 private:
  BasRow row_;
  double bas_ = 0, seconds_ = 0, speed_sum_ = 0;
  int64_t motion_beats_ = 0, speed_frames_ = 0;
};

}  // namespace

std::string EvaluationReport::ToText() const {
  std::string out =
      absl::StrFormat("held-out clips: %d (%.1f s of music, %d music beats at 60 fps)\n", clips,
                      seconds_of_music, music_beats);
  absl::StrAppend(
      &out,
      absl::StrFormat(
          "VQ-VAE reconstruction: %.2f mm (root-relative joints), root velocity %.3f mm/frame, "
          "world positions %.1f mm\n",
          recon_mm, root_velocity_mm, world_mm));
  absl::StrAppend(&out, absl::StrFormat("%-26s %8s %7s %15s %12s\n", "Beat Align Score", "BAS",
                                        "clips", "motion beats/s", "speed m/s"));
  for (const BasRow& r : rows) {
    absl::StrAppend(&out, absl::StrFormat("%-26s %8.4f %7d %15.2f %12.3f\n", r.name, r.bas, r.clips,
                                          r.motion_beats_per_second, r.mean_speed));
  }
  return out;
}

std::string EvaluationReport::ToJson() const {
  nlohmann::json j = {{"clips", clips},
                      {"seconds_of_music", seconds_of_music},
                      {"music_beats", music_beats},
                      {"reconstruction_mm", recon_mm},
                      {"root_velocity_mm_per_frame", root_velocity_mm},
                      {"world_mm", world_mm}};
  j["beat_align_score"] = nlohmann::json::array();
  for (const BasRow& r : rows) {
    j["beat_align_score"].push_back({{"name", r.name},
                                     {"bas", r.bas},
                                     {"clips", r.clips},
                                     {"motion_beats_per_second", r.motion_beats_per_second},
                                     {"mean_speed_m_per_s", r.mean_speed}});
  }
  return j.dump(2);
}

absl::StatusOr<EvaluationReport> Evaluate(const std::vector<DanceClip>& clips,
                                          const EvaluationOptions& options) {
  if (clips.empty()) return absl::InvalidArgumentError("evaluate: no clips");
  if (options.start != "data" && options.start != "config") {
    return absl::InvalidArgumentError("evaluate: start must be \"data\" or \"config\"");
  }
  for (const DanceClip& clip : clips) {
    if (clip.beat60.empty())
      return absl::InvalidArgumentError(absl::StrCat(clip.name, ": no 60 fps beat column"));
  }
  ASSIGN_OR_RETURN(model::BailandoModel memory, LoadTrainingModel(options.vqvae_model));
  EvaluationReport report;
  report.clips = static_cast<int64_t>(clips.size());

  // Reconstruction, and the ground truth / reconstruction / random rows.
  RowBuilder truth("ground truth"), recon("VQ-VAE reconstruction"), random("random codes");
  double rel_sum = 0, root_sum = 0, world_sum = 0;
  int64_t rel_count = 0, root_count = 0, world_count = 0;
  std::mt19937_64 rng(MixSeed(options.seed, 0x52414E44));
  std::vector<ClipCodes> data_codes;
  for (const DanceClip& clip : clips) {
    const int64_t t = clip.num_frames;
    report.seconds_of_music += static_cast<double>(t) / 60.0;
    for (int64_t f = 0; f + 1 < t; ++f) report.music_beats += clip.beat60[f] != 0.0f;
    ClipCodes codes = EncodeClip(*memory.vqvae, clip);
    const int64_t n = static_cast<int64_t>(codes.up.size());
    torch::Tensor out =
        DecodeCodes(*memory.vqvae, torch::tensor(codes.up, torch::kLong).view({1, n}),
                    torch::tensor(codes.down, torch::kLong).view({1, n}))
            .contiguous();  // (1, 8N, 72) model space
    const std::vector<float> truth_pose = WorldToModelSpace(clip.joints, t);
    const float* o = out.data_ptr<float>();
    for (int64_t f = 0; f < t; ++f) {
      for (int j = 0; j < kNumJoints; ++j) {
        double d2 = 0;
        for (int c = 0; c < 3; ++c) {
          const double d =
              static_cast<double>(o[f * 72 + 3 * j + c]) - truth_pose[f * 72 + 3 * j + c];
          d2 += d * d;
        }
        if (j == 0) {
          root_sum += std::sqrt(d2);
          ++root_count;
        } else {
          rel_sum += std::sqrt(d2);
          ++rel_count;
        }
      }
    }
    const float root0[3] = {clip.joints[0], clip.joints[1], clip.joints[2]};
    std::vector<float> world =
        ModelSpaceToWorldJoints(absl::Span<const float>(o, static_cast<size_t>(t * 72)), t, root0);
    for (int64_t i = 0; i < t * kNumJoints; ++i) {
      double d2 = 0;
      for (int c = 0; c < 3; ++c) {
        const double d = static_cast<double>(world[3 * i + c]) - clip.joints[3 * i + c];
        d2 += d * d;
      }
      world_sum += std::sqrt(d2);
      ++world_count;
    }
    truth.Add(clip.joints.data(), t, clip.beat60);
    recon.Add(world.data(), t, clip.beat60);
    // Uniform random codes of both halves, decoded the same way.
    std::vector<int64_t> ru(n), rd(n);
    for (int64_t i = 0; i < n; ++i) {
      ru[i] = static_cast<int64_t>(rng() % static_cast<uint64_t>(memory.config.up_half.l_bins));
      rd[i] = static_cast<int64_t>(rng() % static_cast<uint64_t>(memory.config.down_half.l_bins));
    }
    torch::Tensor rp = DecodeCodes(*memory.vqvae, torch::tensor(ru, torch::kLong).view({1, n}),
                                   torch::tensor(rd, torch::kLong).view({1, n}))
                           .contiguous();
    const float zero[3] = {0, 0, 0};
    std::vector<float> rworld = ModelSpaceToWorldJoints(
        absl::Span<const float>(rp.data_ptr<float>(), static_cast<size_t>(t * 72)), t, zero);
    random.Add(rworld.data(), t, clip.beat60);
    data_codes.push_back(std::move(codes));
  }
  report.recon_mm = rel_sum / static_cast<double>(rel_count) * 1000.0;
  report.root_velocity_mm = root_sum / static_cast<double>(root_count) * 1000.0;
  report.world_mm = world_sum / static_cast<double>(world_count) * 1000.0;
  report.rows = {truth.Finish(), recon.Finish(), random.Finish()};

  // Generated dances through the serving facade.
  auto generated_row = [&](const std::string& name,
                           const std::string& dir) -> absl::StatusOr<BasRow> {
    ASSIGN_OR_RETURN(std::shared_ptr<DanceModel> dance_model, DanceModel::Load(dir));
    RowBuilder row(name);
    for (size_t i = 0; i < clips.size(); ++i) {
      const DanceClip& clip = clips[i];
      SessionOptions session;
      if (options.start == "data") {
        session.start_up = data_codes[i].up[0];
        session.start_down = data_codes[i].down[0];
      }
      ASSIGN_OR_RETURN(DanceCodes codes,
                       dance_model->Generate(clip.music, clip.num_music_frames, session));
      ASSIGN_OR_RETURN(std::vector<float> joints, dance_model->DecodeJoints(codes));
      row.Add(joints.data(), static_cast<int64_t>(joints.size() / kPoseChannels), clip.beat60);
    }
    return row.Finish();
  };
  if (!options.gpt_model.empty()) {
    ASSIGN_OR_RETURN(BasRow row, generated_row("GPT (before actor-critic)", options.gpt_model));
    report.rows.push_back(row);
  }
  if (!options.ac_model.empty()) {
    ASSIGN_OR_RETURN(BasRow row, generated_row("GPT + actor-critic", options.ac_model));
    report.rows.push_back(row);
  }
  return report;
}

}  // namespace bailando::train
