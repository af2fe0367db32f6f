// Procedural choreography: plans phrases of 4 or 8 beats (2 or 4 bars in 3/4) over a SongPlan,
// picks a lower- and an upper-body move per phrase by the music's energy, and renders 60 fps world
// joint positions by easing between per-beat key poses, so that every joint comes to rest (a local
// minimum of speed, the motion beat of Bailando's reward) on the music's beats.
#pragma once

#include <vector>

#include "absl/status/statusor.h"
#include "core/corpus/dance_moves.h"
#include "core/corpus/skeleton.h"
#include "core/corpus/song_plan.h"

namespace bailando::corpus {

struct PhrasePlan {
  int first_beat = 0;
  int num_beats = 4;
  LowerMove lower = LowerMove::kBounce;
  UpperMove upper = UpperMove::kRelaxed;
  bool mirror = false;
  int variant = 0;
  double energy = 0.5;  // at the phrase's first beat
};

// The dancer's personality, drawn per clip.
struct DanceStyle {
  double amplitude_scale = 1.0;  // multiplies every move
  double elbow_carriage_rad = 0.3;
  double lean_rad = 0.05;  // forward lean of the torso
  // Easing between keys: s(phase) = phase^p / (phase^p + (1 - phase)^p). Speed is zero on the beats
  // for p > 1, and larger p rests longer around the beat and moves faster between, a sharper hit.
  // The curve is symmetric in time so that the smoothed speed's minimum stays on the beat.
  double ease_sharpness = 2.0;
};

struct Dance {
  int num_frames = 0;               // = SongPlan::num_dance_frames()
  std::vector<SkeletonPose> poses;  // per frame, within JointLimits; root height set by the floor
  std::vector<float> positions;     // (num_frames, 24, 3) float32, world metres, y up
  std::vector<PhrasePlan> phrases;
  DanceStyle style;
};

absl::StatusOr<Dance> Choreograph(const SongPlan& plan);

// Lifts or lowers a pose's root so the lowest foot sole touches the floor (y = 0); the bones keep
// their lengths because only the root moves. Returns the world joint positions.
std::array<Eigen::Vector3d, kNumJoints> PlaceOnFloor(SkeletonPose& pose);

}  // namespace bailando::corpus
