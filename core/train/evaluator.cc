// The evaluation table: reconstruction error, then Bailando's metrics and the collapse measures
// of every row against the ground truth.
#include "core/train/evaluator.h"

#include <cmath>
#include <filesystem>
#include <random>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/common/npy.h"
#include "core/common/status_macros.h"
#include "core/generation/dance_model.h"
#include "core/metrics/motion_beats.h"
#include "core/metrics/motion_evaluation.h"
#include "core/train/clip_codes.h"
#include "core/train/training_model.h"
#include "core/train/window_sampler.h"
#include "nlohmann/json.hpp"

namespace bailando::train {
namespace {

namespace fs = std::filesystem;

constexpr uint64_t kRandomCodesTag = 0x52414E44;  // "RAND"

// One run of a row: a dance (world joints, (T, 24, 3)) per clip, and its codes when it has any.
struct RunDances {
  std::vector<std::vector<float>> joints;
  std::vector<ClipCodes> codes;  // empty for the ground truth
};

// The figures of a row over its runs.
class RowAccumulator {
 public:
  explicit RowAccumulator(MetricRow row) : row_(std::move(row)) {}

  void AddRun(const metrics::MotionEvaluation& e, double motion_beats_per_second) {
    fid_k_.push_back(e.fid_k.fid);
    fid_g_.push_back(e.fid_g.fid);
    div_k_.push_back(e.generated.div_k);
    div_g_.push_back(e.generated.div_g);
    bas_.push_back(e.generated.bas.value_or(NAN));
    speed_.push_back(e.generated.mean_joint_speed);
    frozen_.push_back(e.generated.frozen_fraction);
    beats_.push_back(motion_beats_per_second);
    distinct_up_.push_back(e.generated.codes_clips > 0 ? e.generated.distinct_up : NAN);
    distinct_down_.push_back(e.generated.codes_clips > 0 ? e.generated.distinct_down : NAN);
  }

  MetricRow Finish() const {
    MetricRow row = row_;
    row.fid_k = SpreadOf(fid_k_);
    row.fid_g = SpreadOf(fid_g_);
    row.div_k = SpreadOf(div_k_);
    row.div_g = SpreadOf(div_g_);
    row.bas = SpreadOf(bas_);
    row.speed = SpreadOf(speed_);
    row.frozen_fraction = SpreadOf(frozen_);
    row.motion_beats_per_second = SpreadOf(beats_);
    row.distinct_up = SpreadOf(distinct_up_);
    row.distinct_down = SpreadOf(distinct_down_);
    return row;
  }

 private:
  static Spread SpreadOf(const std::vector<double>& values) {
    Spread s;
    s.runs = static_cast<int>(values.size());
    if (values.empty()) return s;
    double sum = 0;
    for (double v : values) sum += v;
    s.mean = sum / static_cast<double>(values.size());
    if (values.size() > 1) {
      double ss = 0;
      for (double v : values) ss += (v - s.mean) * (v - s.mean);
      s.sd = std::sqrt(ss / static_cast<double>(values.size() - 1));
    }
    return s;
  }

  MetricRow row_;
  std::vector<double> fid_k_, fid_g_, div_k_, div_g_, bas_, speed_, frozen_, beats_, distinct_up_,
      distinct_down_;
};

// A folder name for a row: lower case letters, digits and '-'.
std::string Slug(const std::string& name) {
  std::string out;
  for (char c : name) {
    if (std::isalnum(static_cast<unsigned char>(c))) {
      out += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    } else if (!out.empty() && out.back() != '-') {
      out += '-';
    }
  }
  while (!out.empty() && out.back() == '-') out.pop_back();
  return out.empty() ? "row" : out;
}

absl::Status DumpRun(const std::string& dir, const std::vector<DanceClip>& clips,
                     const RunDances& run) {
  std::error_code error;
  fs::create_directories(dir, error);
  if (error)
    return absl::UnavailableError(absl::StrCat("cannot create ", dir, ": ", error.message()));
  for (size_t i = 0; i < clips.size(); ++i) {
    const int64_t frames = static_cast<int64_t>(run.joints[i].size()) / kPoseChannels;
    RETURN_IF_ERROR(WriteNpy(absl::StrCat(dir, "/", clips[i].name, ".npy"),
                             MakeNpy(run.joints[i], {frames, kNumJoints, 3})));
    if (!run.codes.empty()) {
      std::vector<int64_t> both = run.codes[i].up;
      both.insert(both.end(), run.codes[i].down.begin(), run.codes[i].down.end());
      RETURN_IF_ERROR(WriteNpy(absl::StrCat(dir, "/", clips[i].name, ".codes.npy"),
                               MakeNpy(both, {2, static_cast<int64_t>(run.codes[i].up.size())})));
    }
  }
  return absl::OkStatus();
}

absl::Status DumpMusic(const std::string& dir, const std::vector<DanceClip>& clips) {
  std::error_code error;
  fs::create_directories(dir, error);
  if (error)
    return absl::UnavailableError(absl::StrCat("cannot create ", dir, ": ", error.message()));
  for (const DanceClip& clip : clips) {
    if (clip.audio_path.empty()) continue;
    const fs::path link =
        fs::path(dir) / (clip.name + fs::path(clip.audio_path).extension().string());
    fs::remove(link, error);
    fs::create_symlink(fs::absolute(clip.audio_path), link, error);
    if (error) {
      return absl::UnavailableError(
          absl::StrCat("cannot link ", link.string(), ": ", error.message()));
    }
  }
  return absl::OkStatus();
}

// "mean" or "mean +-sd" with `decimals` decimals; "-" when undefined.
std::string Cell(const Spread& s, int decimals) {
  if (std::isnan(s.mean)) return "-";
  std::string out = absl::StrFormat("%.*f", decimals, s.mean);
  if (s.runs > 1) absl::StrAppend(&out, absl::StrFormat(" +-%.*f", decimals, s.sd));
  return out;
}

nlohmann::json SpreadJson(const Spread& s) {
  nlohmann::json j;
  j["mean"] = std::isnan(s.mean) ? nlohmann::json(nullptr) : nlohmann::json(s.mean);
  j["sd"] = s.sd;
  j["runs"] = s.runs;
  return j;
}

}  // namespace

std::string EvaluationReport::ToText() const {
  std::string out = absl::StrFormat("%s: %d clips (%.1f s of music, %d music beats at 60 fps)\n",
                                    split_name, clips, seconds_of_music, music_beats);
  absl::StrAppend(
      &out,
      absl::StrFormat(
          "VQ-VAE reconstruction: %.2f mm (root-relative joints), root velocity %.3f mm/frame, "
          "world positions %.1f mm\n",
          recon_mm, root_velocity_mm, world_mm));
  absl::StrAppend(&out, absl::StrFormat("seeded rows: mean +- sd over %d seeds\n", seeds));
  absl::StrAppend(&out, absl::StrFormat("%-34s %16s %16s %14s %14s %14s %14s %14s %12s %11s\n", "",
                                        "FID_k", "FID_g", "Div_k", "Div_g", "BAS", "speed m/s",
                                        "frozen", "beats/s", "codes u/d"));
  for (const MetricRow& r : rows) {
    // A generator that did not run fp32 (the reference's arithmetic) says so after its name.
    const std::string name =
        r.model_dir.empty() || r.precision == model::Precision::kFp32
            ? r.name
            : absl::StrCat(r.name, " [", model::PrecisionName(r.precision), "]");
    std::string codes =
        std::isnan(r.distinct_up.mean)
            ? "-"
            : absl::StrFormat("%.0f/%.0f", r.distinct_up.mean, r.distinct_down.mean);
    absl::StrAppend(&out, absl::StrFormat("%-34s %16s %16s %14s %14s %14s %14s %14s %12s %11s\n",
                                          name, Cell(r.fid_k, 2), Cell(r.fid_g, 2),
                                          Cell(r.div_k, 2), Cell(r.div_g, 2), Cell(r.bas, 4),
                                          Cell(r.speed, 3), Cell(r.frozen_fraction, 3),
                                          Cell(r.motion_beats_per_second, 2), codes));
  }
  return out;
}

std::string EvaluationReport::ToJson() const {
  nlohmann::json j = {{"split", split_name},
                      {"clips", clips},
                      {"seconds_of_music", seconds_of_music},
                      {"music_beats", music_beats},
                      {"reconstruction_mm", recon_mm},
                      {"root_velocity_mm_per_frame", root_velocity_mm},
                      {"world_mm", world_mm},
                      {"seeds", seeds}};
  j["rows"] = nlohmann::json::array();
  for (const MetricRow& r : rows) {
    nlohmann::json row = {{"name", r.name},
                          {"seeded", r.seeded},
                          {"fid_k", SpreadJson(r.fid_k)},
                          {"fid_g", SpreadJson(r.fid_g)},
                          {"div_k", SpreadJson(r.div_k)},
                          {"div_g", SpreadJson(r.div_g)},
                          {"bas", SpreadJson(r.bas)},
                          {"mean_joint_speed", SpreadJson(r.speed)},
                          {"frozen_fraction", SpreadJson(r.frozen_fraction)},
                          {"motion_beats_per_second", SpreadJson(r.motion_beats_per_second)},
                          {"distinct_codes_up", SpreadJson(r.distinct_up)},
                          {"distinct_codes_down", SpreadJson(r.distinct_down)}};
    if (!r.model_dir.empty()) {
      row["model"] = r.model_dir;
      row["sampling"] = {{"temperature", r.sampling.temperature},
                         {"top_k", r.sampling.top_k},
                         {"top_p", r.sampling.top_p}};
      row["precision"] = model::PrecisionName(r.precision);
      if (!r.precision_fallback_reason.empty()) {
        row["precision_fallback_reason"] = r.precision_fallback_reason;
      }
    }
    j["rows"].push_back(row);
  }
  return j.dump(2);
}

namespace {

absl::Status ValidateEvaluation(const std::vector<DanceClip>& clips,
                                const EvaluationOptions& options) {
  if (clips.size() < 2) return absl::InvalidArgumentError("evaluate: needs at least 2 clips");
  if (options.start != "data" && options.start != "config") {
    return absl::InvalidArgumentError("evaluate: start must be \"data\" or \"config\"");
  }
  if (options.seeds < 1) return absl::InvalidArgumentError("evaluate: seeds must be >= 1");
  for (const DanceClip& clip : clips) {
    if (clip.beat60.empty())
      return absl::InvalidArgumentError(absl::StrCat(clip.name, ": no 60 fps beat column"));
  }
  return absl::OkStatus();
}

// The measures of one run of dances (one per clip) into *out; returns its motion beats per second.
absl::StatusOr<double> MeasureRun(const std::vector<DanceClip>& clips, const RunDances& run,
                                  std::vector<metrics::ClipMeasures>* out) {
  int64_t motion_beats = 0;
  double seconds = 0;
  out->clear();
  for (size_t i = 0; i < clips.size(); ++i) {
    metrics::MotionClip clip;
    clip.name = clips[i].name;
    clip.path = clips[i].name;
    clip.frames = static_cast<int64_t>(run.joints[i].size()) / kPoseChannels;
    clip.joints = run.joints[i];
    if (!run.codes.empty()) {
      clip.has_codes = true;
      clip.up_codes = run.codes[i].up;
      clip.down_codes = run.codes[i].down;
    }
    clip.has_music = true;
    clip.beat60 = clips[i].beat60;
    ASSIGN_OR_RETURN(metrics::ClipMeasures m, metrics::MeasureClip(clip));
    out->push_back(std::move(m));
    motion_beats +=
        static_cast<int64_t>(metrics::MotionBeats(clip.joints.data(), clip.frames).size());
    seconds += static_cast<double>(clip.frames) / kDanceFps;
  }
  return seconds > 0 ? static_cast<double>(motion_beats) / seconds : 0.0;
}

// Mean Euclidean distance of corresponding 3-vectors, accumulated over calls.
struct MeanDistance {
  double sum = 0;
  int64_t count = 0;
  void Add(const float* a, const float* b) {
    double d2 = 0;
    for (int c = 0; c < 3; ++c) {
      const double d = static_cast<double>(a[c]) - b[c];
      d2 += d * d;
    }
    sum += std::sqrt(d2);
    ++count;
  }
  double Millimetres() const { return sum / static_cast<double>(count) * 1000.0; }
};

// The rows that need no generator: the ground truth, the memory's reconstruction of it, and
// uniform random codes decoded the same way (one draw per seed); with the reconstruction errors.
struct Baselines {
  RunDances truth, recon;
  std::vector<RunDances> random;       // one per seed
  std::vector<ClipCodes> data_codes;   // the memory's codes of each clip's ground truth
  MeanDistance relative, root, world;  // root-relative joints, root velocity, world positions
};

ClipCodes RandomCodes(int64_t n, const model::ModelConfig& config, std::mt19937_64& rng) {
  ClipCodes codes;
  codes.up.resize(n);
  codes.down.resize(n);
  for (int64_t i = 0; i < n; ++i) {
    codes.up[i] = static_cast<int64_t>(rng() % static_cast<uint64_t>(config.up_half.l_bins));
    codes.down[i] = static_cast<int64_t>(rng() % static_cast<uint64_t>(config.down_half.l_bins));
  }
  return codes;
}

// (1, 8N, 72) model-space poses of N codes.
torch::Tensor DecodeClipCodes(model::SepVQVAERImpl& vqvae, const ClipCodes& codes) {
  const int64_t n = static_cast<int64_t>(codes.up.size());
  return DecodeCodes(vqvae, torch::tensor(codes.up, torch::kLong).view({1, n}),
                     torch::tensor(codes.down, torch::kLong).view({1, n}))
      .contiguous();
}

Baselines MakeBaselines(const std::vector<DanceClip>& clips, model::BailandoModel& memory,
                        int seeds) {
  Baselines b;
  b.random.resize(seeds);
  std::vector<std::mt19937_64> rngs;
  for (int s = 0; s < seeds; ++s) {
    rngs.emplace_back(MixSeed(static_cast<uint64_t>(s + 1), kRandomCodesTag));
  }
  for (const DanceClip& clip : clips) {
    const int64_t t = clip.num_frames;
    ClipCodes codes = EncodeClip(*memory.vqvae, clip);
    torch::Tensor out = DecodeClipCodes(*memory.vqvae, codes);
    const std::vector<float> truth_pose = WorldToModelSpace(clip.joints, t);
    const float* o = out.data_ptr<float>();
    for (int64_t f = 0; f < t; ++f) {
      for (int j = 0; j < kNumJoints; ++j) {
        const int64_t at = f * kPoseChannels + 3 * j;
        (j == 0 ? b.root : b.relative).Add(o + at, truth_pose.data() + at);
      }
    }
    const float root0[3] = {clip.joints[0], clip.joints[1], clip.joints[2]};
    std::vector<float> world = ModelSpaceToWorldJoints(
        absl::Span<const float>(o, static_cast<size_t>(t * kPoseChannels)), t, root0);
    for (int64_t i = 0; i < t * kNumJoints; ++i) {
      b.world.Add(world.data() + 3 * i, clip.joints.data() + 3 * i);
    }
    b.truth.joints.push_back(clip.joints);
    b.truth.codes.push_back(codes);  // the memory's codes of the truth: its distinct codes
    b.recon.joints.push_back(std::move(world));
    b.recon.codes.push_back(codes);
    const int64_t n = static_cast<int64_t>(codes.up.size());
    for (int s = 0; s < seeds; ++s) {
      ClipCodes random = RandomCodes(n, memory.config, rngs[s]);
      torch::Tensor poses = DecodeClipCodes(*memory.vqvae, random);
      const float zero[3] = {0, 0, 0};
      b.random[s].joints.push_back(ModelSpaceToWorldJoints(
          absl::Span<const float>(poses.data_ptr<float>(), static_cast<size_t>(t * kPoseChannels)),
          t, zero));
      b.random[s].codes.push_back(std::move(random));
    }
    b.data_codes.push_back(std::move(codes));
  }
  return b;
}

// The dances of one generator: one run, or one per seed when it samples.
absl::StatusOr<std::vector<RunDances>> GenerateRuns(const GeneratorSpec& g, DanceModel& dance_model,
                                                    const std::vector<DanceClip>& clips,
                                                    const std::vector<ClipCodes>& data_codes,
                                                    const EvaluationOptions& options) {
  const bool seeded = g.sampling.temperature > 0;
  std::vector<RunDances> runs(seeded ? options.seeds : 1);
  for (size_t r = 0; r < runs.size(); ++r) {
    for (size_t i = 0; i < clips.size(); ++i) {
      const DanceClip& clip = clips[i];
      SessionOptions session;
      session.sampling = g.sampling;
      if (seeded) session.sampling.seed = r + 1;
      if (options.start == "data") {
        session.start_up = data_codes[i].up[0];
        session.start_down = data_codes[i].down[0];
      }
      ASSIGN_OR_RETURN(DanceCodes codes,
                       dance_model.Generate(clip.music, clip.num_music_frames, session));
      ASSIGN_OR_RETURN(std::vector<float> joints, dance_model.DecodeJoints(codes));
      runs[r].joints.push_back(std::move(joints));
      runs[r].codes.push_back({codes.up, codes.down});
    }
  }
  return runs;
}

// Scores runs of dances against the ground truth's measures into rows of the table (and dumps
// them when asked).
class RowScorer {
 public:
  RowScorer(const std::vector<DanceClip>& clips, const EvaluationOptions& options)
      : clips_(clips), options_(options) {}

  absl::Status SetReference(const RunDances& truth) {
    return MeasureRun(clips_, truth, &reference_).status();
  }

  absl::Status AddRow(MetricRow row, const std::vector<RunDances>& runs,
                      const std::string& dump_name) {
    RowAccumulator acc(std::move(row));
    for (size_t r = 0; r < runs.size(); ++r) {
      std::vector<metrics::ClipMeasures> measured;
      ASSIGN_OR_RETURN(const double beats_per_second, MeasureRun(clips_, runs[r], &measured));
      ASSIGN_OR_RETURN(const metrics::MotionEvaluation e,
                       metrics::EvaluateMeasured(measured, reference_));
      acc.AddRun(e, beats_per_second);
      if (!options_.dump_dir.empty()) {
        std::string dir = absl::StrCat(options_.dump_dir, "/", dump_name);
        if (runs.size() > 1) absl::StrAppend(&dir, "/seed_", r + 1);
        RETURN_IF_ERROR(DumpRun(dir, clips_, runs[r]));
      }
    }
    rows_.push_back(acc.Finish());
    return absl::OkStatus();
  }

  std::vector<MetricRow> TakeRows() { return std::move(rows_); }

 private:
  const std::vector<DanceClip>& clips_;
  const EvaluationOptions& options_;
  std::vector<metrics::ClipMeasures> reference_;
  std::vector<MetricRow> rows_;
};

}  // namespace

absl::StatusOr<EvaluationReport> Evaluate(const std::vector<DanceClip>& clips,
                                          const EvaluationOptions& options) {
  RETURN_IF_ERROR(ValidateEvaluation(clips, options));
  ASSIGN_OR_RETURN(model::BailandoModel memory, LoadTrainingModel(options.vqvae_model));
  EvaluationReport report;
  report.clips = static_cast<int64_t>(clips.size());
  report.seeds = options.seeds;
  for (const DanceClip& clip : clips) {
    report.seconds_of_music += static_cast<double>(clip.num_frames) / kDanceFps;
    for (int64_t f = 0; f + 1 < clip.num_frames; ++f) report.music_beats += clip.beat60[f] != 0.0f;
  }

  Baselines baselines = MakeBaselines(clips, memory, options.seeds);
  report.recon_mm = baselines.relative.Millimetres();
  report.root_velocity_mm = baselines.root.Millimetres();
  report.world_mm = baselines.world.Millimetres();
  RowScorer scorer(clips, options);
  RETURN_IF_ERROR(scorer.SetReference(baselines.truth));
  if (!options.dump_dir.empty()) {
    RETURN_IF_ERROR(DumpRun(options.dump_dir + "/reference", clips, baselines.truth));
    RETURN_IF_ERROR(DumpMusic(options.dump_dir + "/music", clips));
  }
  MetricRow row;
  row.name = "ground truth";
  RETURN_IF_ERROR(scorer.AddRow(row, {baselines.truth}, "ground-truth"));
  row.name = "VQ-VAE reconstruction";
  RETURN_IF_ERROR(scorer.AddRow(row, {baselines.recon}, "reconstruction"));
  row.name = "random codes";
  row.seeded = true;
  RETURN_IF_ERROR(scorer.AddRow(row, baselines.random, "random-codes"));
  baselines.random.clear();

  // Generated dances through the serving facade.
  for (const GeneratorSpec& g : options.generators) {
    LoadOptions load;
    load.precision = options.precision;
    ASSIGN_OR_RETURN(std::shared_ptr<DanceModel> dance_model, DanceModel::Load(g.model_dir, load));
    ASSIGN_OR_RETURN(std::vector<RunDances> runs,
                     GenerateRuns(g, *dance_model, clips, baselines.data_codes, options));
    MetricRow generated;
    generated.name = g.name;
    generated.model_dir = g.model_dir;
    generated.sampling = g.sampling;
    generated.seeded = g.sampling.temperature > 0;
    generated.precision = dance_model->info().precision;
    generated.precision_fallback_reason = dance_model->info().precision_fallback_reason;
    RETURN_IF_ERROR(scorer.AddRow(generated, runs, Slug(g.name)));
  }
  report.rows = scorer.TakeRows();
  return report;
}

absl::StatusOr<Selection> ChooseGenerator(const EvaluationReport& report,
                                          const SelectionRule& rule) {
  const MetricRow* truth = nullptr;
  std::vector<size_t> generators;
  for (size_t i = 0; i < report.rows.size(); ++i) {
    if (report.rows[i].name == "ground truth") truth = &report.rows[i];
    if (!report.rows[i].model_dir.empty()) generators.push_back(i);
  }
  if (truth == nullptr || generators.empty()) {
    return absl::InvalidArgumentError("choose: the report has no ground truth or no generator");
  }
  const double truth_speed = truth->speed.mean;
  auto speed_error = [&](const MetricRow& r) { return std::abs(r.speed.mean / truth_speed - 1.0); };
  auto acceptable = [&](const MetricRow& r) {
    return r.frozen_fraction.mean <= rule.max_frozen_fraction &&
           speed_error(r) <= rule.speed_tolerance;
  };
  auto describe = [&](const MetricRow& r) {
    return absl::StrFormat(
        "%s: BAS %.4f, FID_k %.2f, FID_g %.2f, frozen %.3f, speed %.3f m/s (%+.0f%%)", r.name,
        r.bas.mean, r.fid_k.mean, r.fid_g.mean, r.frozen_fraction.mean, r.speed.mean,
        100 * (r.speed.mean / truth_speed - 1.0));
  };
  const MetricRow& baseline = report.rows[generators[0]];
  Selection best;
  bool found = false;
  for (size_t i : generators) {
    const MetricRow& r = report.rows[i];
    if (!acceptable(r) || r.bas.mean < baseline.bas.mean || r.fid_k.mean > baseline.fid_k.mean ||
        r.fid_g.mean > baseline.fid_g.mean) {
      continue;
    }
    if (!found || r.bas.mean > report.rows[best.row].bas.mean) {
      best.row = i;
      found = true;
    }
  }
  if (found) {
    best.reason = absl::StrCat("acceptable, BAS >= and FIDs <= the baseline's, highest BAS: ",
                               describe(report.rows[best.row]));
    return best;
  }
  if (acceptable(baseline)) {
    return Selection{generators[0],
                     absl::StrCat("no generator improves on the baseline: ", describe(baseline))};
  }
  best.row = generators[0];
  for (size_t i : generators) {
    const MetricRow& r = report.rows[i];
    const MetricRow& b = report.rows[best.row];
    if (r.frozen_fraction.mean < b.frozen_fraction.mean ||
        (r.frozen_fraction.mean == b.frozen_fraction.mean && speed_error(r) < speed_error(b))) {
      best.row = i;
    }
  }
  best.reason =
      absl::StrCat("no acceptable generator; least frozen: ", describe(report.rows[best.row]));
  return best;
}

}  // namespace bailando::train
