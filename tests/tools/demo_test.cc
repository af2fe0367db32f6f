// The README's demo command end to end on the shipped model: scripts/demo.sh builds nothing (the
// binaries of this build directory are used), serves models/demo, streams a synthesised clip,
// and must leave a joints file that dances and a preview; `scripts/demo.sh --live` streams it as
// a live source at real-time pace and prints the latency.
#include <gtest/gtest.h>

#include <sys/wait.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <regex>
#include <string>

#include "core/common/file_io.h"
#include "core/common/npy.h"
#include "tests/support/temp_dir.h"

namespace {

namespace fs = std::filesystem;

TEST(Demo, RunsEndToEndOnTheShippedModel) {
  bailando::testing::TempDir temp("demo");
  const fs::path out = temp.File("demo");
  const std::string command = std::string("cd '") + BAILANDO_SOURCE_DIR + "' && BUILD_DIR='" +
                              BAILANDO_BINARY_DIR + "' DEMO_SECONDS=12 scripts/demo.sh '" +
                              out.string() + "' > '" + out.string() + ".log' 2>&1";
  const int status = std::system(command.c_str());
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0)
      << "scripts/demo.sh failed; its output is in " << out.string() << ".log";

  auto joints = bailando::ReadNpy((out / "joints.npy").string());
  ASSERT_TRUE(joints.ok()) << joints.status();
  ASSERT_EQ(joints->shape.size(), 3u);
  EXPECT_EQ(joints->shape[1], 24);
  EXPECT_EQ(joints->shape[2], 3);
  const int64_t frames = joints->shape[0];
  EXPECT_GE(frames, 60 * 10);  // a 12 s clip: about 720 frames
  // It dances: the mean joint speed is far from a statue's.
  std::vector<float> j = joints->ToFloat();
  double speed = 0;
  for (int64_t f = 0; f + 1 < frames; ++f) {
    for (int k = 0; k < 24; ++k) {
      double d2 = 0;
      for (int c = 0; c < 3; ++c) {
        const double d = j[(f + 1) * 72 + 3 * k + c] - j[f * 72 + 3 * k + c];
        d2 += d * d;
      }
      speed += std::sqrt(d2);
    }
  }
  speed = speed / static_cast<double>((frames - 1) * 24) * 60.0;  // m/s
  EXPECT_GT(speed, 0.05) << "the demo dance hardly moves";
  const bool mp4 = fs::exists(out / "preview.mp4") && fs::file_size(out / "preview.mp4") > 10000;
  const bool gif = fs::exists(out / "preview.gif") && fs::file_size(out / "preview.gif") > 10000;
  EXPECT_TRUE(mp4 || gif) << "no preview in " << out;
  // The animation files: a BVH with one motion line per frame, a binary glTF.
  const std::string bvh = bailando::ReadFile((out / "dance.bvh").string()).value_or("");
  EXPECT_NE(bvh.find("Frames: " + std::to_string(frames) + "\n"), std::string::npos);
  const std::string glb = bailando::ReadFile((out / "dance.glb").string()).value_or("");
  EXPECT_EQ(glb.substr(0, 4), "glTF");
  fs::remove_all(out);
  fs::remove(out.string() + ".log");
}

TEST(Demo, LiveStreamsAtRealTimeAndPrintsTheLatency) {
  bailando::testing::TempDir temp("demo-live");
  const fs::path out = temp.File("demo");
  const std::string log = out.string() + ".log";
  const std::string command = std::string("cd '") + BAILANDO_SOURCE_DIR + "' && BUILD_DIR='" +
                              BAILANDO_BINARY_DIR + "' DEMO_SECONDS=8 scripts/demo.sh --live '" +
                              out.string() + "' > '" + log + "' 2>&1";
  const auto start = std::chrono::steady_clock::now();
  const int status = std::system(command.c_str());
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0)
      << "scripts/demo.sh --live failed; its output is in " << log;
  // Real time: the 8 s clip cannot have been sent faster.
  EXPECT_GE(std::chrono::steady_clock::now() - start, std::chrono::seconds(8));
  auto joints = bailando::ReadNpy((out / "joints.npy").string());
  ASSERT_TRUE(joints.ok()) << joints.status();
  EXPECT_GE(joints->shape[0], 60 * 7);
  const std::string text = bailando::ReadFile(log).value_or("");
  std::smatch match;
  ASSERT_TRUE(std::regex_search(
      text, match,
      std::regex("latency: \\(frame arrival - sending of its music sample, ([0-9]+) frames\\): "
                 "p50 ([0-9.]+) s, p95 ([0-9.]+) s, p99 ([0-9.]+) s")))
      << text;
  EXPECT_EQ(std::stoll(match[1]), joints->shape[0]);
  EXPECT_LE(std::stod(match[2]), std::stod(match[3]));
  EXPECT_LE(std::stod(match[3]), std::stod(match[4]));
  fs::remove_all(out);
  fs::remove(log);
}

}  // namespace
