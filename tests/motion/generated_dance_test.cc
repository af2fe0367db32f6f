// The motion library on real generated dances: the demo model's greedy dances to the reference
// clips (tests/data/audio) through inverse kinematics on the model's rest skeleton. Forward
// kinematics of the rotations must give back the joints (mean <= 10 mm, 99th percentile <= 30 mm
// over all joints and frames), and the rotations must not pop (turn over 30 degrees in 1/60 s)
// where the joints themselves do not: a frame whose rotations pop must have a bone that turns by
// over 15 degrees in that frame in the joints too (the VQ-VAE decode's last frame does).
// Prints the figures (docs/motion.md quotes them).
#include <algorithm>
#include <cmath>
#include <cstdio>

#include "absl/strings/str_cat.h"
#include "core/audio/music_features.h"
#include "core/common/smpl_skeleton.h"
#include "core/common/status_macros.h"
#include "core/corpus/music_synth.h"
#include "core/corpus/song_plan.h"
#include "core/generation/dance_model.h"
#include "core/motion/continuity.h"
#include "core/motion/kinematics.h"
#include "gtest/gtest.h"
#include "tests/support/status_matchers.h"
#include "tests/support/test_data.h"

namespace bailando::motion {
namespace {

// The largest turn (degrees) of any bone's direction between frames f - 1 and f of the joints.
double LargestBoneTurn(const std::vector<float>& joints, int64_t f) {
  double worst = 0;
  for (int j = 1; j < kNumJoints; ++j) {
    double dot = 0, na = 0, nb = 0;
    for (int c = 0; c < 3; ++c) {
      const double a = joints[((f - 1) * kNumJoints + j) * 3 + c] -
                       joints[((f - 1) * kNumJoints + kSmplParents[j]) * 3 + c];
      const double b =
          joints[(f * kNumJoints + j) * 3 + c] - joints[(f * kNumJoints + kSmplParents[j]) * 3 + c];
      dot += a * b, na += a * a, nb += b * b;
    }
    worst = std::max(worst, RadToDeg(std::acos(std::clamp(dot / std::sqrt(na * nb), -1.0, 1.0))));
  }
  return worst;
}

// Frames where some local rotation turns by more than 30 degrees although no bone of the joints
// turns by more than 15: pops the inverse kinematics made.
int64_t PopsNotInTheJoints(const MotionFrames& motion, const std::vector<float>& joints) {
  int64_t pops = 0;
  for (int64_t f = 1; f < motion.num_frames; ++f) {
    double turn = 0;
    for (int j = 0; j < kNumJoints; ++j) {
      turn = std::max(turn,
                      RotationAngleDegrees(&motion.local_rotations[((f - 1) * kNumJoints + j) * 4],
                                           &motion.local_rotations[(f * kNumJoints + j) * 4]));
    }
    if (turn > 30.0 && LargestBoneTurn(joints, f) <= 15.0) ++pops;
  }
  return pops;
}

void Report(const std::string& name, const PositionError& error, const RotationJumps& jumps,
            int64_t frames) {
  std::printf(
      "motion-quality %-28s frames %5lld  FK(IK(joints)) error mean %5.2f mm  p99 %6.2f mm  max "
      "%6.2f mm  largest turn %5.1f deg/frame (%s, frame %lld)  pops %lld\n",
      name.c_str(), static_cast<long long>(frames), error.mean_mm, error.p99_mm, error.max_mm,
      jumps.max_degrees, kSmplJointNames[jumps.worst_joint],
      static_cast<long long>(jumps.worst_frame), static_cast<long long>(jumps.pops));
}

TEST(GeneratedDanceTest, DemoModelDancesRoundTripThroughRotations) {
  ASSERT_OK_AND_ASSIGN(std::shared_ptr<DanceModel> model,
                       DanceModel::Load(std::string(BAILANDO_SOURCE_DIR) + "/models/demo"));
  const RestSkeleton& skeleton = model->info().rest_skeleton;
  std::vector<float> all_joints, all_fk;
  int64_t all_pops = 0;
  for (const char* clip : {"synth120.flac", "media_threat_80s_8s.flac", "clicks_sparse_3840.wav"}) {
    ASSERT_OK_AND_ASSIGN(
        const MusicFeatures music,
        ExtractFeaturesFromFile(testing::TestDataPath(std::string("audio/") + clip),
                                FeatureProfile::k7_5Fps));
    const std::vector<float> features(music.features.begin(), music.features.end());
    ASSERT_OK_AND_ASSIGN(const DanceCodes codes,
                         model->Generate(features, music.num_frames, SessionOptions{}));
    ASSERT_OK_AND_ASSIGN(const std::vector<float> joints, model->DecodeJoints(codes));
    const int64_t frames = static_cast<int64_t>(joints.size()) / kPoseChannels;
    InverseKinematics ik(skeleton);
    ASSERT_OK_AND_ASSIGN(const MotionFrames motion, ik.Convert(joints, frames));
    const std::vector<float> fk = ForwardKinematics(skeleton, motion);
    const RotationJumps jumps = MeasureRotationJumps(motion);
    Report(std::string("demo/") + clip, MeasurePositionError(fk, joints), jumps, frames);
    all_joints.insert(all_joints.end(), joints.begin(), joints.end());
    all_fk.insert(all_fk.end(), fk.begin(), fk.end());
    all_pops += PopsNotInTheJoints(motion, joints);
  }
  const PositionError error = MeasurePositionError(all_fk, all_joints);
  Report("demo/all three clips", error, {},
         static_cast<int64_t>(all_joints.size()) / kPoseChannels);
  std::printf("motion-quality demo: pops the joints do not have: %lld\n",
              static_cast<long long>(all_pops));
  EXPECT_LE(error.mean_mm, 10.0);
  EXPECT_LE(error.p99_mm, 30.0);
  EXPECT_EQ(all_pops, 0);
}

// Windows of the demo model's dances to real songs the project did not tune to, where the
// previous inverse kinematics popped (tests/data/motion_pops/README.md: the songs, modes and
// command): converted whole and in chunks, no local rotation may turn further than the joints
// allow (continuity.h), and the forward kinematics must stay close to the joints.
TEST(GeneratedDanceTest, StoredPopsOfRealSongsAreGone) {
  for (const char* name : {"awakening_exact_spine3.npy", "awakening_live_spine3.npy",
                           "introzik_sampled3_wrist.npy", "mainzik_sampled2_pelvis.npy"}) {
    ASSERT_OK_AND_ASSIGN(const NpyArray array,
                         testing::ReadTestNpy(std::string("motion_pops/") + name));
    const std::vector<float> joints = array.ToFloat();
    const int64_t frames = array.shape[0];
    ASSERT_OK_AND_ASSIGN(const RestSkeleton skeleton, EstimateRestSkeleton(joints, frames));
    InverseKinematics whole(skeleton);
    ASSERT_OK_AND_ASSIGN(const MotionFrames motion, whole.Convert(joints, frames));
    const std::array<JointContinuity, kNumJoints> continuity = MeasureContinuity(motion, joints);
    for (int j = 0; j < kNumJoints; ++j) {
      EXPECT_EQ(continuity[j].frames_beyond_allowance, 0)
          << name << ": " << kSmplJointNames[j] << " turns " << continuity[j].max_turn_degrees
          << " degrees at frame " << continuity[j].max_turn_frame << " (its bones turned "
          << continuity[j].bone_turn_at_max << ")";
    }
    const PositionError error = MeasurePositionError(ForwardKinematics(skeleton, motion), joints);
    Report(std::string("motion_pops/") + name, error, MeasureRotationJumps(motion), frames);
    // These are the worst windows of those dances (the generated body folds, its hips cross):
    // where a rotation would have popped it now follows at the allowed rate, and the joints run
    // ahead of it for a few frames (docs/motion.md, "Continuity": the windows' p99 is 70-171 mm,
    // 57-171 mm before the continuity rules).
    // The bound catches a converter that stops following the joints at all.
    EXPECT_LE(error.p99_mm, 250.0) << name;
    // Streaming carries what continuity needs: chunks of 8 frames (a live stream's) give the
    // whole-clip result bit for bit.
    InverseKinematics chunked(skeleton);
    std::vector<float> streamed;
    for (int64_t f = 0; f < frames; f += 8) {
      const int64_t n = std::min<int64_t>(8, frames - f);
      ASSERT_OK_AND_ASSIGN(
          const MotionFrames part,
          chunked.Convert(absl::MakeConstSpan(joints).subspan(f * kPoseChannels, n * kPoseChannels),
                          n));
      streamed.insert(streamed.end(), part.local_rotations.begin(), part.local_rotations.end());
    }
    EXPECT_EQ(streamed, motion.local_rotations) << name;
  }
}

// Synthesised music (core/corpus) with many seeds, 8 s each, in the two modes where the previous
// converter popped most (bench/motion/ik_continuity: 1239 and 1307 frames over six real songs):
// a sampled dance (temperature 1, the song's seed) and a live stream's (low-latency decode, one
// code per chunk, each chunk converted as the service converts it). No rotation may turn further
// than the joints allow, and the streamed conversion must stay close to the joints.
TEST(GeneratedDanceTest, SynthesisedSongsInSampledAndLiveModesDoNotPop) {
  ASSERT_OK_AND_ASSIGN(std::shared_ptr<DanceModel> model,
                       DanceModel::Load(std::string(BAILANDO_SOURCE_DIR) + "/models/demo"));
  const RestSkeleton& skeleton = model->info().rest_skeleton;
  constexpr int kSeeds = 8;
  constexpr int kRate = 22050;
  int64_t broken = 0;
  for (int seed = 1; seed <= kSeeds; ++seed) {
    corpus::PlanOptions plan_options;
    plan_options.min_seconds = plan_options.max_seconds = 8;
    ASSERT_OK_AND_ASSIGN(const corpus::SongPlan plan, corpus::PlanSong(seed, plan_options));
    ASSERT_OK_AND_ASSIGN(const corpus::RenderedMusic music, corpus::RenderMusic(plan, kRate));
    std::vector<float> mono(music.frames());
    for (int64_t i = 0; i < music.frames(); ++i)
      mono[i] = 0.5f * (music.interleaved[2 * i] + music.interleaved[2 * i + 1]);
    ASSERT_OK_AND_ASSIGN(
        const std::vector<float> signal,
        ResampleLikeEssentia(mono, kRate, ProfileSampleRate(FeatureProfile::k7_5Fps)));
    ASSERT_OK_AND_ASSIGN(const MusicFeatures features,
                         ExtractFeatures(signal, FeatureProfile::k7_5Fps));
    const std::vector<float> feature_values(features.features.begin(), features.features.end());
    for (const bool live : {false, true}) {
      SessionOptions options;
      if (!live) {
        options.sampling.temperature = 1.0;
        options.sampling.seed = static_cast<uint64_t>(seed);
      }
      ASSERT_OK_AND_ASSIGN(const DanceCodes codes,
                           model->Generate(feature_values, features.num_frames, options));
      std::vector<float> joints;
      MotionFrames motion;
      InverseKinematics ik(skeleton);
      auto convert = [&](const std::vector<float>& chunk) -> absl::Status {
        const int64_t n = static_cast<int64_t>(chunk.size()) / kPoseChannels;
        ASSIGN_OR_RETURN(const MotionFrames part, ik.Convert(chunk, n));
        joints.insert(joints.end(), chunk.begin(), chunk.end());
        motion.local_rotations.insert(motion.local_rotations.end(), part.local_rotations.begin(),
                                      part.local_rotations.end());
        motion.root_positions.insert(motion.root_positions.end(), part.root_positions.begin(),
                                     part.root_positions.end());
        motion.num_frames += n;
        return absl::OkStatus();
      };
      if (live) {
        ASSERT_OK_AND_ASSIGN(std::unique_ptr<StreamingDecoder> decoder,
                             StreamingDecoder::Create(model, /*low_latency=*/true));
        const int64_t n = static_cast<int64_t>(codes.up.size());
        for (int64_t known = 2; known <= n; ++known) {
          const DanceCodes prefix{{codes.up.begin(), codes.up.begin() + known},
                                  {codes.down.begin(), codes.down.begin() + known}};
          ASSERT_OK_AND_ASSIGN(const StreamingDecoder::Chunk chunk,
                               decoder->Push(prefix, /*final=*/known == n));
          if (chunk.num_frames > 0) {
            ASSERT_OK(convert(chunk.joints));
          }
        }
      } else {
        ASSERT_OK_AND_ASSIGN(const std::vector<float> decoded, model->DecodeJoints(codes));
        ASSERT_OK(convert(decoded));
      }
      const std::array<JointContinuity, kNumJoints> continuity = MeasureContinuity(motion, joints);
      for (int j = 0; j < kNumJoints; ++j) {
        broken += continuity[j].frames_beyond_allowance;
        EXPECT_EQ(continuity[j].frames_beyond_allowance, 0)
            << "seed " << seed << (live ? " live" : " sampled") << ": " << kSmplJointNames[j]
            << " turns " << continuity[j].max_turn_degrees << " degrees at frame "
            << continuity[j].max_turn_frame << " (its bones turned "
            << continuity[j].bone_turn_at_max << ")";
      }
      const PositionError error = MeasurePositionError(ForwardKinematics(skeleton, motion), joints);
      Report(absl::StrCat("synth seed ", seed, live ? " live" : " sampled"), error,
             MeasureRotationJumps(motion), motion.num_frames);
      // The converter before the continuity rules had p99 up to 66 mm here (seed 4, sampled);
      // where the guard holds a rotation back the joints run ahead for a few frames.
      EXPECT_LE(error.p99_mm, 70.0) << "seed " << seed << (live ? " live" : " sampled");
    }
  }
  std::printf("motion-quality synthesised songs: frames beyond the allowance %lld\n",
              static_cast<long long>(broken));
}

// The original code's decode on random weights (tests/data/bailando-tiny): not a body (its bone
// lengths vary by tens of percent from frame to frame), so no rigid skeleton can reproduce it.
// The inverse kinematics must still give one unit quaternion per joint and frame, and the
// forward kinematics of those must miss the joints by what a non-body costs (docs/motion.md: a
// mean of about 0.7 m; over 0.1 m here, far above the demo model's 10 mm bound).
TEST(GeneratedDanceTest, ReferenceDecodeOfRandomWeightsGivesRotationsButNoRigidFit) {
  for (const char* name : {"greedy_joints.npy", "greedy_shift15_joints.npy"}) {
    ASSERT_OK_AND_ASSIGN(const NpyArray array,
                         testing::ReadTestNpy(std::string("bailando-tiny/") + name));
    const std::vector<float> joints = array.ToFloat();
    const int64_t frames = array.shape[0];
    ASSERT_OK_AND_ASSIGN(const RestSkeleton skeleton, EstimateRestSkeleton(joints, frames));
    InverseKinematics ik(skeleton);
    ASSERT_OK_AND_ASSIGN(const MotionFrames motion, ik.Convert(joints, frames));
    ASSERT_EQ(motion.num_frames, frames) << name;
    ASSERT_EQ(static_cast<int64_t>(motion.local_rotations.size()), frames * kNumJoints * 4) << name;
    for (size_t q = 0; q < motion.local_rotations.size(); q += 4) {
      double norm = 0;
      for (int c = 0; c < 4; ++c)
        norm += motion.local_rotations[q + c] * motion.local_rotations[q + c];
      ASSERT_NEAR(norm, 1.0, 1e-3) << name << ": quaternion " << q / 4 << " is not a rotation";
    }
    const PositionError error = MeasurePositionError(ForwardKinematics(skeleton, motion), joints);
    Report(std::string("bailando-tiny/") + name, error, MeasureRotationJumps(motion), frames);
    ASSERT_TRUE(std::isfinite(error.mean_mm) && std::isfinite(error.max_mm)) << name;
    EXPECT_GT(error.mean_mm, 100.0)
        << name << ": a rigid skeleton follows a decode that is not a body";
  }
}

}  // namespace
}  // namespace bailando::motion
