// `bailando synth-corpus`: writes a synthetic music + dance corpus (docs/corpus.md).
#include <chrono>
#include <cstdio>
#include <iostream>

#include "absl/strings/str_format.h"
#include "core/corpus/corpus_features.h"
#include "core/corpus/corpus_writer.h"
#include "tools/bailando/args.h"
#include "tools/bailando/command.h"

namespace {

using bailando::corpus::AudioEncoding;

// "mixed" leaves *encoding unset (varied per clip). False for an unknown name.
bool ParseEncoding(const std::string& name, std::optional<AudioEncoding>* encoding) {
  encoding->reset();
  if (name == "mixed") return true;
  for (AudioEncoding e : {AudioEncoding::kFlac16, AudioEncoding::kFlac24, AudioEncoding::kWavPcm16,
                          AudioEncoding::kWavFloat}) {
    if (name == bailando::corpus::AudioEncodingName(e)) {
      *encoding = e;
      return true;
    }
  }
  return false;
}

}  // namespace

BAILANDO_COMMAND(synth_corpus, "synth-corpus",
                 "write a synthetic music + SMPL dance corpus (docs/corpus.md)") {
  namespace cli = bailando::cli;
  namespace corpus = bailando::corpus;
  cli::ArgParser parser(
      "synth-corpus",
      "bailando synth-corpus --clips N --seed S --out DIR [--heldout K] [options]\n"
      "       bailando synth-corpus --features-only --out DIR   (add features to a corpus)");
  parser.AddFlag("clips", "number of training clips", "40");
  parser.AddFlag(
      "heldout",
      "number of held-out clips (other seeds, tempi from other bands); default ceil(N/10)");
  parser.AddFlag("seed", "corpus seed; the same seed gives byte-identical files", "1");
  parser.AddFlag("out", "output directory");
  parser.AddFlag("min-seconds", "shortest clip, seconds", "20");
  parser.AddFlag("max-seconds", "longest clip, seconds", "40");
  parser.AddFlag("three-four", "probability of a 3/4 clip (else 4/4)", "0.25");
  parser.AddFlag("audio-format", "mixed | flac16 | flac24 | wav16 | wavf32", "mixed");
  parser.AddFlag("threads", "clips rendered in parallel", "2");
  parser.AddSwitch("no-features",
                   "skip the music front end (features can be added later with --features-only)");
  parser.AddSwitch("features-only", "compute the features of an existing corpus in --out");
  parser.AddSwitch("recompute", "with --features-only: also recompute clips that have features");
  parser.AddSwitch("force", "replace an existing corpus in --out");
  if (int code = cli::ParseOrExit(parser, args); code >= 0) return code;

  auto fail = [](const absl::Status& status, int code) {
    std::cerr << "synth-corpus: " << status.message() << "\n";
    return code;
  };
  auto out = parser.String("out");
  auto threads = parser.Int("threads");
  if (!out.ok()) return fail(out.status(), cli::kExitBadInput);
  if (!threads.ok()) return fail(threads.status(), cli::kExitBadInput);
  const auto start = std::chrono::steady_clock::now();
  auto elapsed = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  };

  if (parser.Switch("features-only")) {
    absl::Status status = corpus::ComputeCorpusFeatures(
        *out, parser.Switch("recompute"), static_cast<int>(*threads),
        [&](const corpus::ClipRecord& clip, double seconds, int done, int total) {
          std::cerr << absl::StrFormat("[%d/%d] %s features %.1f s (%.0f s elapsed)\n", done, total,
                                       clip.id, seconds, elapsed());
        });
    if (!status.ok())
      return fail(status, status.code() == absl::StatusCode::kInvalidArgument ? cli::kExitBadInput
                                                                              : cli::kExitFailure);
    std::cout << absl::StrFormat("features written for %s in %.1f s\n", *out, elapsed());
    return cli::kExitOk;
  }

  corpus::CorpusOptions options;
  options.out_dir = *out;
  auto clips = parser.Int("clips");
  auto seed = parser.Int("seed");
  auto min_seconds = parser.Double("min-seconds");
  auto max_seconds = parser.Double("max-seconds");
  auto three_four = parser.Double("three-four");
  auto format = parser.String("audio-format");
  for (const absl::Status& s : {clips.status(), seed.status(), min_seconds.status(),
                                max_seconds.status(), three_four.status(), format.status()}) {
    if (!s.ok()) return fail(s, cli::kExitBadInput);
  }
  options.num_train_clips = static_cast<int>(*clips);
  options.num_heldout_clips = (options.num_train_clips + 9) / 10;
  if (parser.Has("heldout")) {
    auto heldout = parser.Int("heldout");
    if (!heldout.ok()) return fail(heldout.status(), cli::kExitBadInput);
    options.num_heldout_clips = static_cast<int>(*heldout);
  }
  if (*seed < 0) return fail(absl::InvalidArgumentError("--seed must be >= 0"), cli::kExitBadInput);
  options.seed = static_cast<uint64_t>(*seed);
  options.min_seconds = *min_seconds;
  options.max_seconds = *max_seconds;
  options.three_four_probability = *three_four;
  options.threads = static_cast<int>(*threads);
  options.overwrite = parser.Switch("force");
  if (!ParseEncoding(*format, &options.encoding)) {
    return fail(
        absl::InvalidArgumentError("--audio-format must be mixed, flac16, flac24, wav16 or wavf32"),
        cli::kExitBadInput);
  }
  options.compute_features = !parser.Switch("no-features");
  if (options.compute_features && !corpus::FeatureFrontEndLinked()) {
    std::cerr << "synth-corpus: this build has no music front end (core/audio); writing the corpus "
                 "without "
                 "features (add them later with --features-only)\n";
    options.compute_features = false;
  }
  if (absl::Status s = corpus::ValidateCorpusOptions(options); !s.ok())
    return fail(s, cli::kExitBadInput);

  double synth_total = 0, features_total = 0;
  auto index = corpus::GenerateCorpus(
      options,
      [&](const corpus::ClipRecord& clip, const corpus::ClipTiming& timing, int done, int total) {
        synth_total += timing.synth_seconds;
        features_total += timing.features_seconds;
        std::cerr << absl::StrFormat(
            "[%d/%d] %s %6.2f BPM %s %4.1f s %s: synth %.1f s, features %.1f s (%.0f s elapsed)\n",
            done, total, clip.id, clip.bpm, clip.meter(), clip.duration_seconds,
            clip.audio_encoding, timing.synth_seconds, timing.features_seconds, elapsed());
      });
  if (!index.ok()) {
    const auto code = index.status().code();
    return fail(index.status(), code == absl::StatusCode::kInvalidArgument ||
                                        code == absl::StatusCode::kAlreadyExists
                                    ? cli::kExitBadInput
                                    : cli::kExitFailure);
  }
  std::cout << absl::StrFormat(
      "wrote %d clips (%d train, %d held out) to %s in %.1f s (per-clip times summed over threads: "
      "synth %.1f s, features %.1f s)%s\n",
      static_cast<int>(index->clips.size()), options.num_train_clips, options.num_heldout_clips,
      options.out_dir, elapsed(), synth_total, features_total,
      options.compute_features ? "" : "; no features");
  return cli::kExitOk;
}
