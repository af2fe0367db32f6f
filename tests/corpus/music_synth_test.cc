// The music synthesiser: determinism, level, dynamics that follow the sections, and harmony that
// follows the chords.
#include "core/corpus/music_synth.h"

#include <cmath>

#include "gtest/gtest.h"

namespace bailando::corpus {
namespace {

// Six bars of 4/4 at 120 BPM: intro, verse and chorus, two bars each, chords C Am F G C Am.
SongPlan SixBarPlan(uint64_t seed) {
  SongPlan p;
  p.seed = seed;
  p.bpm = 120;
  p.beats_per_bar = 4;
  p.first_beat_seconds = 0.1;
  p.num_music_frames = 92;  // 12.25 s: six 2-s bars after the first beat
  p.key_root = 0;
  p.chord_per_bar = {{0, ChordQuality::kMajor}, {9, ChordQuality::kMinor},
                     {5, ChordQuality::kMajor}, {7, ChordQuality::kMajor},
                     {0, ChordQuality::kMajor}, {9, ChordQuality::kMinor}};
  p.sections = {{SectionKind::kIntro, 0, 2, 0.2},
                {SectionKind::kVerse, 2, 2, 0.55},
                {SectionKind::kChorus, 4, 2, 0.95}};
  return p;
}

std::vector<double> Mono(const RenderedMusic& m, double from_s, double to_s) {
  std::vector<double> out;
  for (int64_t i = std::llround(from_s * m.sample_rate);
       i < std::llround(to_s * m.sample_rate) && i < m.frames(); ++i) {
    out.push_back(0.5 * (m.interleaved[2 * i] + m.interleaved[2 * i + 1]));
  }
  return out;
}

double RmsDb(const std::vector<double>& x) {
  double s = 0;
  for (double v : x) s += v * v;
  return 10 * std::log10(s / x.size() + 1e-20);
}

// Energy per pitch class over MIDI 48..83 (130..990 Hz), by Goertzel filters at each semitone.
std::array<double, 12> Chroma(const std::vector<double>& x, int sample_rate) {
  std::array<double, 12> chroma{};
  std::vector<double> windowed(x.size());
  for (size_t i = 0; i < x.size(); ++i)
    windowed[i] = x[i] * (0.5 - 0.5 * std::cos(2 * M_PI * i / x.size()));
  for (int midi = 48; midi < 84; ++midi) {
    const double hz = 440.0 * std::pow(2.0, (midi - 69) / 12.0);
    const double coeff = 2 * std::cos(2 * M_PI * hz / sample_rate);
    double s1 = 0, s2 = 0;
    for (double v : windowed) {
      const double s0 = v + coeff * s1 - s2;
      s2 = s1;
      s1 = s0;
    }
    chroma[midi % 12] += s1 * s1 + s2 * s2 - coeff * s1 * s2;
  }
  return chroma;
}

TEST(MusicSynthTest, SameSeedSameSamplesOtherSeedOtherSamples) {
  auto a = RenderMusic(SixBarPlan(11), 44100);
  auto b = RenderMusic(SixBarPlan(11), 44100);
  auto c = RenderMusic(SixBarPlan(12), 44100);
  ASSERT_TRUE(a.ok() && b.ok() && c.ok());
  EXPECT_EQ(a->interleaved, b->interleaved);
  EXPECT_NE(a->interleaved, c->interleaved);
}

TEST(MusicSynthTest, LengthAndPeakLevel) {
  const SongPlan plan = SixBarPlan(3);
  for (int rate : {44100, 48000}) {
    auto m = RenderMusic(plan, rate);
    ASSERT_TRUE(m.ok()) << m.status();
    EXPECT_EQ(m->frames(), std::llround(plan.duration_seconds() * rate));
    float peak = 0;
    for (float v : m->interleaved) peak = std::max(peak, std::abs(v));
    EXPECT_NEAR(peak, 0.891, 1e-3);           // -1 dBFS
    EXPECT_EQ(m->interleaved.front(), 0.0f);  // the fade-in starts at silence
  }
}

TEST(MusicSynthTest, LoudnessFollowsTheSectionEnergy) {
  for (uint64_t seed : {1, 2, 3}) {
    auto m = RenderMusic(SixBarPlan(seed), 44100);
    ASSERT_TRUE(m.ok());
    const double intro = RmsDb(Mono(*m, 0.1, 4.1));
    const double verse = RmsDb(Mono(*m, 4.1, 8.1));
    const double chorus = RmsDb(Mono(*m, 8.1, 12.1));
    EXPECT_GT(verse, intro + 3) << "seed " << seed;
    EXPECT_GT(chorus, verse + 1) << "seed " << seed;
  }
}

TEST(MusicSynthTest, PitchContentFollowsTheChords) {
  int bars = 0, matching = 0;
  for (uint64_t seed : {1, 2, 3, 4}) {
    const SongPlan plan = SixBarPlan(seed);
    auto m = RenderMusic(plan, 44100);
    ASSERT_TRUE(m.ok());
    for (int bar = 0; bar < plan.num_bars(); ++bar) {
      const double start = plan.BeatTime(bar * 4) + 0.05;
      const std::array<double, 12> chroma =
          Chroma(Mono(*m, start, start + plan.bar_seconds() - 0.1), 44100);
      double total = 0, chord = 0;
      for (double v : chroma) total += v;
      for (int pc : plan.chord_per_bar[bar].PitchClasses()) chord += chroma[pc];
      // 3 of 12 pitch classes hold most of the energy when the harmony is audible.
      ++bars;
      matching += chord / total > 0.5;
    }
  }
  EXPECT_GE(matching, 0.85 * bars) << matching << " of " << bars << " bars";
}

TEST(MusicSynthTest, RejectsBadRates) {
  EXPECT_EQ(RenderMusic(SixBarPlan(1), 100).status().code(), absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace bailando::corpus
