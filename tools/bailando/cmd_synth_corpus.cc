// `bailando synth-corpus`: writes a synthetic music + dance corpus (docs/corpus.md).
#include <chrono>
#include <iostream>

#include "absl/strings/str_format.h"
#include "core/common/status_macros.h"
#include "core/corpus/corpus_features.h"
#include "core/corpus/corpus_writer.h"
#include "tools/bailando/command.h"

namespace bailando::cli {
namespace {

using corpus::AudioEncoding;

class SynthCorpusCommand : public Command {
 public:
  void AddOptions(CLI::App& app) override {
    app.footer(
        "  bailando synth-corpus --clips N --seed S --out DIR [--validation V] [--heldout K] "
        "[options]\n"
        "  bailando synth-corpus --features-only --out DIR   (add features to a corpus)");
    app.add_option("--clips", options_.num_train_clips, "number of training clips")
        ->check(CLI::Range(0, 100000))
        ->capture_default_str();
    app.add_option("--validation", options_.num_validation_clips,
                   "number of validation clips (model selection; held-out tempo bands, own seeds)")
        ->check(CLI::Range(0, 100000))
        ->capture_default_str();
    heldout_ = app.add_option("--heldout", options_.num_heldout_clips,
                              "number of held-out clips (other seeds, tempi from other bands); "
                              "default ceil(N/10)")
                   ->check(CLI::Range(0, 100000));
    app.add_option("--seed", options_.seed, "corpus seed; the same seed gives byte-identical files")
        ->capture_default_str();
    app.add_option("--out", options_.out_dir, "output folder")->required();
    app.add_option("--min-seconds", options_.min_seconds, "shortest clip, seconds")
        ->capture_default_str();
    app.add_option("--max-seconds", options_.max_seconds, "longest clip, seconds")
        ->capture_default_str();
    app.add_option("--three-four", options_.three_four_probability,
                   "probability of a 3/4 clip (else 4/4)")
        ->check(CLI::Range(0.0, 1.0))
        ->capture_default_str();
    app.add_option("--audio-format", audio_format_, "mixed | flac16 | flac24 | wav16 | wavf32")
        ->check(CLI::IsMember({"mixed", "flac16", "flac24", "wav16", "wavf32"}))
        ->capture_default_str();
    app.add_option("--threads", options_.threads, "clips rendered in parallel")
        ->check(CLI::Range(1, 256))
        ->capture_default_str();
    app.add_flag("--no-features", no_features_,
                 "skip the music front end (features can be added later with --features-only)");
    app.add_flag("--features-only", features_only_,
                 "compute the features of an existing corpus in --out");
    app.add_flag("--recompute", recompute_,
                 "with --features-only: also recompute clips that have features");
    app.add_flag("--force", options_.overwrite, "replace an existing corpus in --out");
  }

  absl::Status Run() override {
    const auto start = std::chrono::steady_clock::now();
    auto elapsed = [&] {
      return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    };
    if (features_only_) {
      RETURN_IF_ERROR(corpus::ComputeCorpusFeatures(
          options_.out_dir, recompute_, options_.threads,
          [&](const corpus::ClipRecord& clip, double seconds, int done, int total) {
            std::cerr << absl::StrFormat("[%d/%d] %s features %.1f s (%.0f s elapsed)\n", done,
                                         total, clip.id, seconds, elapsed());
          }));
      std::cout << absl::StrFormat("features written for %s in %.1f s\n", options_.out_dir,
                                   elapsed());
      return absl::OkStatus();
    }
    if (heldout_->count() == 0) options_.num_heldout_clips = (options_.num_train_clips + 9) / 10;
    options_.encoding.reset();  // "mixed": varied per clip
    for (AudioEncoding e : {AudioEncoding::kFlac16, AudioEncoding::kFlac24,
                            AudioEncoding::kWavPcm16, AudioEncoding::kWavFloat}) {
      if (audio_format_ == corpus::AudioEncodingName(e)) options_.encoding = e;
    }
    options_.compute_features = !no_features_;
    RETURN_IF_ERROR(corpus::ValidateCorpusOptions(options_));

    double synth_total = 0, features_total = 0;
    ASSIGN_OR_RETURN(
        const corpus::CorpusIndex index,
        corpus::GenerateCorpus(
            options_, [&](const corpus::ClipRecord& clip, const corpus::ClipTiming& timing,
                          int done, int total) {
              synth_total += timing.synth_seconds;
              features_total += timing.features_seconds;
              std::cerr << absl::StrFormat(
                  "[%d/%d] %s %6.2f BPM %s %4.1f s %s: synth %.1f s, features %.1f s (%.0f s "
                  "elapsed)\n",
                  done, total, clip.id, clip.bpm, clip.meter(), clip.duration_seconds,
                  clip.audio_encoding, timing.synth_seconds, timing.features_seconds, elapsed());
            }));
    std::cout << absl::StrFormat(
        "wrote %d clips (%d train, %d validation, %d held out) to %s in %.1f s (per-clip times "
        "summed over threads: synth %.1f s, features %.1f s)%s\n",
        static_cast<int>(index.clips.size()), options_.num_train_clips,
        options_.num_validation_clips, options_.num_heldout_clips, options_.out_dir, elapsed(),
        synth_total, features_total, options_.compute_features ? "" : "; no features");
    return absl::OkStatus();
  }

 private:
  corpus::CorpusOptions options_;
  CLI::Option* heldout_ = nullptr;
  std::string audio_format_ = "mixed";
  bool no_features_ = false, features_only_ = false, recompute_ = false;
};

BAILANDO_REGISTER_COMMAND(SynthCorpusCommand, "synth-corpus",
                          "write a synthetic music + SMPL dance corpus (docs/corpus.md)");

}  // namespace
}  // namespace bailando::cli
