// Generates a synthetic corpus: per clip a song plan, its audio (libsndfile), the choreography
// (dance.npy) and clip.json, then (when the music front end is linked) the features; clips are
// independent and rendered on a pool of threads. Layout: corpus_layout.h and docs/corpus.md.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"
#include "core/corpus/audio_file_writer.h"
#include "core/corpus/corpus_layout.h"
#include "core/corpus/song_plan.h"

namespace bailando::corpus {

// Tempo bands (BPM, [low, high)) of the splits. Training and held-out bands are disjoint, so
// held-out clips test tempi the training clips never have, inside the same 80-160 BPM range.
// Validation clips share the held-out bands (with their own seeds): choices made on them
// anticipate the test conditions without touching the test clips.
std::vector<std::pair<double, double>> TrainTempoBands();
std::vector<std::pair<double, double>> HeldoutTempoBands();

struct ClipSpec {
  std::string id;
  std::string split;  // one of kCorpusSplits
  uint64_t seed = 0;
  PlanOptions plan;
  std::optional<AudioEncoding>
      encoding;  // unset: drawn from the seed (mostly FLAC 16-bit 44.1 kHz)
};

// Writes audio, dance.npy and clip.json into clip_dir (created if missing). No features.
absl::StatusOr<ClipRecord> GenerateClip(const ClipSpec& spec, const std::string& clip_dir);

struct CorpusOptions {
  std::string out_dir;
  uint64_t seed = 1;
  int num_train_clips = 40;
  int num_validation_clips = 0;
  int num_heldout_clips = 4;
  double min_seconds = 20, max_seconds = 40;
  double three_four_probability = 0.25;
  std::optional<AudioEncoding> encoding;  // unset: varied per clip
  bool compute_features = true;           // run the music front end on every clip
  bool overwrite = false;  // replace an existing corpus in out_dir (its index and clip folders)
  int threads = 2;
};
absl::Status ValidateCorpusOptions(const CorpusOptions& options);

// The clip specs GenerateCorpus renders: train_0000.., validation_0000.., then heldout_0000..,
// seeds derived from the corpus seed, the split and the index (a split's clips do not depend on
// the other splits' counts).
std::vector<ClipSpec> CorpusClipSpecs(const CorpusOptions& options);

struct ClipTiming {
  double synth_seconds = 0;     // plan + music + choreography + writing
  double features_seconds = 0;  // the front end, both profiles
};
using CorpusProgress =
    std::function<void(const ClipRecord& clip, const ClipTiming& timing, int done, int total)>;

absl::StatusOr<CorpusIndex> GenerateCorpus(const CorpusOptions& options,
                                           const CorpusProgress& progress = nullptr);

}  // namespace bailando::corpus
