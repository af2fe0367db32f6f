// Beat Align Score against hand-computed values.
#include "core/train/beat_align_score.h"

#include <gtest/gtest.h>

#include <cmath>

namespace bailando::train {
namespace {

TEST(BeatAlignScore, HandComputedCase) {
  // Music beats 10, 40, 100; motion beats 12, 39, 70: distances 2, 1, 30.
  BeatAlignResult r = BeatAlignScore({10, 40, 100}, {12, 39, 70});
  ASSERT_TRUE(r.defined);
  const double expected =
      (std::exp(-4.0 / 18.0) + std::exp(-1.0 / 18.0) + std::exp(-900.0 / 18.0)) / 3.0;
  EXPECT_NEAR(r.score, expected, 1e-12);
  EXPECT_NEAR(r.score, 0.5822, 1e-4);
  EXPECT_EQ(r.music_beats, 3);
  EXPECT_EQ(r.motion_beats, 3);
}

TEST(BeatAlignScore, PerfectAlignmentIsOne) {
  EXPECT_DOUBLE_EQ(BeatAlignScore({5, 65, 125}, {5, 30, 65, 125}).score, 1.0);
}

TEST(BeatAlignScore, EdgeCases) {
  EXPECT_FALSE(BeatAlignScore({}, {1, 2}).defined);
  BeatAlignResult none = BeatAlignScore({10, 20}, {});
  EXPECT_TRUE(none.defined);
  EXPECT_EQ(none.score, 0.0);
}

TEST(DanceBeatAlignScore, MusicBeatsAreCutToTheSpeedLength) {
  // A static dance has no motion beat; a music beat at the very last frame is not counted.
  const int64_t frames = 30;
  std::vector<float> joints(frames * 72, 0.0f);
  std::vector<float> beats(frames, 0.0f);
  beats[frames - 1] = 1;
  EXPECT_FALSE(DanceBeatAlignScore(joints.data(), frames, beats).defined);
  beats[10] = 1;
  BeatAlignResult r = DanceBeatAlignScore(joints.data(), frames, beats);
  EXPECT_TRUE(r.defined);
  EXPECT_EQ(r.music_beats, 1);
  EXPECT_EQ(r.score, 0.0);
}

}  // namespace
}  // namespace bailando::train
