// The on-disk layout of a synthetic corpus (docs/corpus.md): DIR/index.json lists the clips; each
// clip folder holds the audio, dance.npy, clip.json (beats, sections, moves) and, once the music
// front end has run, features.npy / beat60.npy / features.json. Readers and writers of index.json
// and a loader for one clip's arrays, for the trainers.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace bailando::corpus {

inline constexpr char kCorpusFormat[] = "bailando-synth-corpus";
// Bumped whenever the same seed would produce different clips.
inline constexpr int kGeneratorVersion = 2;

inline constexpr char kIndexFile[] = "index.json";
inline constexpr char kDanceFile[] = "dance.npy";         // (T, 24, 3) float32 world metres, 60 fps
inline constexpr char kClipMetadataFile[] = "clip.json";  // beats, sections, chords, moves
inline constexpr char kFeaturesFile[] = "features.npy";   // (T / 8, 438) float64, 7.5 fps front end
inline constexpr char kBeat60File[] =
    "beat60.npy";  // (T,) float64: column 53 of the 60 fps profile
inline constexpr char kFeaturesMetadataFile[] = "features.json";

// The splits of a corpus: "train" (the trainers' data), "validation" (model selection) and
// "heldout" (the test clips, never used for choices). Clip ids are "<split>_<index>".
inline constexpr const char* kCorpusSplits[] = {"train", "validation", "heldout"};
bool IsCorpusSplit(const std::string& name);

struct ClipRecord {
  std::string id;     // folder name, e.g. "train_0003"
  std::string split;  // one of kCorpusSplits
  uint64_t seed = 0;  // the clip's own seed (derived from the corpus seed, split and index)
  double bpm = 0;
  int beats_per_bar = 4;
  double duration_seconds = 0;
  int num_dance_frames = 0;  // T at 60 fps
  int num_music_frames = 0;  // T / 8 at 7.5 fps
  int num_beats = 0;
  std::string audio_file;      // relative to the clip folder: "music.flac" or "music.wav"
  std::string audio_encoding;  // flac16, flac24, wav16, wavf32
  int sample_rate = 0;
  int channels = 2;
  bool has_features = false;

  std::string meter() const { return beats_per_bar == 3 ? "3/4" : "4/4"; }
};

struct CorpusIndex {
  std::string format = kCorpusFormat;
  int generator_version = kGeneratorVersion;
  uint64_t corpus_seed = 0;
  double dance_fps = 60.0;
  double music_fps = 7.5;
  double min_seconds = 0, max_seconds = 0;
  std::vector<std::string> joint_names;  // SMPL order
  std::vector<int> joint_parents;
  std::string features_front_end;  // empty until the features step has run
  std::vector<ClipRecord> clips;
};

absl::Status WriteCorpusIndex(const std::string& corpus_dir, const CorpusIndex& index);
// Validates the format name, the version and every clip's fields.
absl::StatusOr<CorpusIndex> ReadCorpusIndex(const std::string& corpus_dir);

std::string ClipDir(const std::string& corpus_dir, const ClipRecord& clip);

// Ground-truth beats of a clip, from clip.json.
struct ClipBeats {
  std::vector<double> seconds;
  std::vector<int64_t> frames60;  // round(seconds * 60)
  std::vector<bool> downbeat;
};
absl::StatusOr<ClipBeats> ReadClipBeats(const std::string& clip_dir);

// One clip's arrays, shapes checked against the record and against each other.
struct ClipData {
  std::vector<float> dance;      // (num_dance_frames, 24, 3)
  std::vector<double> features;  // (num_music_frames, 438); empty without features
  std::vector<double> beat60;    // (num_dance_frames,); empty without features
  ClipBeats beats;
};
absl::StatusOr<ClipData> LoadClip(const std::string& corpus_dir, const ClipRecord& clip);

}  // namespace bailando::corpus
