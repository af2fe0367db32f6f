// The corpus's features step: runs the project's music front end (core/audio/music_features.h) on
// each clip's audio file, exactly as the service does on uploaded music, and stores the result
// beside the dance. Separate from generation so that it can be (re)run on an existing corpus.
#pragma once

#include <functional>
#include <string>

#include "absl/status/status.h"
#include "core/corpus/corpus_layout.h"

namespace bailando::corpus {

// Recorded in index.json as features_front_end.
inline constexpr char kFeatureFrontEndName[] =
    "bailando_audio ExtractFeaturesFromFile (7.5 fps + 60 fps profiles)";

// Writes features.npy ((T/8, 438) float64, 7.5 fps), beat60.npy ((T,) float64, column 53 of the
// 60 fps profile) and features.json (bpm, tuning, beat frames of both profiles) into clip_dir,
// after checking both frame counts against the clip record. Sets clip->has_features.
absl::Status ComputeClipFeatures(const std::string& clip_dir, ClipRecord* clip);

// Runs ComputeClipFeatures on every clip of an existing corpus (only those without features unless
// `recompute`), on `threads` threads, then rewrites index.json.
using FeatureProgress =
    std::function<void(const ClipRecord& clip, double seconds, int done, int total)>;
absl::Status ComputeCorpusFeatures(const std::string& corpus_dir, bool recompute, int threads,
                                   const FeatureProgress& progress = nullptr);

}  // namespace bailando::corpus
