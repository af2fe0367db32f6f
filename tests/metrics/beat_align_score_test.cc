// Beat Align Score against hand-computed values and the original beat_align_score.py.
#include "core/metrics/beat_align_score.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "core/metrics/motion_beats.h"
#include "tests/metrics/metrics_reference.h"
#include "tests/support/status_matchers.h"
#include "tests/support/test_data.h"

namespace bailando::metrics {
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
}  // namespace bailando::metrics

namespace bailando::metrics {
namespace {

// The original utils/beat_align_score.py (calc_db + BA) on the reference clips of
// tests/data/metrics, with the seeded music beats stored in expected.json.
TEST(DanceBeatAlignScore, EqualsTheOriginalOnTheReferenceClips) {
  ASSERT_OK_AND_ASSIGN(const nlohmann::json expected,
                       testing::ReadTestJson("metrics/expected.json"));
  const nlohmann::json& cases = expected.at("bas");
  ASSERT_GE(cases.size(), 4u);
  Agreement agreement("Beat Align Score");
  for (const auto& [name, c] : cases.items()) {
    SCOPED_TRACE(name);
    ASSERT_OK_AND_ASSIGN(const NpyArray joints,
                         testing::ReadTestNpy("metrics/clips/" + name + ".npy"));
    const std::vector<float> j = joints.ToFloat();
    std::vector<float> beat60(c.at("beat60_length").get<size_t>(), 0.0f);
    for (int64_t b : c.at("beat60_frames").get<std::vector<int64_t>>()) beat60[b] = 1.0f;
    EXPECT_EQ(MotionBeats(j.data(), joints.shape[0]),
              c.at("motion_beats").get<std::vector<int64_t>>());
    const BeatAlignResult r = DanceBeatAlignScore(j.data(), joints.shape[0], beat60);
    ASSERT_TRUE(r.defined);
    EXPECT_EQ(r.music_beats, static_cast<int64_t>(c.at("music_beats").size()));
    EXPECT_LE(agreement.Add(r.score, c.at("bas").get<double>()), 1e-9) << r.score;
  }
}

}  // namespace
}  // namespace bailando::metrics
