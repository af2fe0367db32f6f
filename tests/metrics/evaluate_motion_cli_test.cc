// `bailando evaluate-motion` as a script runs it: the metrics.json keys and values on folders of
// the reference clips, music as 60 fps features and as audio, and exit code 2 for bad input.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/common/constants.h"
#include "core/common/file_io.h"
#include "core/common/npy.h"
#include "nlohmann/json.hpp"
#include "tests/metrics/metrics_reference.h"
#include "tests/support/status_matchers.h"
#include "tests/support/temp_dir.h"
#include "tests/support/test_data.h"

namespace bailando::metrics {
namespace {

namespace fs = std::filesystem;
using testing::RunCommand;
using testing::TempDir;
using testing::TestDataPath;

std::string Binary() { return BAILANDO_BINARY_DIR "/bin/bailando"; }

void CopyClip(const std::string& name, const std::string& to) {
  fs::copy_file(TestDataPath("metrics/clips/" + name + ".npy"), to,
                fs::copy_options::overwrite_existing);
}

// The first `frames` frames of a reference clip.
void WriteCut(const std::string& name, int64_t frames, const std::string& to) {
  absl::StatusOr<NpyArray> a = testing::ReadTestNpy("metrics/clips/" + name + ".npy");
  ASSERT_OK(a.status());
  std::vector<float> v = a->ToFloat();
  v.resize(frames * kPoseChannels);
  ASSERT_OK(WriteNpy(to, MakeNpy(v, {frames, kNumJoints, 3})));
}

// (frames, 438) 60 fps features whose beat column (53) has a beat every `period` frames.
void WriteMusicFeatures(int64_t frames, int period, const std::string& to) {
  std::vector<float> f(frames * kMusicFeatureDim, 0.0f);
  for (int64_t t = 5; t < frames; t += period) f[t * kMusicFeatureDim + kBeatColumn] = 1.0f;
  ASSERT_OK(WriteNpy(to, MakeNpy(f, {frames, kMusicFeatureDim})));
}

class EvaluateMotionCli : public ::testing::Test {
 protected:
  void SetUp() override {
    fs::create_directories(generated_);
    fs::create_directories(reference_);
    for (const char* n : {"corpus_1300", "jitter_600", "slow_frozen_300"}) {
      CopyClip(n, generated_ + "/" + n + ".npy");
    }
    for (const char* n : {"ref_400_a", "ref_400_b", "ref_400_c"}) {
      CopyClip(n, reference_ + "/" + n + ".npy");
    }
  }

  // Runs evaluate-motion with `args`; stderr goes to err_.
  int Run(const std::string& args) {
    return RunCommand(
        absl::StrCat(Binary(), " evaluate-motion ", args, " >", dir_.File("out.txt"), " 2>", err_));
  }
  std::string Args(const std::string& generated, const std::string& extra = "") {
    return absl::StrCat("--generated ", generated, " --reference ", reference_, " --out ", json_,
                        " ", extra);
  }
  nlohmann::json Json() {
    absl::StatusOr<std::string> text = ReadFile(json_);
    EXPECT_OK(text.status());
    return text.ok() ? nlohmann::json::parse(*text) : nlohmann::json();
  }
  std::string Stderr() { return ReadFile(err_).value_or(""); }

  TempDir dir_{"evaluate-motion"};
  std::string generated_ = dir_.File("generated"), reference_ = dir_.File("reference");
  std::string json_ = dir_.File("metrics.json"), err_ = dir_.File("stderr.txt");
};

TEST_F(EvaluateMotionCli, WritesTheMetricsTheOriginalComputes) {
  ASSERT_EQ(Run(Args(generated_)), 0) << Stderr();
  const nlohmann::json j = Json();
  for (const char* key :
       {"fid_k", "fid_g", "div_k", "div_g", "div_k_reference", "div_g_reference", "frozen_fraction",
        "frozen_fraction_reference", "mean_joint_speed", "mean_joint_speed_reference",
        "generated_clips", "reference_clips", "codes_clips", "clips"}) {
    EXPECT_TRUE(j.contains(key)) << key;
  }
  EXPECT_FALSE(j.contains("bas"));
  EXPECT_EQ(j.at("generated_clips"), 3);
  EXPECT_EQ(j.at("reference_clips"), 3);
  ASSERT_OK_AND_ASSIGN(const nlohmann::json expected,
                       testing::ReadTestJson("metrics/expected.json"));
  const nlohmann::json& o = expected.at("sets").at("cli");
  for (const char* key :
       {"fid_k", "fid_g", "div_k", "div_g", "div_k_reference", "div_g_reference"}) {
    EXPECT_LE(RelativeError(j.at(key).get<double>(), o.at(key).get<double>()), kReferenceTolerance)
        << key << ": " << j.at(key) << " vs " << o.at(key);
  }
  // slow_frozen_300: windows [0, 120) and [120, 240), the second holding a frozen second.
  EXPECT_GE(j.at("windows").get<int>(), 10 + 5 + 2);
  EXPECT_GE(j.at("frozen_fraction").get<double>(), 0.0);
  EXPECT_LE(j.at("frozen_fraction").get<double>(), 1.0);
  EXPECT_GT(j.at("mean_joint_speed_reference").get<double>(), 0.05);

  // The plausibility measures: the set figures of Lodge's and EDGE's code on this folder, the
  // others present for both sets and per clip.
  ASSERT_OK_AND_ASSIGN(const nlohmann::json plausibility,
                       testing::ReadTestJson("metrics/plausibility_expected.json"));
  const nlohmann::json& cli = plausibility.at("cli");
  EXPECT_LE(RelativeError(j.at("foot_skating_ratio").get<double>(),
                          cli.at("lodge_foot_skating_ratio").get<double>()),
            kReferenceTolerance);
  EXPECT_LE(RelativeError(j.at("pfc").get<double>(), cli.at("edge_pfc").get<double>()),
            kReferenceTolerance);
  for (const char* key : {"foot_skating_ratio", "pfc", "ground_penetration_mm", "bone_length_cv",
                          "max_rotation_turn_deg"}) {
    EXPECT_TRUE(j.at(key).is_number()) << key;
    EXPECT_TRUE(j.at(std::string(key) + "_reference").is_number()) << key;
    EXPECT_TRUE(j.at("clips")[0].at(key).is_number()) << key;
  }
  // jitter_600 (5 mm jitter) sinks 11.8 mm under its first frame's toes: the deepest clip.
  EXPECT_EQ(j.at("ground_penetration_clip"), "jitter_600");
  EXPECT_NEAR(j.at("ground_penetration_mm").get<double>(),
              plausibility.at("clips").at("jitter_600").at("ground_penetration_mm").get<double>(),
              1e-6);
}

TEST_F(EvaluateMotionCli, FloorHeightReplacesLodgesFloor) {
  // A floor 0.1 m above the corpus's: every clip's feet are then under it by about 0.1 m.
  ASSERT_EQ(Run(Args(generated_, "--floor-height 0.1")), 0) << Stderr();
  const nlohmann::json j = Json();
  EXPECT_EQ(j.at("clips")[0].at("floor_height"), 0.1);
  EXPECT_GT(j.at("ground_penetration_mm").get<double>(), 90.0);
  EXPECT_EQ(Run(Args(generated_, "--floor-height nan")), 2);
  EXPECT_NE(Stderr().find("--floor-height"), std::string::npos) << Stderr();
}

TEST_F(EvaluateMotionCli, ScoresBeatsFromFeaturesAndFromAudioAndCountsCodes) {
  const std::string generated = dir_.File("with-music"), music = dir_.File("music");
  fs::create_directories(generated);
  fs::create_directories(music);
  // synth120.flac: 6.04 s, 363 frames at 60 fps, beats every 30 frames (120 BPM).
  WriteCut("corpus_1300", 363, generated + "/a.npy");
  fs::copy_file(TestDataPath("audio/synth120.flac"), music + "/a.flac");
  WriteCut("jitter_600", 400, generated + "/b.npy");
  WriteMusicFeatures(400, 30, music + "/b.npy");
  // (N, 2): up, down per row; up 3, 3, 4, 9 and down 9, 9, 9, 1.
  ASSERT_OK(WriteNpy(generated + "/a.codes.npy",
                     MakeNpy(std::vector<int64_t>{3, 9, 3, 9, 4, 9, 9, 1}, {4, 2})));
  ASSERT_EQ(Run(Args(generated, "--music " + music)), 0) << Stderr();
  const nlohmann::json j = Json();
  ASSERT_TRUE(j.contains("bas"));
  EXPECT_EQ(j.at("bas_clips"), 2);
  EXPECT_GT(j.at("bas").get<double>(), 0.0);
  EXPECT_LE(j.at("bas").get<double>(), 1.0);
  EXPECT_FALSE(j.contains("bas_reference"));  // the reference clips have no music
  EXPECT_EQ(j.at("codes_clips"), 1);
  EXPECT_EQ(j.at("distinct_codes_up"), 3.0);    // 3, 3, 4, 9
  EXPECT_EQ(j.at("distinct_codes_down"), 2.0);  // 9, 9, 9, 1
  ASSERT_EQ(j.at("clips").size(), 2u);
  EXPECT_TRUE(j.at("clips")[0].at("bas").is_number());
}

TEST_F(EvaluateMotionCli, BadInputExitsWithTwo) {
  EXPECT_EQ(Run(Args(dir_.File("missing"))), 2);
  EXPECT_NE(Stderr().find("no such folder"), std::string::npos) << Stderr();

  const std::string empty = dir_.File("empty");
  fs::create_directories(empty);
  EXPECT_EQ(Run(Args(empty)), 2);

  const std::string one = dir_.File("one");
  fs::create_directories(one);
  CopyClip("jitter_600", one + "/x.npy");
  EXPECT_EQ(Run(Args(one)), 2);
  EXPECT_NE(Stderr().find("at least 2 clips"), std::string::npos) << Stderr();

  const std::string shape = dir_.File("shape");
  fs::create_directories(shape);
  CopyClip("jitter_600", shape + "/x.npy");
  ASSERT_OK(WriteNpy(shape + "/y.npy", MakeNpy(std::vector<float>(40 * 66, 0.0f), {40, 22, 3})));
  EXPECT_EQ(Run(Args(shape)), 2);

  const std::string nan = dir_.File("nan");
  fs::create_directories(nan);
  CopyClip("jitter_600", nan + "/x.npy");
  std::vector<float> bad(40 * kPoseChannels, 0.5f);
  bad[77] = std::nanf("");
  ASSERT_OK(WriteNpy(nan + "/y.npy", MakeNpy(bad, {40, kNumJoints, 3})));
  EXPECT_EQ(Run(Args(nan)), 2);
  EXPECT_NE(Stderr().find("not finite"), std::string::npos) << Stderr();

  // --music without the music of one generated clip; then 7.5 fps features instead of 60 fps.
  const std::string music = dir_.File("partial-music");
  fs::create_directories(music);
  WriteMusicFeatures(1300, 30, music + "/corpus_1300.npy");
  WriteMusicFeatures(600, 30, music + "/jitter_600.npy");
  EXPECT_EQ(Run(Args(generated_, "--music " + music)), 2);
  EXPECT_NE(Stderr().find("slow_frozen_300.npy: no music"), std::string::npos) << Stderr();
  WriteMusicFeatures(300 / 8, 4, music + "/slow_frozen_300.npy");
  EXPECT_EQ(Run(Args(generated_, "--music " + music)), 2);
  EXPECT_NE(Stderr().find("60 fps"), std::string::npos) << Stderr();
  EXPECT_EQ(Run(Args(generated_, "--music " + dir_.File("no-music-dir"))), 2);

  // A flag missing.
  EXPECT_EQ(Run(absl::StrCat("--generated ", generated_, " --out ", json_)), 2);
  EXPECT_FALSE(fs::exists(json_));
}

}  // namespace
}  // namespace bailando::metrics
