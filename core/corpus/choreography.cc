// Phrase planning, key-pose assembly and the per-frame interpolation of the choreography.
#include "core/corpus/choreography.h"

#include <algorithm>
#include <cmath>

#include "core/corpus/random.h"

namespace bailando::corpus {
namespace {

// Move weights per energy tier (quiet, medium, loud), in enum order. Quiet sections favour moves
// that still travel (sway, step-touch, arm swing) over a bounce with relaxed arms, which at slow
// tempi barely moves.
constexpr double kLowerWeights[3][kNumLowerMoves] = {
    // bounce sway step  squat kick lunge turn
    {2.0, 3.0, 2.0, 0.0, 0.0, 0.0, 0.0},
    {2.0, 1.0, 3.0, 0.5, 1.5, 1.0, 0.5},
    {1.0, 0.0, 2.0, 2.0, 2.0, 1.5, 1.5},
};
constexpr double kUpperWeights[3][kNumUpperMoves] = {
    // relaxed swing raise clap punch twist roof
    {1.0, 3.0, 0.0, 1.0, 0.0, 1.5, 0.0},
    {0.5, 2.0, 1.5, 2.0, 1.0, 2.0, 0.5},
    {0.0, 1.0, 2.0, 1.0, 2.0, 0.5, 2.0},
};

// A move's amplitude grows linearly with the music's energy, from this fraction at energy 0 to 1
// at energy 1. High enough that the dancer keeps dancing in the quietest sections (every 2 s of
// every clip moves at more than 0.1 m/s, the frozen threshold of core/metrics): a model trained on
// the corpus should learn to keep moving. (Generator version 1 used 0.35; its quiet intros and
// breaks froze 2% of the 2 s windows.)
constexpr double kQuietAmplitude = 0.6;

int EnergyTier(double energy) { return energy < 0.4 ? 0 : (energy < 0.75 ? 1 : 2); }

DanceStyle DrawStyle(Random& rng) {
  DanceStyle style;
  style.amplitude_scale = rng.Uniform(0.85, 1.15);
  style.elbow_carriage_rad = DegToRad(rng.Uniform(10, 35));
  style.lean_rad = DegToRad(rng.Uniform(0, 8));
  style.ease_sharpness = rng.Uniform(2.0, 3.5);
  return style;
}

// Phrases tile the sections: 1 or 2 bars in 4/4 (4 or 8 beats), 2 or 4 bars in 3/4 (6 or 12 beats),
// and keep going past the clip's end until `beats_needed` beats have keys.
std::vector<PhrasePlan> PlanPhrases(const SongPlan& plan, int beats_needed, Random& rng) {
  std::vector<double> lower_bias(kNumLowerMoves), upper_bias(kNumUpperMoves);
  for (double& b : lower_bias) b = rng.Uniform(0.4, 1.6);  // each dancer has favourite moves
  for (double& b : upper_bias) b = rng.Uniform(0.4, 1.6);
  const int bpb = plan.beats_per_bar;
  const int short_bars = bpb == 3 ? 2 : 1;
  std::vector<PhrasePlan> phrases;
  int beat = 0;
  while (beat < beats_needed) {
    const int bar = beat / bpb;
    const Section& section = plan.sections[plan.SectionOfBar(bar)];
    const int section_end_bar = section.first_bar + section.num_bars;
    const int bars_left = section_end_bar > bar ? section_end_bar - bar : 2 * short_bars;
    int bars = rng.Bernoulli(0.5) ? 2 * short_bars : short_bars;
    if (bars > bars_left) bars = std::max(1, std::min(short_bars, bars_left));
    PhrasePlan p;
    p.first_beat = beat;
    p.num_beats = bars * bpb;
    p.energy = plan.EnergyAtBeat(beat);
    const int tier = EnergyTier(p.energy);
    std::vector<double> lw(kNumLowerMoves), uw(kNumUpperMoves);
    for (int m = 0; m < kNumLowerMoves; ++m) lw[m] = kLowerWeights[tier][m] * lower_bias[m];
    for (int m = 0; m < kNumUpperMoves; ++m) uw[m] = kUpperWeights[tier][m] * upper_bias[m];
    if (!phrases.empty()) {
      // No turn right after a turn; the same pair of moves twice in a row, and a still pair in a
      // quiet section, are redrawn (up to 8 times).
      lw[static_cast<int>(LowerMove::kTurn)] *=
          phrases.back().lower == LowerMove::kTurn ? 0.0 : 1.0;
    }
    for (int attempt = 0; attempt < 8; ++attempt) {
      p.lower = static_cast<LowerMove>(rng.WeightedIndex(lw));
      p.upper = static_cast<UpperMove>(rng.WeightedIndex(uw));
      const bool repeat =
          !phrases.empty() && p.lower == phrases.back().lower && p.upper == phrases.back().upper;
      // A small bounce with relaxed arms is the one pair that can fall below the frozen
      // threshold in a quiet section at a slow tempo.
      const bool too_still =
          tier == 0 && p.lower == LowerMove::kBounce && p.upper == UpperMove::kRelaxed;
      if (!repeat && !too_still) break;
    }
    p.mirror = rng.Bernoulli(0.5);
    p.variant = rng.UniformInt(0, 2);
    phrases.push_back(p);
    beat += p.num_beats;
  }
  return phrases;
}

// `p` with y = 0.
Eigen::Vector3d OnFloor(const Eigen::Vector3d& p) { return {p.x(), 0, p.z()}; }

struct BeatKey {
  SkeletonPose pose;  // absolute: base + move deltas, root in world (x, z), yaw with the heading
  SkeletonPose lift;  // for the transition to the next beat
};

std::vector<BeatKey> BuildKeys(const SongPlan& plan, const std::vector<PhrasePlan>& phrases,
                               const DanceStyle& style, Random& rng) {
  const SkeletonPose base = BasePosture(style.elbow_carriage_rad, style.lean_rad);
  std::vector<BeatKey> keys;
  double heading = 0;  // radians, accumulated by turns
  for (const PhrasePlan& p : phrases) {
    MoveParams params;
    params.num_beats = p.num_beats;
    params.beats_per_bar = plan.beats_per_bar;
    params.mirror = p.mirror;
    params.variant = p.variant;
    params.turn_direction = rng.Bernoulli(0.5) ? 1 : -1;
    for (int i = 0; i < p.num_beats; ++i) {
      const int beat = p.first_beat + i;
      const double accent = plan.IsDownbeat(beat) ? 1.15 : 1.0;
      params.amplitude.push_back(
          style.amplitude_scale *
          (kQuietAmplitude + (1 - kQuietAmplitude) * plan.EnergyAtBeat(beat)) * accent);
    }
    double heading_change = 0;
    const std::vector<MoveKey> lower = LowerMoveKeys(p.lower, params, &heading_change);
    const std::vector<MoveKey> upper = UpperMoveKeys(p.upper, params);
    const Eigen::Matrix3d facing = RotationY(heading);
    for (int i = 0; i < p.num_beats; ++i) {
      BeatKey key;
      key.pose = base;
      AddScaled(key.pose, lower[i].delta, 1.0);
      AddScaled(key.pose, upper[i].delta, 1.0);
      key.lift = lower[i].lift;
      AddScaled(key.lift, upper[i].lift, 1.0);
      // Moves give root offsets in the dancer's frame; the dancer faces +z rotated by the heading.
      key.pose.root_position = facing * OnFloor(key.pose.root_position);
      key.lift.root_position = facing * OnFloor(key.lift.root_position);
      key.pose.euler[kPelvis].y() += heading;
      keys.push_back(key);
    }
    heading += heading_change;
  }
  return keys;
}

double Ease(double phase, double sharpness) {
  const double rise = std::pow(phase, sharpness);
  return rise / (rise + std::pow(1.0 - phase, sharpness));
}

}  // namespace

std::array<Eigen::Vector3d, kNumJoints> PlaceOnFloor(SkeletonPose& pose) {
  pose.root_position.y() = 0;
  std::array<Eigen::Vector3d, kNumJoints> joints = ForwardKinematics(pose);
  double lowest = 1e9;
  for (int j : {kLeftAnkle, kRightAnkle, kLeftFoot, kRightFoot})
    lowest = std::min(lowest, joints[j].y() - SoleHeight(j));
  pose.root_position.y() = -lowest;
  for (Eigen::Vector3d& p : joints) p.y() -= lowest;
  return joints;
}

absl::StatusOr<Dance> Choreograph(const SongPlan& plan) {
  if (plan.num_music_frames < 1 || plan.sections.empty()) {
    return absl::InvalidArgumentError("song plan is empty");
  }
  Random rng(DeriveSeed(plan.seed, {0xDA9CE}));
  Dance dance;
  dance.style = DrawStyle(rng);
  dance.num_frames = plan.num_dance_frames();
  const double beat_s = plan.beat_seconds();
  const double last_frame_s = (dance.num_frames - 1) / kDanceFps;
  // Keys up to the beat after the last frame, so every frame has a key on both sides.
  const int beats_needed = std::max(
      2, static_cast<int>(std::floor((last_frame_s - plan.first_beat_seconds) / beat_s)) + 2);
  dance.phrases = PlanPhrases(plan, beats_needed, rng);
  const std::vector<BeatKey> keys = BuildKeys(plan, dance.phrases, dance.style, rng);

  dance.poses.resize(dance.num_frames);
  dance.positions.resize(static_cast<size_t>(dance.num_frames) * kNumJoints * 3);
  for (int f = 0; f < dance.num_frames; ++f) {
    const double beats = (f / kDanceFps - plan.first_beat_seconds) / beat_s;
    SkeletonPose pose;
    if (beats < 0) {
      pose = keys[0].pose;  // standing in the first pose until the music's first beat
    } else {
      const int b = static_cast<int>(std::floor(beats));
      const double phase = beats - b;
      const double s = Ease(phase, dance.style.ease_sharpness);
      pose = keys[b].pose;
      for (int j = 0; j < kNumJoints; ++j) {
        pose.euler[j] = pose.euler[j] * (1 - s) + keys[b + 1].pose.euler[j] * s;
      }
      pose.root_position = pose.root_position * (1 - s) + keys[b + 1].pose.root_position * s;
      const double bump = std::sin(M_PI * phase);
      AddScaled(pose, keys[b].lift, bump * bump);
    }
    pose = ClampToLimits(pose);
    const std::array<Eigen::Vector3d, kNumJoints> joints = PlaceOnFloor(pose);
    dance.poses[f] = pose;
    float* out = &dance.positions[static_cast<size_t>(f) * kNumJoints * 3];
    for (int j = 0; j < kNumJoints; ++j) {
      for (int c = 0; c < 3; ++c) out[3 * j + c] = static_cast<float>(joints[j][c]);
    }
  }
  return dance;
}

}  // namespace bailando::corpus
