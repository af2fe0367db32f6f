// Renders a SongPlan to stereo audio: drum patterns with fills and crashes, a bass line on the
// chord roots, chords (pad or stabs) with voice leading, and a melody on chord and scale tones;
// every part follows the sections' energy (density, loudness, filter brightness).
#pragma once

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/corpus/instruments.h"
#include "core/corpus/song_plan.h"

namespace bailando::corpus {

// The clip's sound, drawn from the plan's seed: one kit and one patch per part.
struct MusicStyle {
  DrumKit kit;
  Patch bass;
  Patch chords;
  Patch lead;
  bool chord_stabs = false;  // rhythmic chord hits instead of a sustained pad
  double swing = 0;          // delay of off-beat 16ths, as a fraction of a 16th
  int verse_kick_pattern = 0, chorus_kick_pattern = 0;
  std::string Describe() const;  // "kit=clap bass=square chords=pad:saw lead=fm_keys swing=0.10"
};

struct RenderedMusic {
  int sample_rate = 44100;
  // (frames, 2) interleaved L/R float32, peak-normalised to -1 dBFS; frames = round(duration *
  // rate).
  std::vector<float> interleaved;
  MusicStyle style;
  int64_t frames() const { return static_cast<int64_t>(interleaved.size() / 2); }
};

absl::StatusOr<RenderedMusic> RenderMusic(const SongPlan& plan, int sample_rate);

}  // namespace bailando::corpus
