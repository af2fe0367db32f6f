// The procedural choreography: skeleton validity over time, floor contact, joint limits, motion
// accents on the beats (Bailando's motion-beat definition), energy, and move variety.
#include "core/corpus/choreography.h"

#include <cmath>
#include <set>

#include "core/corpus/corpus_writer.h"
#include "core/corpus/random.h"
#include "core/metrics/collapse_metrics.h"
#include "core/motion/rest_skeleton.h"
#include "gtest/gtest.h"

namespace bailando::corpus {
namespace {

struct Case {
  SongPlan plan;
  Dance dance;
};

const std::vector<Case>& Cases() {
  static const std::vector<Case> cases = [] {
    std::vector<Case> c;
    for (uint64_t i = 0; i < 12; ++i) {
      auto plan = PlanSong(DeriveSeed(2024, {i}), PlanOptions());
      auto dance = Choreograph(*plan);
      c.push_back({*plan, *dance});
    }
    return c;
  }();
  return cases;
}

Eigen::Vector3d Joint(const Dance& d, int frame, int joint) {
  const float* p = &d.positions[(static_cast<size_t>(frame) * kNumJoints + joint) * 3];
  return {p[0], p[1], p[2]};
}

// Bailando's motion beats: mean joint speed (per frame), Gaussian-smoothed with sigma 5 frames
// (scipy.ndimage defaults: truncate 4, mirror-reflect edges), strict local minima.
std::vector<int> MotionBeats(const Dance& d) {
  const int n = d.num_frames - 1;
  std::vector<double> speed(n);
  for (int f = 0; f < n; ++f) {
    double s = 0;
    for (int j = 0; j < kNumJoints; ++j) s += (Joint(d, f + 1, j) - Joint(d, f, j)).norm();
    speed[f] = s / kNumJoints;
  }
  const double sigma = 5;
  const int radius = static_cast<int>(4 * sigma + 0.5);
  std::vector<double> kernel(2 * radius + 1);
  double sum = 0;
  for (int k = -radius; k <= radius; ++k)
    sum += kernel[k + radius] = std::exp(-0.5 * k * k / (sigma * sigma));
  std::vector<double> smooth(n, 0.0);
  for (int f = 0; f < n; ++f) {
    for (int k = -radius; k <= radius; ++k) {
      int i = f + k;
      if (i < 0) i = -i - 1;
      if (i >= n) i = 2 * n - i - 1;
      smooth[f] += speed[i] * kernel[k + radius] / sum;
    }
  }
  std::vector<int> minima;
  for (int f = 1; f + 1 < n; ++f) {
    if (smooth[f] < smooth[f - 1] && smooth[f] < smooth[f + 1]) minima.push_back(f);
  }
  return minima;
}

// Fraction of the beats (given in seconds, from the second beat on) that have a motion beat
// within `tolerance` frames.
double FractionOfBeatsWithAccent(const Dance& d, const std::vector<double>& beat_seconds,
                                 int tolerance) {
  const std::vector<int> minima = MotionBeats(d);
  int hit = 0, total = 0;
  for (size_t b = 1; b < beat_seconds.size(); ++b) {
    const double frame = beat_seconds[b] * kDanceFps;
    if (frame > d.num_frames - 30) break;  // the smoothing edge at the end
    ++total;
    for (int m : minima) {
      if (std::abs(m - frame) <= tolerance) {
        ++hit;
        break;
      }
    }
  }
  return total ? static_cast<double>(hit) / total : 0.0;
}

TEST(ChoreographyTest, BonesKeepTheirLengthInEveryFrame) {
  for (const Case& c : Cases()) {
    ASSERT_EQ(c.dance.num_frames, c.plan.num_dance_frames());
    ASSERT_EQ(c.dance.positions.size(), static_cast<size_t>(c.dance.num_frames) * kNumJoints * 3);
    double worst = 0;
    for (int f = 0; f < c.dance.num_frames; ++f) {
      for (int j = 1; j < kNumJoints; ++j) {
        const double length = motion::BoneLength(&c.dance.positions[f * kPoseChannels], j);
        worst = std::max(worst, std::abs(length - BoneLength(j)));
      }
    }
    EXPECT_LT(worst, 1e-5) << "seed " << c.plan.seed;
  }
}

TEST(ChoreographyTest, FeetStayOnTheFloorAndThePelvisAtARealisticHeight) {
  for (const Case& c : Cases()) {
    double lowest_foot = 1e9, root_sum = 0, root_min = 1e9, root_max = -1e9;
    for (int f = 0; f < c.dance.num_frames; ++f) {
      for (int j : {kLeftAnkle, kRightAnkle, kLeftFoot, kRightFoot}) {
        lowest_foot = std::min(lowest_foot, Joint(c.dance, f, j).y());
      }
      const double root = Joint(c.dance, f, kPelvis).y();
      root_sum += root;
      root_min = std::min(root_min, root);
      root_max = std::max(root_max, root);
      // Nothing goes through the floor, hands included.
      for (int j = 0; j < kNumJoints; ++j)
        ASSERT_GT(Joint(c.dance, f, j).y(), -0.005) << "frame " << f << " joint " << j;
    }
    EXPECT_GE(lowest_foot, SoleHeight(kLeftFoot) - 1e-5);
    EXPECT_NEAR(root_sum / c.dance.num_frames, 0.9, 0.06);
    EXPECT_GT(root_min, 0.45);  // the deepest squat
    EXPECT_LT(root_max, 0.95);  // no jumps: one foot is always down
  }
}

TEST(ChoreographyTest, PosesRespectTheJointLimits) {
  for (const Case& c : Cases()) {
    for (int f = 0; f < c.dance.num_frames; ++f)
      ASSERT_TRUE(WithinLimits(c.dance.poses[f])) << "frame " << f;
    // Independently of the angle bookkeeping: knees and elbows never fold beyond 155 degrees.
    for (int f = 0; f < c.dance.num_frames; f += 7) {
      for (auto [a, b, cj] : {std::array<int, 3>{kLeftHip, kLeftKnee, kLeftAnkle},
                              {kRightHip, kRightKnee, kRightAnkle},
                              {kLeftShoulder, kLeftElbow, kLeftWrist},
                              {kRightShoulder, kRightElbow, kRightWrist}}) {
        const Eigen::Vector3d u = Joint(c.dance, f, a) - Joint(c.dance, f, b);
        const Eigen::Vector3d v = Joint(c.dance, f, cj) - Joint(c.dance, f, b);
        const double inner = std::acos(std::clamp(u.dot(v) / (u.norm() * v.norm()), -1.0, 1.0));
        EXPECT_GT(inner, DegToRad(25)) << "frame " << f;
      }
    }
  }
}

TEST(ChoreographyTest, MotionBeatsFallOnTheMusicBeats) {
  for (const Case& c : Cases()) {
    std::vector<double> beats, off_beats;
    for (int b = 0; b < c.plan.num_beats(); ++b) {
      beats.push_back(c.plan.BeatTime(b));
      off_beats.push_back(c.plan.BeatTime(b) + 0.5 * c.plan.beat_seconds());
    }
    const double on = FractionOfBeatsWithAccent(c.dance, beats, 3);
    const double off = FractionOfBeatsWithAccent(c.dance, off_beats, 3);
    EXPECT_GE(on, 0.9) << "seed " << c.plan.seed << " bpm " << c.plan.bpm;
    // The same measure between the beats finds almost nothing: the accents are on the beats.
    EXPECT_LE(off, 0.2) << "seed " << c.plan.seed;
  }
}

TEST(ChoreographyTest, MovementGrowsWithTheMusicsEnergy) {
  double quiet = 0, loud = 0;
  int quiet_frames = 0, loud_frames = 0;
  for (const Case& c : Cases()) {
    for (int f = 0; f + 1 < c.dance.num_frames; ++f) {
      const double t = f / kDanceFps;
      if (t < c.plan.first_beat_seconds) continue;
      const int beat = static_cast<int>((t - c.plan.first_beat_seconds) / c.plan.beat_seconds());
      if (beat >= c.plan.num_beats()) break;
      double speed = 0;
      for (int j = 0; j < kNumJoints; ++j)
        speed += (Joint(c.dance, f + 1, j) - Joint(c.dance, f, j)).norm();
      const double e = c.plan.EnergyAtBeat(beat);
      if (e < 0.35) quiet += speed, ++quiet_frames;
      if (e > 0.8) loud += speed, ++loud_frames;
    }
  }
  ASSERT_GT(quiet_frames, 0);
  ASSERT_GT(loud_frames, 0);
  // About 1.57x with generator version 2 (version 1: ~2x; quiet sections now keep dancing).
  EXPECT_GT(loud / loud_frames, 1.4 * quiet / quiet_frames);
}

TEST(ChoreographyTest, TheDancerKeepsDancingInQuietSections) {
  // The frozen measure of core/metrics (2 s windows slower than 0.1 m/s) on 100 dances, the
  // held-out tempo bands included: the corpus teaches a model to keep moving.
  int64_t windows = 0, frozen = 0;
  double slowest = 1e9;
  for (uint64_t i = 0; i < 100; ++i) {
    PlanOptions options;
    if (i % 2 == 1) options.bpm_bands = HeldoutTempoBands();
    auto plan = PlanSong(DeriveSeed(77, {i}), options);
    ASSERT_TRUE(plan.ok()) << plan.status();
    auto dance = Choreograph(*plan);
    ASSERT_TRUE(dance.ok()) << dance.status();
    const auto counts = metrics::CountFrozenWindows(dance->positions, dance->num_frames);
    windows += counts.windows;
    frozen += counts.frozen;
    for (double v : metrics::WindowMeanSpeeds(dance->positions, dance->num_frames))
      slowest = std::min(slowest, v);
  }
  EXPECT_EQ(frozen, 0) << "of " << windows << " windows";
  EXPECT_GT(slowest, metrics::kFrozenSpeed);
}

TEST(ChoreographyTest, EveryMoveAppearsAndPhrasesTileTheBeats) {
  std::set<LowerMove> lower;
  std::set<UpperMove> upper;
  for (const Case& c : Cases()) {
    int beat = 0;
    for (const PhrasePlan& p : c.dance.phrases) {
      EXPECT_EQ(p.first_beat, beat);
      const int bpb = c.plan.beats_per_bar;
      EXPECT_TRUE(p.num_beats == bpb || p.num_beats == 2 * bpb || (bpb == 3 && p.num_beats == 12))
          << p.num_beats << " beats in " << c.plan.meter();
      EXPECT_EQ(p.first_beat % bpb, 0);  // phrases start on downbeats
      beat += p.num_beats;
      lower.insert(p.lower);
      upper.insert(p.upper);
    }
    EXPECT_GT(beat, c.plan.num_beats());
  }
  EXPECT_EQ(lower.size(), static_cast<size_t>(kNumLowerMoves));
  EXPECT_EQ(upper.size(), static_cast<size_t>(kNumUpperMoves));
}

TEST(ChoreographyTest, SameSeedSameDance) {
  const Case& c = Cases()[0];
  auto again = Choreograph(c.plan);
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(again->positions, c.dance.positions);
  EXPECT_NE(Cases()[1].dance.positions, c.dance.positions);
}

}  // namespace
}  // namespace bailando::corpus
