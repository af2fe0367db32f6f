// `bailando generate`: offline dance generation from music features with a model folder.
#include <chrono>
#include <iostream>

#include "core/common/constants.h"
#include "core/common/npy.h"
#include "core/common/status_macros.h"
#include "core/generation/dance_model.h"
#include "tools/bailando/command.h"
#include "tools/bailando/options.h"

namespace bailando::cli {
namespace {

class GenerateCommand : public Command {
 public:
  void AddOptions(CLI::App& app) override {
    app.add_option("--model", model_dir_, "model folder (config.json + weights.safetensors)")
        ->required();
    app.add_option("--features", features_path_,
                   "music features, (N, 438) float32 or float64 at 7.5 frames/s, N >= 2")
        ->required();
    start_codes_.AddTo(app);
    app.add_option("--shift", shift_,
                   "0 = the default sliding window; S in [1, block_size - 2] = the cyclic window")
        ->check(CLI::Range(0, 1 << 20))
        ->capture_default_str();
    app.add_option("--out", out_path_,
                   "output: (8N, 24, 3) float32 world joint positions (60 frames/s)")
        ->required();
    app.add_option("--codes-out", codes_path_,
                   "optional output: (N, 2) int64 codes, one row per code, columns (up, down) "
                   "(docs/motion.md, \"codes.npy\")");
    app.add_option("--temperature", sampling_.temperature,
                   "0 = greedy (the reference's decoding, default); > 0 samples codes (<= 10)")
        ->check(CLI::Range(0.0, kMaxTemperature));
    app.add_option("--top-k", sampling_.top_k, "with --temperature: only the k most probable codes")
        ->check(CLI::NonNegativeNumber);
    app.add_option("--top-p", sampling_.top_p, "with --temperature: nucleus mass in (0, 1]");
    app.add_option("--seed", sampling_.seed,
                   "with --temperature: the random seed (the same seed gives the same dance)");
    AddThreadsOption(app, &threads_);
    precision_.AddTo(app);
    cleanup_.AddTo(app);
  }

  absl::Status Run() override {
    SessionOptions options;
    options.shift = shift_;
    options.sampling = sampling_;
    start_codes_.ApplyTo(&options);
    ASSIGN_OR_RETURN(const FloatRows music,
                     ReadFloatRows(features_path_, {kMusicFeatureDim}, /*min_rows=*/2));
    LoadOptions load_options;
    load_options.intra_op_threads = threads_;
    load_options.precision = precision_.Value();
    ASSIGN_OR_RETURN(std::shared_ptr<DanceModel> model, DanceModel::Load(model_dir_, load_options));
    ReportPrecisionFallback(model->info());

    const auto start = std::chrono::steady_clock::now();
    ASSIGN_OR_RETURN(const DanceCodes codes, model->Generate(music.values, music.rows, options));
    ASSIGN_OR_RETURN(std::vector<float> joints, model->DecodeJoints(codes));
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

    const int64_t n = static_cast<int64_t>(codes.up.size());
    const int64_t frames = n * model->info().frames_per_code;
    motion::MotionCleaner::Outputs outputs;
    outputs.foot_contacts = true;  // for ReportCleanup
    motion::MotionCleaner cleaner(model->info().rest_skeleton, cleanup_.Value(), outputs,
                                  kDanceFps);
    ASSIGN_OR_RETURN(motion::CleanedMotion cleaned, cleaner.Convert(joints, frames));
    ReportCleanup(cleanup_.Value(), joints, cleaned);
    joints = std::move(cleaned.joints);
    if (!cleanup_.contacts_path.empty()) {
      RETURN_IF_ERROR(WriteFootContacts(cleanup_.contacts_path, cleaned.foot_contacts, frames));
    }
    RETURN_IF_ERROR(WriteNpy(out_path_, MakeNpy(joints, {frames, kNumJoints, 3})));
    if (!codes_path_.empty()) {
      // (N, 2): code i's up and down side by side, as bailando-client writes them.
      std::vector<int64_t> both;
      both.reserve(2 * codes.up.size());
      for (size_t i = 0; i < codes.up.size(); ++i) {
        both.push_back(codes.up[i]);
        both.push_back(codes.down[i]);
      }
      RETURN_IF_ERROR(WriteNpy(codes_path_, MakeNpy(both, {n, 2})));
    }
    std::cerr << "generated " << n << " codes -> " << frames << " frames (" << frames / kDanceFps
              << " s of dance) in " << seconds << " s (precision "
              << model::PrecisionName(model->info().precision) << ")\n";
    return absl::OkStatus();
  }

 private:
  std::string model_dir_, features_path_, out_path_, codes_path_;
  StartCodesOption start_codes_;
  int shift_ = 0;
  SamplingOptions sampling_;
  int threads_ = 0;
  PrecisionOption precision_;
  CleanupOptions cleanup_;
};

BAILANDO_REGISTER_COMMAND(GenerateCommand, "generate",
                          "music features (.npy) -> dance joints (.npy) with a model folder");

}  // namespace
}  // namespace bailando::cli
