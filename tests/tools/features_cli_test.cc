// `bailando features --online`: the file through the live front end, exactly what a live stream
// of it computes (ExtractLiveFeaturesFromFile, which the service tests compare with a live gRPC
// stream), and its refusals.
#include <string>

#include "absl/strings/str_cat.h"
#include "core/audio/live_features.h"
#include "core/common/npy.h"
#include "gtest/gtest.h"
#include "tests/model/test_models.h"
#include "tests/support/temp_dir.h"
#include "tests/support/test_data.h"

namespace bailando {
namespace {

using testing::BailandoBinary;
using testing::RunCommand;

TEST(FeaturesCliTest, OnlineWritesTheLiveFrontEndsFeatures) {
  const std::string dir = testing::ProcessTempDir("features-cli");
  const std::string clip = testing::TestDataPath("audio/synth120.flac");
  const std::string out = dir + "/online.npy";
  ASSERT_EQ(RunCommand(absl::StrCat(BailandoBinary(), " features --online ", clip, " --out ", out,
                                    " >/dev/null")),
            0);
  absl::StatusOr<NpyArray> written = ReadNpy(out);
  ASSERT_TRUE(written.ok()) << written.status();
  absl::StatusOr<MusicFeatures> live = ExtractLiveFeaturesFromFile(clip);
  ASSERT_TRUE(live.ok()) << live.status();
  ASSERT_EQ(written->shape, (std::vector<int64_t>{live->num_frames, kMusicFeatureDim}));
  const std::vector<double> values = written->ToDouble();
  EXPECT_EQ(values, live->features);
  // The offline features of the same clip differ (a different front end), so the flag matters.
  const std::string offline = dir + "/offline.npy";
  ASSERT_EQ(RunCommand(absl::StrCat(BailandoBinary(), " features ", clip, " --out ", offline,
                                    " >/dev/null")),
            0);
  EXPECT_NE(ReadNpy(offline)->ToDouble(), values);
}

TEST(FeaturesCliTest, OnlineRefusesWhatTheLiveFrontEndDoesNotDo) {
  const std::string dir = testing::ProcessTempDir("features-cli-bad");
  const std::string clip = testing::TestDataPath("audio/synth120.flac");
  EXPECT_EQ(RunCommand(absl::StrCat(BailandoBinary(), " features --online --fps 60 ", clip,
                                    " --out ", dir, "/x.npy 2>/dev/null")),
            2);
  EXPECT_EQ(RunCommand(absl::StrCat(BailandoBinary(), " features --online ", dir,
                                    "/missing.flac --out ", dir, "/x.npy 2>/dev/null")),
            2);
}

}  // namespace
}  // namespace bailando
