// Drawing a song plan: tempo band, meter, length, key, section arrangement and chord progressions.
#include "core/corpus/song_plan.h"

#include <algorithm>
#include <cmath>

#include "absl/strings/str_cat.h"
#include "core/corpus/random.h"

namespace bailando::corpus {
namespace {

struct ProgressionStep {
  int semitones_above_tonic;
  ChordQuality quality;
};
using Progression = std::vector<ProgressionStep>;

constexpr ChordQuality M = ChordQuality::kMajor, m = ChordQuality::kMinor,
                       dim = ChordQuality::kDiminished, sus = ChordQuality::kSus4,
                       dom7 = ChordQuality::kDominant7, m7 = ChordQuality::kMinor7;

// Four-bar progressions common in pop and dance music, one chord a bar.
const std::vector<Progression>& MajorProgressions() {
  static const std::vector<Progression> p = {
      {{0, M}, {7, M}, {9, m}, {5, M}},      // I V vi IV
      {{9, m}, {5, M}, {0, M}, {7, M}},      // vi IV I V
      {{0, M}, {9, m}, {5, M}, {7, dom7}},   // I vi IV V7
      {{0, M}, {5, M}, {9, m}, {7, sus}},    // I IV vi Vsus4
      {{2, m7}, {7, dom7}, {0, M}, {0, M}},  // ii7 V7 I I
      {{0, M}, {4, m}, {5, M}, {7, M}},      // I iii IV V
      {{5, M}, {7, M}, {4, m7}, {9, m}},     // IV V iii7 vi
  };
  return p;
}
const std::vector<Progression>& MinorProgressions() {
  static const std::vector<Progression> p = {
      {{0, m}, {8, M}, {3, M}, {10, M}},       // i VI III VII
      {{0, m}, {5, m}, {7, m}, {0, m}},        // i iv v i
      {{0, m}, {10, M}, {8, M}, {7, dom7}},    // i VII VI V7
      {{0, m}, {5, m}, {10, M}, {3, M}},       // i iv VII III
      {{0, m}, {8, M}, {5, m}, {7, dom7}},     // i VI iv V7
      {{0, m7}, {2, dim}, {7, dom7}, {0, m}},  // i7 ii° V7 i
  };
  return p;
}

double DrawBpm(Random& rng, const std::vector<std::pair<double, double>>& bands) {
  std::vector<double> widths;
  for (const auto& [low, high] : bands) widths.push_back(high - low);
  const auto& [low, high] = bands[rng.WeightedIndex(widths)];
  double bpm = std::round(rng.Uniform(low, high) * 100.0) / 100.0;
  if (bpm >= high) bpm -= 0.01;  // rounding must not leave the half-open band
  return std::max(bpm, low);
}

// Section lengths are even bar counts, so phrases of 1 or 2 bars (4/4) or 2 or 4 bars (3/4) tile
// them.
std::vector<Section> ArrangeSections(Random& rng, int num_bars) {
  std::vector<Section> sections;
  int bar = 0;
  auto add = [&](SectionKind kind, int bars, double energy) {
    if (bar >= num_bars) return;
    bars = std::min(bars, num_bars - bar);
    sections.push_back(Section{kind, bar, bars, energy});
    bar += bars;
  };
  add(SectionKind::kIntro, rng.Bernoulli(0.5) ? 2 : 4, rng.Uniform(0.15, 0.3));
  while (bar < num_bars) {
    add(SectionKind::kVerse, rng.Bernoulli(0.5) ? 4 : 8, rng.Uniform(0.45, 0.6));
    if (rng.Bernoulli(0.5)) add(SectionKind::kBuild, 2, rng.Uniform(0.5, 0.6));
    add(SectionKind::kChorus, rng.Bernoulli(0.6) ? 4 : 8, rng.Uniform(0.8, 1.0));
    if (rng.Bernoulli(0.5)) {
      add(SectionKind::kBreak, rng.Bernoulli(0.5) ? 2 : 4, rng.Uniform(0.2, 0.35));
    }
    if (num_bars - bar > 0 && num_bars - bar <= 4)
      add(SectionKind::kOutro, 4, rng.Uniform(0.3, 0.45));
  }
  return sections;
}

}  // namespace

const char* SectionKindName(SectionKind kind) {
  switch (kind) {
    case SectionKind::kIntro:
      return "intro";
    case SectionKind::kVerse:
      return "verse";
    case SectionKind::kBuild:
      return "build";
    case SectionKind::kChorus:
      return "chorus";
    case SectionKind::kBreak:
      return "break";
    case SectionKind::kOutro:
      return "outro";
  }
  return "?";
}

const char* ChordQualityName(ChordQuality quality) {
  switch (quality) {
    case ChordQuality::kMajor:
      return "";
    case ChordQuality::kMinor:
      return "m";
    case ChordQuality::kDiminished:
      return "dim";
    case ChordQuality::kSus4:
      return "sus4";
    case ChordQuality::kDominant7:
      return "7";
    case ChordQuality::kMinor7:
      return "m7";
  }
  return "?";
}

std::vector<int> Chord::PitchClasses() const {
  std::vector<int> intervals;
  switch (quality) {
    case ChordQuality::kMajor:
      intervals = {0, 4, 7};
      break;
    case ChordQuality::kMinor:
      intervals = {0, 3, 7};
      break;
    case ChordQuality::kDiminished:
      intervals = {0, 3, 6};
      break;
    case ChordQuality::kSus4:
      intervals = {0, 5, 7};
      break;
    case ChordQuality::kDominant7:
      intervals = {0, 4, 7, 10};
      break;
    case ChordQuality::kMinor7:
      intervals = {0, 3, 7, 10};
      break;
  }
  for (int& i : intervals) i = (root_pitch_class + i) % 12;
  return intervals;
}

std::string Chord::Name() const {
  static const char* kNames[12] = {"C", "C#", "D", "Eb", "E", "F", "F#", "G", "Ab", "A", "Bb", "B"};
  return absl::StrCat(kNames[root_pitch_class], ChordQualityName(quality));
}

// Out of line: an inline default for the vector trips GCC 12's -Wmaybe-uninitialized in callers.
PlanOptions::PlanOptions() : bpm_bands{{80.0, 160.0}} {}

absl::Status ValidatePlanOptions(const PlanOptions& options) {
  if (!(options.min_seconds >= 1.0) || !(options.max_seconds >= options.min_seconds) ||
      options.max_seconds > 600) {
    return absl::InvalidArgumentError(absl::StrCat("clip length range [", options.min_seconds, ", ",
                                                   options.max_seconds,
                                                   "] s must satisfy 1 <= min <= max <= 600"));
  }
  if (options.bpm_bands.empty()) return absl::InvalidArgumentError("no tempo band given");
  for (const auto& [low, high] : options.bpm_bands) {
    if (!(low >= 30 && high > low + 0.01 && high <= 300)) {
      return absl::InvalidArgumentError(absl::StrCat(
          "tempo band [", low, ", ", high, ") BPM must lie within 30..300 and be non-empty"));
    }
  }
  if (!(options.three_four_probability >= 0 && options.three_four_probability <= 1)) {
    return absl::InvalidArgumentError("3/4 probability must be within [0, 1]");
  }
  return absl::OkStatus();
}

int SongPlan::num_beats() const {
  const double span = duration_seconds() - first_beat_seconds;
  if (span <= 0) return 0;
  // ceil, so that a beat exactly at the end (impossible in practice) is excluded.
  return static_cast<int>(std::ceil(span / beat_seconds()));
}

int SongPlan::SectionOfBar(int bar) const {
  for (size_t i = 0; i < sections.size(); ++i) {
    if (bar < sections[i].first_bar + sections[i].num_bars) return static_cast<int>(i);
  }
  return static_cast<int>(sections.size()) - 1;
}

double SongPlan::EnergyAtBeat(int beat) const {
  const int bar = BarOfBeat(beat);
  const int index = SectionOfBar(bar);
  const Section& section = sections[index];
  if (section.kind != SectionKind::kBuild || index + 1 >= static_cast<int>(sections.size())) {
    return section.energy;
  }
  const double beats_in = beat - section.first_bar * beats_per_bar;
  const double fraction = beats_in / (section.num_bars * beats_per_bar);
  return section.energy + (sections[index + 1].energy - section.energy) * fraction;
}

absl::StatusOr<SongPlan> PlanSong(uint64_t seed, const PlanOptions& options) {
  if (absl::Status s = ValidatePlanOptions(options); !s.ok()) return s;
  Random rng(seed);
  SongPlan plan;
  plan.seed = seed;
  plan.bpm = DrawBpm(rng, options.bpm_bands);
  plan.beats_per_bar = rng.Bernoulli(options.three_four_probability) ? 3 : 4;
  const double target_seconds = rng.Uniform(options.min_seconds, options.max_seconds);
  plan.num_music_frames = std::max(3, static_cast<int>(std::lround(target_seconds * kMusicFps)));
  plan.first_beat_seconds = rng.Uniform(0.05, 0.5);
  plan.key_root = rng.UniformInt(0, 11);
  plan.minor = rng.Bernoulli(0.4);

  const int num_bars =
      std::max(1, static_cast<int>(std::ceil((plan.duration_seconds() - plan.first_beat_seconds) /
                                             plan.bar_seconds())));
  plan.sections = ArrangeSections(rng, num_bars);

  const auto& bank = plan.minor ? MinorProgressions() : MajorProgressions();
  const Progression& verse = bank[rng.UniformInt(0, static_cast<int>(bank.size()) - 1)];
  const Progression& chorus = bank[rng.UniformInt(0, static_cast<int>(bank.size()) - 1)];
  for (int bar = 0; bar < num_bars; ++bar) {
    const Section& section = plan.sections[plan.SectionOfBar(bar)];
    const Progression& p = section.kind == SectionKind::kChorus ? chorus : verse;
    const ProgressionStep& step = p[(bar - section.first_bar) % p.size()];
    plan.chord_per_bar.push_back(
        Chord{(plan.key_root + step.semitones_above_tonic) % 12, step.quality});
  }
  return plan;
}

}  // namespace bailando::corpus
