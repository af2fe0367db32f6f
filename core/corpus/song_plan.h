// The score of one synthetic clip: tempo, meter, key, chords per bar, sections with an energy
// level, and the exact beat grid. Both the music synthesiser and the choreography read it, which is
// what puts the dance's accents on the music's beats.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"
#include "core/common/constants.h"

namespace bailando::corpus {

inline constexpr int kDanceFramesPerMusicFrame = 8;

enum class SectionKind { kIntro, kVerse, kBuild, kChorus, kBreak, kOutro };
const char* SectionKindName(SectionKind kind);  // "intro", "verse", ...

struct Section {
  SectionKind kind = SectionKind::kVerse;
  int first_bar = 0;
  int num_bars = 0;
  double energy = 0.5;  // 0 (near silence) .. 1 (full band); a build ramps up to the next section's
};

enum class ChordQuality { kMajor, kMinor, kDiminished, kSus4, kDominant7, kMinor7 };
const char* ChordQualityName(ChordQuality quality);

struct Chord {
  int root_pitch_class = 0;  // 0 = C .. 11 = B
  ChordQuality quality = ChordQuality::kMajor;
  std::vector<int> PitchClasses() const;  // root first
  std::string Name() const;               // "Am", "G7", "Bdim", ...
};

struct PlanOptions {
  PlanOptions();  // bpm_bands = {[80, 160)}

  double min_seconds = 20;
  double max_seconds = 40;
  // The tempo is drawn uniformly over the union of these [low, high) BPM bands.
  std::vector<std::pair<double, double>> bpm_bands;
  double three_four_probability = 0.25;  // otherwise 4/4
};
absl::Status ValidatePlanOptions(const PlanOptions& options);

struct SongPlan {
  uint64_t seed = 0;
  double bpm = 120;               // rounded to 0.01 BPM
  int beats_per_bar = 4;          // 4 (4/4) or 3 (3/4)
  double first_beat_seconds = 0;  // time of beat 0, a downbeat
  // The clip lasts (num_music_frames - 0.1) / 7.5 s, so the 7.5 fps front end yields exactly
  // num_music_frames frames (T = 1 + floor(N / 512)), the 60 fps one 8x that, and the dance has
  // 8 * num_music_frames frames at 60 fps: dance frame 8t is music frame t.
  int num_music_frames = 0;
  int key_root = 0;  // pitch class of the tonic
  bool minor = false;
  std::vector<Chord> chord_per_bar;
  std::vector<Section> sections;  // cover bars 0 .. num_bars-1 without gaps

  double beat_seconds() const { return 60.0 / bpm; }
  double bar_seconds() const { return beat_seconds() * beats_per_bar; }
  double duration_seconds() const { return (num_music_frames - 0.1) / kMusicFps; }
  int num_dance_frames() const { return num_music_frames * kDanceFramesPerMusicFrame; }
  int num_bars() const { return static_cast<int>(chord_per_bar.size()); }
  std::string meter() const { return beats_per_bar == 3 ? "3/4" : "4/4"; }

  // Beats whose time is inside the clip: [0, duration).
  int num_beats() const;
  double BeatTime(int beat) const { return first_beat_seconds + beat * beat_seconds(); }
  int BarOfBeat(int beat) const { return beat / beats_per_bar; }
  bool IsDownbeat(int beat) const { return beat % beats_per_bar == 0; }
  // Section holding a bar; bars past the end belong to the last section.
  int SectionOfBar(int bar) const;
  // Energy at a beat, in [0, 1]: the section's level, ramping through builds.
  double EnergyAtBeat(int beat) const;
};

absl::StatusOr<SongPlan> PlanSong(uint64_t seed, const PlanOptions& options);

}  // namespace bailando::corpus
