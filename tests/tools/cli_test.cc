// `bailando generate`, `export`, `init-model` and `model-info` as scripts use them: exit codes,
// messages and outputs (also per --precision), on the converted reference model.
#include <cmath>
#include <filesystem>

#include "absl/strings/str_cat.h"
#include "core/common/file_io.h"
#include "core/common/npy.h"
#include "gtest/gtest.h"
#include "tests/model/test_models.h"
#include "tests/support/status_matchers.h"
#include "tests/support/temp_dir.h"

namespace bailando {
namespace {

using testing::BailandoBinary;
using testing::RunCommand;

class CliTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    model_ = new std::string(testing::ConvertedReferenceModel());
    dir_ = new std::string(testing::ProcessTempDir("cli"));
  }
  static void TearDownTestSuite() {
    delete model_;
    delete dir_;
  }
  static std::string WriteMusic(const std::string& name, std::vector<float> values,
                                std::vector<int64_t> shape) {
    std::string path = *dir_ + "/" + name + ".npy";
    EXPECT_TRUE(WriteNpy(path, MakeNpy(values, shape)).ok());
    return path;
  }
  static int Generate(const std::string& args) {
    return RunCommand(absl::StrCat(BailandoBinary(), " generate --model ", *model_, " ", args,
                                   " 2>>", *dir_, "/stderr.log"));
  }

  static std::string* model_;
  static std::string* dir_;
};
std::string* CliTest::model_ = nullptr;
std::string* CliTest::dir_ = nullptr;

TEST_F(CliTest, GenerateWritesJointsAndCodes) {
  // The fixture's conditioning with a leading frame (the generator drops frame 0 like the
  // reference).
  auto cond = ReadNpy(testing::ReferenceModelPath("music.npy"));
  ASSERT_TRUE(cond.ok());
  std::vector<double> music(438, 0.0);
  std::vector<double> rest = cond->ToDouble();
  music.insert(music.end(), rest.begin(), rest.end());
  std::string features = *dir_ + "/music64.npy";
  ASSERT_TRUE(
      WriteNpy(features, MakeNpy(absl::MakeConstSpan(music), {65, 438})).ok());  // float64 input
  const std::string joints = *dir_ + "/joints.npy", codes = *dir_ + "/codes.npy";
  ASSERT_EQ(
      Generate(absl::StrCat("--features ", features, " --out ", joints, " --codes-out ", codes)),
      0);
  auto j = ReadNpy(joints);
  ASSERT_TRUE(j.ok());
  EXPECT_EQ(j->dtype, NpyDtype::kFloat32);
  EXPECT_EQ(j->shape, (std::vector<int64_t>{520, 24, 3}));
  auto c = ReadNpy(codes);
  ASSERT_TRUE(c.ok());
  EXPECT_EQ(c->dtype, NpyDtype::kInt64);
  // (N, 2), columns up and down: the layout bailando-client writes (docs/motion.md, "codes.npy").
  EXPECT_EQ(c->shape, (std::vector<int64_t>{65, 2}));
  const auto column = [](const std::vector<int64_t>& both, int which) {
    std::vector<int64_t> out;
    for (size_t i = which; i < both.size(); i += 2) out.push_back(both[i]);
    return out;
  };
  std::vector<int64_t> got = *c->ToInt64();
  std::vector<int64_t> expected_up =
      *ReadNpy(testing::ReferenceModelPath("greedy_codes_up.npy"))->ToInt64();
  EXPECT_EQ(column(got, 0), expected_up);

  const std::string shifted = *dir_ + "/codes15.npy";
  ASSERT_EQ(Generate(absl::StrCat("--features ", features, " --shift 15 --start-codes 19,25 --out ",
                                  joints, " --codes-out ", shifted)),
            0);
  got = *ReadNpy(shifted)->ToInt64();
  std::vector<int64_t> expected15 =
      *ReadNpy(testing::ReferenceModelPath("greedy_shift15_codes_down.npy"))->ToInt64();
  EXPECT_EQ(column(got, 1), expected15);
}

TEST_F(CliTest, BadInputExitsWith2) {
  // Each case starts the tool (a second or two with LibTorch), so one case per kind of mistake.
  const std::string out = " --out " + *dir_ + "/never.npy";
  std::vector<float> frames(3 * 438, 0.5f);
  EXPECT_EQ(Generate("--features " +
                     WriteMusic("wrong_width", std::vector<float>(3 * 437, 0.5f), {3, 437}) + out),
            2);
  EXPECT_EQ(Generate("--features " +
                     WriteMusic("one_frame", std::vector<float>(438, 0.5f), {1, 438}) + out),
            2);
  std::vector<float> nan = frames;
  nan[500] = std::nanf("");
  EXPECT_EQ(Generate("--features " + WriteMusic("nan", nan, {3, 438}) + out), 2);
  const std::string good = WriteMusic("good", frames, {3, 438});
  EXPECT_EQ(Generate("--features " + good + " --start-codes 64,1" + out), 2)
      << "start code outside the codebook";
  EXPECT_EQ(Generate("--features " + good + " --start-codes a,b" + out), 2);
  EXPECT_EQ(Generate("--features " + good + " --shift 40" + out), 2);
  EXPECT_EQ(Generate("--features " + good), 2) << "--out missing";
  EXPECT_EQ(RunCommand(absl::StrCat(BailandoBinary(), " generate --model /nonexistent --features ",
                                    good, out, " 2>/dev/null")),
            2);
  EXPECT_FALSE(std::filesystem::exists(*dir_ + "/never.npy"));
  EXPECT_EQ(Generate("--features " + good + out), 0);
}

// --precision on `generate` and `model-info`: a bad name exits 2 naming it; bf16 on a CPU without
// it (hidden with BAILANDO_CPU_NO_BF16) runs fp32 with the reason on stderr and fp32's codes;
// int8 runs; model-info prints the precision that runs.
TEST_F(CliTest, PrecisionOptionPicksTheArithmeticAndReportsAFallback) {
  const std::string dir = *dir_;
  const std::string music = WriteMusic("precision", std::vector<float>(30 * 438, 0.25f), {30, 438});
  auto generate = [&](const std::string& env, const std::string& args, const std::string& codes) {
    return RunCommand(absl::StrCat(env, " ", BailandoBinary(), " generate --model ", *model_,
                                   " --features ", music, " --out ", dir, "/p.npy --codes-out ",
                                   dir, "/", codes, " ", args, " 2> ", dir, "/precision.err"));
  };
  auto err = [&] { return ReadFile(dir + "/precision.err").value_or(""); };
  auto codes = [&](const std::string& name) {
    absl::StatusOr<NpyArray> npy = ReadNpy(dir + "/" + name);
    return npy.ok() ? *npy->ToInt64() : std::vector<int64_t>{};
  };
  ASSERT_EQ(generate("", "", "fp32.npy"), 0) << err();
  EXPECT_NE(err().find("(precision fp32)"), std::string::npos) << err();

  EXPECT_EQ(generate("", "--precision fp16", "never.npy"), 2);
  EXPECT_NE(err().find("fp16"), std::string::npos) << err();
  EXPECT_NE(err().find("--precision"), std::string::npos) << err();

  ASSERT_EQ(generate("BAILANDO_CPU_NO_BF16=1", "--precision bf16", "bf16.npy"), 0) << err();
  EXPECT_NE(err().find("precision: bf16 requested"), std::string::npos) << err();
  EXPECT_NE(err().find("(precision fp32)"), std::string::npos) << err();
  EXPECT_EQ(codes("bf16.npy"), codes("fp32.npy")) << "the fallback is fp32";

  auto model_info = [&](const std::string& env, const std::string& args) {
    RunCommand(absl::StrCat(env, " ", BailandoBinary(), " model-info --model ", *model_, " ", args,
                            " > ", dir, "/info.out 2> ", dir, "/info.err"));
    return ReadFile(dir + "/info.out").value_or("") + ReadFile(dir + "/info.err").value_or("");
  };
  EXPECT_NE(model_info("", "").find("precision: fp32\n"), std::string::npos);
  const std::string fallback = model_info("BAILANDO_CPU_NO_BF16=1", "--precision bf16");
  EXPECT_NE(fallback.find("precision: fp32\n"), std::string::npos) << fallback;
  EXPECT_NE(fallback.find("precision: bf16 requested"), std::string::npos) << fallback;

  const std::string int8 = model_info("", "--precision int8");
  EXPECT_NE(int8.find("precision: int8\n"), std::string::npos) << int8;
  ASSERT_EQ(generate("", "--precision int8", "int8.npy"), 0) << err();
  EXPECT_NE(err().find("(precision int8)"), std::string::npos) << err();
  EXPECT_EQ(codes("int8.npy").size(), 60u);
}

TEST_F(CliTest, InitModelWritesALoadableModel) {
  const std::string out = *dir_ + "/init";
  const std::string config =
      std::string(BAILANDO_SOURCE_DIR) + "/tests/model/data/tiny_config.json";
  ASSERT_EQ(RunCommand(absl::StrCat(BailandoBinary(), " init-model --config ", config,
                                    " --seed 4 --dtype bf16 --out ", out, " 2>/dev/null")),
            0);
  EXPECT_EQ(RunCommand(absl::StrCat(BailandoBinary(), " model-info --model ", out, " >/dev/null")),
            0);
  EXPECT_EQ(RunCommand(absl::StrCat(BailandoBinary(),
                                    " init-model --config /nonexistent.json --seed 1 --out ", out,
                                    " 2>/dev/null")),
            2);
  EXPECT_EQ(RunCommand(absl::StrCat(BailandoBinary(), " init-model --config ", config,
                                    " --seed 1 --dtype f8 --out ", out, " 2>/dev/null")),
            2);
  EXPECT_EQ(
      RunCommand(absl::StrCat(BailandoBinary(), " model-info --model /nonexistent 2>/dev/null")),
      2);
}

// `export` writes every --out by extension, refuses bad joints and unknown extensions with exit 2
// and a message naming the problem, and leaves no partial file behind.
TEST_F(CliTest, ExportWritesBvhAndGlbAndRefusesBadInput) {
  const std::string dir = *dir_;
  // A dance from the reference model's greedy decode (the original code's joints).
  const std::string joints = testing::ReferenceModelPath("greedy_joints.npy");
  auto run = [&](const std::string& args) {
    return RunCommand(absl::StrCat(BailandoBinary(), " export ", args, " > ", dir,
                                   "/export.out 2> ", dir, "/export.err"));
  };
  auto err = [&] { return ReadFile(dir + "/export.err").value_or(""); };
  ASSERT_EQ(run(absl::StrCat("--joints ", joints, " --out ", dir, "/d.bvh --out ", dir,
                             "/d.glb --model ", *model_)),
            0)
      << err();
  ASSERT_OK_AND_ASSIGN(const std::string bvh, ReadFile(dir + "/d.bvh"));
  EXPECT_EQ(bvh.rfind("HIERARCHY\nROOT pelvis", 0), 0u);
  EXPECT_NE(bvh.find("Frames: 520\n"), std::string::npos);
  ASSERT_OK_AND_ASSIGN(const std::string glb, ReadFile(dir + "/d.glb"));
  EXPECT_EQ(glb.substr(0, 4), "glTF");

  EXPECT_EQ(run(absl::StrCat("--joints ", joints, " --out ", dir, "/d.fbx")), 2);
  EXPECT_NE(err().find("unknown dance file type"), std::string::npos) << err();
  EXPECT_FALSE(testing::PathExists(dir + "/d.fbx"));
  EXPECT_EQ(run(absl::StrCat("--joints ", dir, "/missing.npy --out ", dir, "/m.bvh")), 2);
  EXPECT_NE(err().find("missing.npy"), std::string::npos) << err();

  ASSERT_OK_AND_ASSIGN(const NpyArray good, ReadNpy(joints));
  std::vector<float> values = good.ToFloat();
  std::vector<float> nan = values;
  nan[5 * 72 + 3 * 20] = std::nanf("");
  const std::string nan_path = WriteMusic("nan_joints", nan, {520, 24, 3});
  EXPECT_EQ(run(absl::StrCat("--joints ", nan_path, " --out ", dir, "/n.bvh")), 2);
  EXPECT_NE(err().find("row 5, column 60 is not finite"), std::string::npos) << err();
  EXPECT_FALSE(testing::PathExists(dir + "/n.bvh"));
  std::vector<float> collapsed = values;
  for (int c = 0; c < 3; ++c) collapsed[9 * 72 + 3 * 18 + c] = collapsed[9 * 72 + 3 * 16 + c];
  const std::string collapsed_path = WriteMusic("collapsed_joints", collapsed, {520, 24, 3});
  EXPECT_EQ(
      run(absl::StrCat("--joints ", collapsed_path, " --out ", dir, "/c.glb --model ", *model_)),
      2);
  EXPECT_NE(err().find("frame 9, the bone left_shoulder -> left_elbow has zero length"),
            std::string::npos)
      << err();
  EXPECT_FALSE(testing::PathExists(dir + "/c.glb"));
  const std::string flat = WriteMusic("wrong_shape", std::vector<float>(10 * 438), {10, 438});
  EXPECT_EQ(run(absl::StrCat("--joints ", flat, " --out ", dir, "/w.bvh")), 2);
  EXPECT_NE(err().find("expected (N, 24, 3)"), std::string::npos) << err();
}

}  // namespace
}  // namespace bailando
