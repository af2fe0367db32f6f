// Folder reading and the whole evaluation: bad input (shapes, NaN, codes, missing music, too few
// clips), and the result on the reference clips against the original's quantized_metrics.
#include "core/metrics/motion_evaluation.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "core/common/constants.h"
#include "core/common/npy.h"
#include "nlohmann/json.hpp"
#include "tests/metrics/metrics_reference.h"
#include "tests/support/status_matchers.h"
#include "tests/support/temp_dir.h"
#include "tests/support/test_data.h"

namespace bailando::metrics {
namespace {

using ::testing::HasSubstr;
using testing::StatusIs;
using testing::TempDir;

std::vector<float> Wave(int64_t frames, double phase) {
  std::vector<float> joints(frames * kPoseChannels);
  for (int64_t f = 0; f < frames; ++f) {
    for (int j = 0; j < kNumJoints; ++j) {
      const double t = static_cast<double>(f) / kDanceFps;
      joints[f * kPoseChannels + 3 * j] =
          static_cast<float>(0.1 * j + 0.2 * std::sin(3 * t + phase + j));
      joints[f * kPoseChannels + 3 * j + 1] = static_cast<float>(0.9 + 0.03 * j);
      joints[f * kPoseChannels + 3 * j + 2] = static_cast<float>(0.1 * std::cos(2 * t + j * phase));
    }
  }
  return joints;
}

void WriteClip(const std::string& path, const std::vector<float>& joints,
               std::vector<int64_t> shape) {
  ASSERT_OK(WriteNpy(path, MakeNpy(joints, std::move(shape))));
}

TEST(ReadMotionDir, ReadsJointsAndCodesSortedByName) {
  TempDir dir("metrics-read");
  WriteClip(dir.File("b.npy"), Wave(30, 0.5), {30, 24, 3});
  WriteClip(dir.File("a.npy"), Wave(40, 0.1), {40, 72});  // the flat layout too
  // codes.npy is (N, 2): one row per code, columns up and down.
  ASSERT_OK(
      WriteNpy(dir.File("b.codes.npy"), MakeNpy(std::vector<int64_t>{1, 5, 2, 5, 2, 5}, {3, 2})));
  ASSERT_OK_AND_ASSIGN(const std::vector<MotionClip> clips, ReadMotionDir(dir.path()));
  ASSERT_EQ(clips.size(), 2u);
  EXPECT_EQ(clips[0].name, "a");
  EXPECT_EQ(clips[0].frames, 40);
  EXPECT_FALSE(clips[0].has_codes);
  EXPECT_EQ(clips[1].name, "b");
  ASSERT_TRUE(clips[1].has_codes);
  EXPECT_EQ(clips[1].up_codes, (std::vector<int64_t>{1, 2, 2}));
  EXPECT_EQ(clips[1].down_codes, (std::vector<int64_t>{5, 5, 5}));
  // The old (2, N) layout (rows up, down) is refused with a message that names the layouts.
  ASSERT_OK(
      WriteNpy(dir.File("b.codes.npy"), MakeNpy(std::vector<int64_t>{1, 2, 2, 5, 5, 5}, {2, 3})));
  EXPECT_THAT(ReadMotionDir(dir.path()),
              StatusIs(absl::StatusCode::kInvalidArgument, ::testing::HasSubstr("is (2, N)")));
}

TEST(ReadMotionDir, BadInputIsAnError) {
  EXPECT_THAT(ReadMotionDir("/nonexistent/metrics"), StatusIs(absl::StatusCode::kNotFound));
  TempDir empty("metrics-empty");
  EXPECT_THAT(ReadMotionDir(empty.path()),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("no .npy joint files")));

  TempDir shape("metrics-shape");
  WriteClip(shape.File("x.npy"), std::vector<float>(30 * 23 * 3, 0.0f), {30, 23, 3});
  EXPECT_THAT(ReadMotionDir(shape.path()),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("shape")));

  TempDir nan("metrics-nan");
  std::vector<float> joints = Wave(30, 0.2);
  joints[100] = std::nanf("");
  WriteClip(nan.File("x.npy"), joints, {30, 24, 3});
  EXPECT_THAT(ReadMotionDir(nan.path()),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("not finite")));

  TempDir short_clip("metrics-short");
  WriteClip(short_clip.File("x.npy"), Wave(2, 0.2), {2, 24, 3});
  EXPECT_THAT(ReadMotionDir(short_clip.path()),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("at least 3")));

  TempDir codes("metrics-codes");
  WriteClip(codes.File("x.npy"), Wave(30, 0.2), {30, 24, 3});
  ASSERT_OK(WriteNpy(codes.File("x.codes.npy"), MakeNpy(std::vector<int64_t>{1, 2, 3}, {3})));
  EXPECT_THAT(ReadMotionDir(codes.path()),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("expected (N, 2) codes")));
  ASSERT_OK(WriteNpy(codes.File("x.codes.npy"), MakeNpy(std::vector<int64_t>{1, -2}, {1, 2})));
  EXPECT_THAT(ReadMotionDir(codes.path()),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("negative")));
  ASSERT_OK(WriteNpy(codes.File("x.codes.npy"), MakeNpy(std::vector<float>{1, 2}, {2, 1})));
  EXPECT_THAT(ReadMotionDir(codes.path()),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("integer")));
}

std::vector<MotionClip> WaveClips(int n, int64_t frames) {
  std::vector<MotionClip> clips;
  for (int i = 0; i < n; ++i) {
    MotionClip c;
    c.name = "wave" + std::to_string(i);
    c.path = c.name + ".npy";
    c.frames = frames;
    c.joints = Wave(frames, 0.3 * i + 0.1);
    clips.push_back(std::move(c));
  }
  return clips;
}

TEST(EvaluateMotion, NeedsTwoClipsPerSetAndMusicForEveryGeneratedClip) {
  EXPECT_THAT(EvaluateMotion(WaveClips(1, 100), WaveClips(3, 100)),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("at least 2 clips")));
  EXPECT_THAT(EvaluateMotion(WaveClips(3, 100), WaveClips(1, 100)),
              StatusIs(absl::StatusCode::kInvalidArgument));
  std::vector<MotionClip> generated = WaveClips(3, 100);
  generated[0].has_music = true;
  generated[0].beat60.assign(100, 0.0f);
  generated[0].beat60[30] = 1;
  EXPECT_THAT(EvaluateMotion(generated, WaveClips(3, 100)),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("wave1.npy: no music")));
}

TEST(EvaluateMotion, ReportsTheCollapseMeasuresAndCodes) {
  std::vector<MotionClip> generated = WaveClips(3, 300);
  // Clip 2 frozen from frame 120 on: windows [120, 240) still; 300 frames give 2 windows a clip.
  for (int64_t f = 120; f < 300; ++f) {
    std::copy(generated[2].joints.begin() + 120 * kPoseChannels,
              generated[2].joints.begin() + 121 * kPoseChannels,
              generated[2].joints.begin() + f * kPoseChannels);
  }
  generated[0].has_codes = true;
  generated[0].up_codes = {1, 1, 2, 3};
  generated[0].down_codes = {4, 4, 4, 4};
  generated[1].has_codes = true;
  generated[1].up_codes = {7, 8};
  generated[1].down_codes = {1, 2};
  ASSERT_OK_AND_ASSIGN(const MotionEvaluation e, EvaluateMotion(generated, WaveClips(4, 300)));
  EXPECT_EQ(e.generated.clips, 3);
  EXPECT_EQ(e.reference.clips, 4);
  EXPECT_EQ(e.generated.windows, 6);
  EXPECT_EQ(e.generated.frozen_windows, 1);
  EXPECT_DOUBLE_EQ(e.generated.frozen_fraction, 1.0 / 6.0);
  EXPECT_EQ(e.reference.frozen_windows, 0);
  EXPECT_GT(e.reference.mean_joint_speed, e.generated.mean_joint_speed);
  EXPECT_EQ(e.generated.codes_clips, 2);
  EXPECT_DOUBLE_EQ(e.generated.distinct_up, (3 + 2) / 2.0);
  EXPECT_DOUBLE_EQ(e.generated.distinct_down, (1 + 2) / 2.0);
  EXPECT_FALSE(e.generated.bas.has_value());

  const nlohmann::json j = nlohmann::json::parse(MotionEvaluationJson(e));
  for (const char* key : {"fid_k", "fid_g", "div_k", "div_g", "div_k_reference", "div_g_reference",
                          "frozen_fraction", "frozen_fraction_reference", "mean_joint_speed",
                          "mean_joint_speed_reference", "generated_clips", "reference_clips",
                          "distinct_codes_up", "distinct_codes_down", "codes_clips"}) {
    EXPECT_TRUE(j.contains(key)) << key;
  }
  EXPECT_FALSE(j.contains("bas"));
  EXPECT_EQ(j.at("clips").size(), 3u);
}

// The three generated and three reference clips of tests/data/metrics/clips against the original
// calc_and_save_feats + quantized_metrics on the same two folders.
TEST(EvaluateMotion, EqualsTheOriginalOnTheReferenceClipFolders) {
  ASSERT_OK_AND_ASSIGN(const nlohmann::json expected,
                       testing::ReadTestJson("metrics/expected.json"));
  auto read = [](const nlohmann::json& names) {
    std::vector<MotionClip> clips;
    for (const auto& name : names) {
      absl::StatusOr<MotionClip> c = ReadMotionClip(
          testing::TestDataPath("metrics/clips/" + name.get<std::string>() + ".npy"));
      EXPECT_OK(c.status());
      if (c.ok()) clips.push_back(*std::move(c));
    }
    return clips;
  };
  const std::vector<MotionClip> generated = read(expected.at("cli").at("generated"));
  const std::vector<MotionClip> reference = read(expected.at("cli").at("reference"));
  ASSERT_EQ(generated.size(), 3u);
  ASSERT_EQ(reference.size(), 3u);
  ASSERT_OK_AND_ASSIGN(const MotionEvaluation e, EvaluateMotion(generated, reference));
  const nlohmann::json& o = expected.at("sets").at("cli");
  Agreement agreement("evaluation of the clip folders (FID_k, FID_g, Div_k, Div_g)");
  EXPECT_LE(agreement.Add(e.fid_k.fid, o.at("fid_k")), kReferenceTolerance) << e.fid_k.fid;
  EXPECT_LE(agreement.Add(e.fid_g.fid, o.at("fid_g")), kReferenceTolerance) << e.fid_g.fid;
  EXPECT_LE(agreement.Add(e.generated.div_k, o.at("div_k")), kReferenceTolerance);
  EXPECT_LE(agreement.Add(e.generated.div_g, o.at("div_g")), kReferenceTolerance);
  EXPECT_LE(agreement.Add(e.reference.div_k, o.at("div_k_reference")), kReferenceTolerance);
  EXPECT_LE(agreement.Add(e.reference.div_g, o.at("div_g_reference")), kReferenceTolerance);
}

}  // namespace
}  // namespace bailando::metrics
