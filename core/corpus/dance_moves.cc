// Key poses of every move. Angles are written in degrees for the left side (see skeleton.cc for the
// signs); AddLimb mirrors them onto the right side. s = +1 / -1 alternates the side every beat.
#include "core/corpus/dance_moves.h"

#include <algorithm>
#include <cmath>

namespace bailando::corpus {
namespace {

Eigen::Vector3d Deg(double x, double y, double z) {
  return {DegToRad(x), DegToRad(y), DegToRad(z)};
}

// Adds a left-convention rotation (degrees) to the joint on `side` (+1 left, -1 right).
void AddLimb(SkeletonPose& pose, int left_joint, int side, double x, double y, double z) {
  if (side > 0) {
    pose.euler[left_joint] += Deg(x, y, z);
  } else {
    pose.euler[MirrorJoint(left_joint)] += Deg(x, -y, -z);
  }
}
void AddMid(SkeletonPose& pose, int joint, double x, double y, double z) {
  pose.euler[joint] += Deg(x, y, z);
}

// Leg length hip -> ankle at rest (metres), used to tilt the legs so the feet stay put while the
// pelvis shifts sideways.
double LegLength() { return BoneLength(kLeftKnee) + BoneLength(kLeftAnkle); }

// Shifts the pelvis sideways by dx metres while both feet stay where they were: the legs tilt by
// the same world angle, and a pelvis roll is cancelled at the hips.
void ShiftPelvisKeepFeet(SkeletonPose& pose, double dx, double pelvis_roll_deg) {
  pose.root_position.x() += dx;
  const double tilt = -std::asin(std::clamp(dx / LegLength(), -0.5, 0.5));
  pose.euler[kPelvis].z() += DegToRad(pelvis_roll_deg);
  for (int hip : {kLeftHip, kRightHip}) pose.euler[hip].z() += tilt - DegToRad(pelvis_roll_deg);
}

// A knee bend that keeps the shin-foot angle: hip flexes half, ankle dorsiflexes half.
void BendLeg(SkeletonPose& pose, int side, double knee_deg) {
  AddLimb(pose, kLeftHip, side, -0.5 * knee_deg, 0, 0);
  AddLimb(pose, kLeftKnee, side, knee_deg, 0, 0);
  AddLimb(pose, kLeftAnkle, side, -0.5 * knee_deg, 0, 0);
}

int SideOfBeat(int beat, bool mirror) { return ((beat % 2 == 0) != mirror) ? 1 : -1; }

// How far down a bouncing move is on beat i of a phrase: 4/4 alternates down-up; 3/4 goes
// down-up-half, so that the legs move on every beat of the bar.
double DownWeight(int i, int beats_per_bar) {
  if (beats_per_bar == 3) {
    static const double kWaltz[3] = {1.0, 0.0, 0.45};
    return kWaltz[i % 3];
  }
  return i % 2 == 0 ? 1.0 : 0.0;
}

// Which strong beat (count of down beats so far) beat i belongs to: alternates kicks and lunges.
int StrongBeatIndex(int i, int beats_per_bar) { return beats_per_bar == 3 ? i / 3 : i / 2; }

}  // namespace

const char* LowerMoveName(LowerMove move) {
  switch (move) {
    case LowerMove::kBounce:
      return "bounce";
    case LowerMove::kSway:
      return "sway";
    case LowerMove::kStepTouch:
      return "step_touch";
    case LowerMove::kSquat:
      return "squat";
    case LowerMove::kKick:
      return "kick";
    case LowerMove::kLunge:
      return "lunge";
    case LowerMove::kTurn:
      return "turn";
  }
  return "?";
}

const char* UpperMoveName(UpperMove move) {
  switch (move) {
    case UpperMove::kRelaxed:
      return "relaxed";
    case UpperMove::kArmSwing:
      return "arm_swing";
    case UpperMove::kArmRaise:
      return "arm_raise";
    case UpperMove::kClap:
      return "clap";
    case UpperMove::kPunch:
      return "punch";
    case UpperMove::kTwist:
      return "twist";
    case UpperMove::kRaiseTheRoof:
      return "raise_the_roof";
  }
  return "?";
}

void AddScaled(SkeletonPose& a, const SkeletonPose& b, double weight) {
  a.root_position += b.root_position * weight;
  for (int j = 0; j < kNumJoints; ++j) a.euler[j] += b.euler[j] * weight;
}

SkeletonPose BasePosture(double elbow_carriage_rad, double lean_rad) {
  SkeletonPose p;
  for (int side : {1, -1}) {
    BendLeg(p, side, 8);
    AddLimb(p, kLeftShoulder, side, -5, 0, -78);  // arms hang by the sides
    AddLimb(p, kLeftElbow, side, 0, -elbow_carriage_rad * 180.0 / M_PI, 0);
  }
  for (int spine : {kSpine1, kSpine2, kSpine3}) p.euler[spine].x() += lean_rad / 3;
  return p;
}

std::vector<MoveKey> LowerMoveKeys(LowerMove move, const MoveParams& params,
                                   double* heading_change) {
  *heading_change = 0;
  std::vector<MoveKey> keys(params.num_beats);
  for (int i = 0; i < params.num_beats; ++i) {
    const double a = params.amplitude[i];
    const int s = SideOfBeat(i, params.mirror);
    SkeletonPose& d = keys[i].delta;
    SkeletonPose& lift = keys[i].lift;
    const double w = DownWeight(i, params.beats_per_bar);
    const bool odd_strong = StrongBeatIndex(i, params.beats_per_bar) % 2 == 1;
    const int alternate_side = odd_strong != params.mirror ? -1 : 1;
    switch (move) {
      case LowerMove::kBounce:
        for (int side : {1, -1}) BendLeg(d, side, 22 * a * w);
        AddMid(d, kSpine1, 4 * a * w, 0, 0);
        AddMid(d, kPelvis, 0, 0, 2 * a * s);
        break;
      case LowerMove::kSway:
        // Hips sway over the supporting leg; the other knee softens; the upper body counter-bends.
        ShiftPelvisKeepFeet(d, s * 0.06 * a, -5 * a * s);
        BendLeg(d, -s, 18 * a);
        AddMid(d, kSpine1, 0, 0, 4 * a * s);
        AddMid(d, kSpine2, 0, 0, 3 * a * s);
        break;
      case LowerMove::kStepTouch: {
        // Weight on side s, the other foot touches beside it; the next supporting leg lifts
        // between the beats. Odd variants rock forward and back instead of side to side.
        if (params.variant % 2 == 1) {
          d.root_position.z() += s * 0.08 * a;
        } else {
          d.root_position.x() += s * 0.10 * a;
        }
        AddLimb(d, kLeftHip, -s, 0, 0,
                -4);  // the touching leg reaches in (left convention: inward)
        BendLeg(d, -s, 20 * a);
        AddLimb(d, kLeftAnkle, -s, 15 * a, 0, 0);  // toe touch
        BendLeg(d, s, 8 * a);
        AddLimb(lift, kLeftHip, -s, -25 * a, 0, 0);
        AddLimb(lift, kLeftKnee, -s, 45 * a, 0, 0);
        break;
      }
      case LowerMove::kSquat:
        // A wide stance throughout; deep on the strong beats, the torso leaning to balance.
        for (int side : {1, -1}) AddLimb(d, kLeftHip, side, 0, -10, 10);
        for (int side : {1, -1}) {
          AddLimb(d, kLeftHip, side, -60 * a * w, 0, 0);
          AddLimb(d, kLeftKnee, side, 100 * a * w, 0, 0);
          AddLimb(d, kLeftAnkle, side, -30 * a * w, 0, 0);
        }
        AddMid(d, kSpine1, 14 * a * w, 0, 0);
        AddMid(d, kSpine2, 8 * a * w, 0, 0);
        break;
      case LowerMove::kKick: {
        // The weak beat after each strong one kicks, alternating legs; the others land with bent
        // knees.
        if (w > 0) {
          for (int side : {1, -1}) BendLeg(d, side, 18 * a * w);
        } else {
          const int kicker = alternate_side;
          AddLimb(d, kLeftHip, kicker, -70 * a, 0, 0);
          AddLimb(d, kLeftKnee, kicker, 10, 0, 0);
          AddLimb(d, kLeftAnkle, kicker, 20 * a, 0, 0);
          BendLeg(d, -kicker, 10 * a);
          AddMid(d, kSpine1, -5 * a, 0, 0);
        }
        break;
      }
      case LowerMove::kLunge: {
        // Strong beats: lunge (alternating legs), to the side or, in odd variants, forward;
        // weak beats: back to the centre.
        if (w == 1.0 && params.variant % 2 == 1) {
          const int leg = alternate_side;
          d.root_position.z() += 0.14 * a;
          AddLimb(d, kLeftHip, leg, -55 * a, 0, 0);
          AddLimb(d, kLeftKnee, leg, 75 * a, 0, 0);
          AddLimb(d, kLeftAnkle, leg, -20 * a, 0, 0);
          AddLimb(d, kLeftHip, -leg, 20 * a, 0, 0);  // the back leg extends behind
          AddLimb(d, kLeftKnee, -leg, 10 * a, 0, 0);
          AddMid(d, kSpine1, 5 * a, 0, 0);
        } else if (w == 1.0) {
          const int lunge_side = alternate_side;
          d.root_position.x() += lunge_side * 0.16 * a;
          AddLimb(d, kLeftHip, lunge_side, -40 * a, 0, 12 * a);
          AddLimb(d, kLeftKnee, lunge_side, 70 * a, 0, 0);
          AddLimb(d, kLeftAnkle, lunge_side, -25 * a, 0, 0);
          AddLimb(d, kLeftHip, -lunge_side, 0, 0, 18 * a);
          AddMid(d, kSpine1, 8 * a, 0, -6 * a * lunge_side);
        } else {
          for (int side : {1, -1}) BendLeg(d, side, (10 + 10 * w) * a);
        }
        break;
      }
      case LowerMove::kTurn: {
        // A full turn in steps of one bar's beats, then bounces; knees dip on every beat.
        const int turn_beats = params.beats_per_bar;
        const double step = 2.0 * M_PI / turn_beats * params.turn_direction;
        d.euler[kPelvis].y() += step * std::min(i, turn_beats);
        for (int side : {1, -1}) BendLeg(d, side, (6 + 14 * w) * a);
        break;
      }
    }
  }
  if (move == LowerMove::kTurn) *heading_change = 2.0 * M_PI * params.turn_direction;
  return keys;
}

std::vector<MoveKey> UpperMoveKeys(UpperMove move, const MoveParams& params) {
  std::vector<MoveKey> keys(params.num_beats);
  for (int i = 0; i < params.num_beats; ++i) {
    const double a = params.amplitude[i];
    const int s = SideOfBeat(i, params.mirror);
    const bool even = i % 2 == 0;
    SkeletonPose& d = keys[i].delta;
    // A nod on the strong beats, shared by every upper-body move.
    if (even) AddMid(d, kNeck, 7 * a, 0, 0);
    switch (move) {
      case UpperMove::kRelaxed:
        AddLimb(d, kLeftShoulder, s, -12 * a, 0, 0);
        AddLimb(d, kLeftShoulder, -s, 10 * a, 0, 0);
        AddLimb(d, kLeftElbow, s, 0, -12 * a, 0);
        break;
      case UpperMove::kArmSwing:
        AddLimb(d, kLeftShoulder, s, -45 * a, 0, 5 * a);
        AddLimb(d, kLeftShoulder, -s, 35 * a, 0, 0);
        AddLimb(d, kLeftElbow, s, 0, -30 * a, 0);
        AddMid(d, kSpine2, 0, -6 * a * s, 0);
        break;
      case UpperMove::kArmRaise:
        if (params.variant % 3 == 0) {  // alternate arms overhead
          AddLimb(d, kLeftShoulder, s, -10 * a, 0, 150 * a);
          AddLimb(d, kLeftElbow, s, 0, 15, 0);
          AddMid(d, kSpine2, 0, 0, -5 * a * s);
        } else if (params.variant % 3 == 1) {  // both up, both down
          if (even) {
            for (int side : {1, -1}) {
              AddLimb(d, kLeftShoulder, side, -10 * a, 0, 140 * a);
              AddLimb(d, kLeftElbow, side, 0, 15, 0);
            }
            AddMid(d, kSpine3, -6 * a, 0, 0);
          } else {
            for (int side : {1, -1}) AddLimb(d, kLeftElbow, side, 0, -40 * a, 0);
          }
        } else {  // out to the sides, then down
          if (even) {
            for (int side : {1, -1}) AddLimb(d, kLeftShoulder, side, 0, 0, 78 * a);
          } else {
            for (int side : {1, -1}) AddLimb(d, kLeftShoulder, side, -20 * a, 0, 10 * a);
          }
        }
        break;
      case UpperMove::kClap:
        // Hands meet in front on the strong beats and open on the others.
        for (int side : {1, -1}) {
          if (even) {
            AddLimb(d, kLeftShoulder, side, -50 * a, -30 * a, 0);
            AddLimb(d, kLeftElbow, side, 0, -45 * a, 0);
          } else {
            AddLimb(d, kLeftShoulder, side, -15 * a, 0, 45 * a);
            AddLimb(d, kLeftElbow, side, 0, -15 * a, 0);
          }
        }
        break;
      case UpperMove::kPunch:
        AddLimb(d, kLeftShoulder, s, -85 * a, -10 * a, 0);
        AddLimb(d, kLeftElbow, s, 0, 12, 0);  // straighten the base carriage
        AddLimb(d, kLeftShoulder, -s, 25 * a, 0, 0);
        AddLimb(d, kLeftElbow, -s, 0, -80 * a, 0);
        AddMid(d, kSpine2, 0, 10 * a * s, 0);
        AddMid(d, kSpine3, 0, 6 * a * s, 0);
        break;
      case UpperMove::kTwist:
        for (int spine : {kSpine1, kSpine2, kSpine3}) AddMid(d, spine, 0, 10 * a * s, 0);
        AddMid(d, kNeck, 0, -15 * a * s, 0);  // the eyes stay roughly to the front
        AddLimb(d, kLeftShoulder, s, 30 * a, 0, 20 * a);
        AddLimb(d, kLeftShoulder, -s, -30 * a, 0, 20 * a);
        for (int side : {1, -1}) AddLimb(d, kLeftElbow, side, 0, -25 * a, 0);
        break;
      case UpperMove::kRaiseTheRoof:
        // Upper arms level with the shoulders, hands up, pushing higher on the weak beats. With
        // the arm raised sideways, shoulder x twists it about its own axis, which turns the
        // elbow's forward bend into an upward one.
        for (int side : {1, -1}) {
          AddLimb(d, kLeftShoulder, side, -85 * a, 0, even ? 78 * a : 105 * a);
          AddLimb(d, kLeftElbow, side, 0, even ? -90 * a : -45 * a, 0);
        }
        break;
    }
  }
  return keys;
}

}  // namespace bailando::corpus
