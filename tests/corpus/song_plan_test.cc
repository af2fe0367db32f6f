// Song plans: tempo bands, meters, lengths, sections and the beat grid.
#include "core/corpus/song_plan.h"

#include <cmath>
#include <set>

#include "core/corpus/corpus_writer.h"
#include "core/corpus/random.h"
#include "gtest/gtest.h"

namespace bailando::corpus {
namespace {

std::vector<SongPlan> Plans(int n, const PlanOptions& options, uint64_t tag) {
  std::vector<SongPlan> plans;
  for (int i = 0; i < n; ++i) {
    auto plan = PlanSong(DeriveSeed(tag, {static_cast<uint64_t>(i)}), options);
    EXPECT_TRUE(plan.ok()) << plan.status();
    plans.push_back(*plan);
  }
  return plans;
}

TEST(SongPlanTest, LengthsAlignTheFeatureFramesWithTheDanceFrames) {
  PlanOptions options;
  for (const SongPlan& p : Plans(40, options, 1)) {
    EXPECT_GE(p.duration_seconds(), options.min_seconds - 0.2);
    EXPECT_LE(p.duration_seconds(), options.max_seconds + 0.2);
    EXPECT_EQ(p.num_dance_frames(), 8 * p.num_music_frames);
    // T = 1 + floor(N / 512) at 3840 Hz gives num_music_frames, with 0.1 frame of margin either
    // way.
    const double samples_3840 = p.duration_seconds() * 3840;
    EXPECT_EQ(1 + static_cast<int>(std::floor(samples_3840 / 512)), p.num_music_frames);
    EXPECT_GT(samples_3840 - 512 * (p.num_music_frames - 1), 0.85 * 512);
    // Beats lie inside the clip and the next one would not.
    ASSERT_GT(p.num_beats(), 8);
    EXPECT_LT(p.BeatTime(p.num_beats() - 1), p.duration_seconds());
    EXPECT_GE(p.BeatTime(p.num_beats()), p.duration_seconds());
  }
}

TEST(SongPlanTest, SectionsTileTheBarsAndEnergyFollowsTheirKind) {
  for (const SongPlan& p : Plans(40, PlanOptions(), 2)) {
    ASSERT_FALSE(p.sections.empty());
    EXPECT_EQ(p.sections[0].kind, SectionKind::kIntro);
    int bar = 0;
    for (const Section& s : p.sections) {
      EXPECT_EQ(s.first_bar, bar);
      EXPECT_GT(s.num_bars, 0);
      bar += s.num_bars;
      if (s.kind == SectionKind::kChorus) {
        EXPECT_GE(s.energy, 0.8);
      }
      if (s.kind == SectionKind::kIntro || s.kind == SectionKind::kBreak) {
        EXPECT_LE(s.energy, 0.35);
      }
    }
    EXPECT_EQ(bar, p.num_bars());
    EXPECT_GE(p.BarOfBeat(p.num_beats() - 1), p.num_bars() - 1);
  }
}

TEST(SongPlanTest, TemposAndMetersCoverTheRequestedRange) {
  PlanOptions options;
  const std::vector<SongPlan> plans = Plans(60, options, 3);
  int three_four = 0;
  std::set<int> tempo_bins;  // 10-BPM bins hit
  std::set<SectionKind> kinds;
  for (const SongPlan& p : plans) {
    EXPECT_GE(p.bpm, 80);
    EXPECT_LT(p.bpm, 160);
    three_four += p.beats_per_bar == 3;
    tempo_bins.insert(static_cast<int>(p.bpm / 10));
    for (const Section& s : p.sections) kinds.insert(s.kind);
  }
  EXPECT_GE(three_four, 6);  // ~25 % of 60
  EXPECT_LE(three_four, 26);
  EXPECT_EQ(tempo_bins.size(), 8u);  // every bin of 80..160
  EXPECT_EQ(kinds.size(), 6u);
}

TEST(SongPlanTest, HeldOutTempoBandsAreDisjointFromTraining) {
  PlanOptions train, heldout;
  train.bpm_bands = TrainTempoBands();
  heldout.bpm_bands = HeldoutTempoBands();
  auto in = [](double bpm, const std::vector<std::pair<double, double>>& bands) {
    for (const auto& [lo, hi] : bands) {
      if (bpm >= lo && bpm < hi) return true;
    }
    return false;
  };
  for (const SongPlan& p : Plans(40, train, 4)) {
    EXPECT_TRUE(in(p.bpm, TrainTempoBands())) << p.bpm;
    EXPECT_FALSE(in(p.bpm, HeldoutTempoBands())) << p.bpm;
  }
  for (const SongPlan& p : Plans(20, heldout, 5))
    EXPECT_TRUE(in(p.bpm, HeldoutTempoBands())) << p.bpm;
}

TEST(SongPlanTest, SameSeedSamePlanAndBadOptionsAreRejected) {
  auto a = PlanSong(77, PlanOptions());
  auto b = PlanSong(77, PlanOptions());
  auto c = PlanSong(78, PlanOptions());
  ASSERT_TRUE(a.ok() && b.ok() && c.ok());
  EXPECT_EQ(a->bpm, b->bpm);
  EXPECT_EQ(a->num_music_frames, b->num_music_frames);
  EXPECT_EQ(a->chord_per_bar.size(), b->chord_per_bar.size());
  EXPECT_TRUE(a->bpm != c->bpm || a->num_music_frames != c->num_music_frames);

  PlanOptions bad;
  bad.min_seconds = 30;
  bad.max_seconds = 20;
  EXPECT_EQ(PlanSong(1, bad).status().code(), absl::StatusCode::kInvalidArgument);
  bad = PlanOptions();
  bad.bpm_bands = {{120, 110}};
  EXPECT_EQ(PlanSong(1, bad).status().code(), absl::StatusCode::kInvalidArgument);
}

TEST(SongPlanTest, ChordsSpellTheirTriads) {
  EXPECT_EQ((Chord{9, ChordQuality::kMinor}.PitchClasses()), (std::vector<int>{9, 0, 4}));
  EXPECT_EQ((Chord{7, ChordQuality::kDominant7}.PitchClasses()), (std::vector<int>{7, 11, 2, 5}));
  EXPECT_EQ((Chord{9, ChordQuality::kMinor}.Name()), "Am");
}

}  // namespace
}  // namespace bailando::corpus
