// The stick-figure preview: what the renderer draws, and the GIF and MP4 files WritePreview makes.
#include "core/render/preview_file.h"

#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <memory>

#include "core/corpus/audio_file_writer.h"
#include "core/corpus/choreography.h"
#include "core/corpus/music_synth.h"
#include "core/render/preview_renderer.h"
#include "core/render/video_writer.h"
#include "gtest/gtest.h"
#include "tests/support/temp_dir.h"

namespace bailando::render {
namespace {

namespace fs = std::filesystem;
using corpus::BasePosture;
using corpus::PlaceOnFloor;
using corpus::SkeletonPose;

// A fresh folder for this test program's files (removed when it ends).
std::string TempPath(const std::string& name) {
  static const std::string dir = testing::ProcessTempDir("preview");
  return dir + "/" + name;
}

std::vector<float> StandingFrames(int n) {
  SkeletonPose pose = BasePosture(DegToRad(20), 0);
  const auto joints = PlaceOnFloor(pose);
  std::vector<float> out;
  for (int f = 0; f < n; ++f) {
    for (const Eigen::Vector3d& j : joints)
      out.insert(out.end(),
                 {static_cast<float>(j.x()), static_cast<float>(j.y()), static_cast<float>(j.z())});
  }
  return out;
}

// The command's standard output.
std::string CommandOutput(const std::string& command) {
  std::array<char, 256> buffer;
  std::string out;
  std::unique_ptr<FILE, int (*)(FILE*)> pipe(popen(command.c_str(), "r"), pclose);
  if (!pipe) return "";
  while (fgets(buffer.data(), buffer.size(), pipe.get())) out += buffer.data();
  return out;
}

TEST(PreviewRendererTest, DrawsTheFigureUprightAndSidesWhereTheyBelong) {
  PreviewOptions options;
  options.view_yaw_degrees = 0;
  auto renderer = PreviewRenderer::Create(StandingFrames(1), 1, options);
  ASSERT_TRUE(renderer.ok()) << renderer.status();
  const RgbImage image = renderer->Render(0);
  ASSERT_EQ(image.width, 480);
  // The figure's rows: from the head (~1.6 m) to the feet, centred horizontally.
  int top = image.height, bottom = -1, blue_right = 0, blue_left = 0;
  for (int y = 0; y < image.height; ++y) {
    for (int x = 0; x < image.width; ++x) {
      const uint8_t* p = image.at(x, y);
      const bool figure = p[0] > 150 || p[2] > 150;  // brighter than the floor grid
      if (!figure) continue;
      top = std::min(top, y);
      bottom = std::max(bottom, y);
      if (p[2] > 200 && p[0] < 120) (x > image.width / 2 ? blue_right : blue_left)++;
    }
  }
  const double pixels_per_metre = image.height / options.view_height_metres;
  EXPECT_NEAR((bottom - top) / pixels_per_metre, 1.7, 0.15);  // head top to the feet
  // The left side (blue) appears on the image's right, as when facing the dancer.
  EXPECT_GT(blue_right, 10 * std::max(1, blue_left));
}

TEST(PreviewRendererTest, DifferentPosesGiveDifferentImagesAndBadInputIsRejected) {
  std::vector<float> frames = StandingFrames(2);
  for (size_t i = 24 * 3; i < frames.size(); i += 3)
    frames[i] += 0.3f;  // second frame shifted 0.3 m
  auto renderer = PreviewRenderer::Create(frames, 2, PreviewOptions());
  ASSERT_TRUE(renderer.ok());
  EXPECT_NE(renderer->Render(0).pixels, renderer->Render(1).pixels);
  EXPECT_FALSE(PreviewRenderer::Create(frames, 3, PreviewOptions()).ok());
  frames[5] = NAN;
  EXPECT_FALSE(PreviewRenderer::Create(frames, 2, PreviewOptions()).ok());
  PreviewOptions odd;
  odd.width = 481;
  EXPECT_FALSE(PreviewRenderer::Create(StandingFrames(1), 1, odd).ok());
}

TEST(PreviewRendererTest, StandsTheFigureOnItsOwnFloor) {
  // Generated dances start with the root at the origin, feet ~0.9 m below y = 0: the preview must
  // look the same as for a figure standing on y = 0.
  const std::vector<float> standing = StandingFrames(1);
  std::vector<float> lowered = standing;
  for (size_t i = 1; i < lowered.size(); i += 3) lowered[i] -= 0.9f;
  auto a = PreviewRenderer::Create(standing, 1, PreviewOptions());
  auto b = PreviewRenderer::Create(lowered, 1, PreviewOptions());
  ASSERT_TRUE(a.ok() && b.ok());
  const RgbImage ia = a->Render(0), ib = b->Render(0);
  ASSERT_EQ(ia.pixels.size(), ib.pixels.size());
  int max_diff = 0;  // float rounding of the shifted heights moves anti-aliased edges slightly
  for (size_t i = 0; i < ia.pixels.size(); ++i)
    max_diff = std::max(max_diff, std::abs(int(ia.pixels[i]) - int(ib.pixels[i])));
  EXPECT_LE(max_diff, 8);
}

TEST(PreviewFileTest, WritesAGifWithOneFramePerOutputTick) {
  const std::string path = TempPath("preview.gif");
  PreviewFileOptions options;
  options.view.width = options.view.height = 64;
  options.fps = 30;
  auto result = WritePreview(StandingFrames(61), 61, path, options);  // 1 s at 60 fps
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_FALSE(result->is_video);
  EXPECT_EQ(result->frames, 31);
  EXPECT_GT(fs::file_size(path), 100u);
  EXPECT_EQ(WritePreview(StandingFrames(2), 2, TempPath("x.png"), options).status().code(),
            absl::StatusCode::kInvalidArgument);
  std::remove(path.c_str());
}

TEST(PreviewFileTest, FallsBackToGifWithoutFfmpeg) {
  const std::string path = TempPath("fallback.mp4");
  PreviewFileOptions options;
  options.view.width = options.view.height = 64;
  options.ffmpeg = "no-such-ffmpeg-binary";
  auto result = WritePreview(StandingFrames(10), 10, path, options);
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_FALSE(result->is_video);
  EXPECT_EQ(result->path, path.substr(0, path.size() - 4) + ".gif");
  EXPECT_FALSE(result->note.empty());
  EXPECT_TRUE(fs::exists(result->path));
  std::remove(result->path.c_str());
}

TEST(PreviewFileTest, Mp4WithAudioIsAcceptedByFfprobe) {
  ASSERT_FALSE(FindExecutable("ffmpeg").empty() || FindExecutable("ffprobe").empty())
      << "ffmpeg is not installed (scripts/install-deps.sh installs it)";
  // Two seconds of a synthetic clip: its dance and its music.
  corpus::PlanOptions two_seconds;
  two_seconds.min_seconds = two_seconds.max_seconds = 2;
  auto plan = corpus::PlanSong(4, two_seconds);
  ASSERT_TRUE(plan.ok());
  auto dance = corpus::Choreograph(*plan);
  auto music = corpus::RenderMusic(*plan, 44100);
  ASSERT_TRUE(dance.ok() && music.ok());
  const std::string audio = TempPath("preview.wav"), path = TempPath("preview.mp4");
  ASSERT_TRUE(
      corpus::WriteAudioFile(audio, music->interleaved, 2, 44100, corpus::AudioEncoding::kWavPcm16)
          .ok());
  PreviewFileOptions options;
  options.view.width = options.view.height = 128;
  options.audio_path = audio;
  auto result = WritePreview(dance->positions, dance->num_frames, path, options);
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_TRUE(result->is_video);
  const std::string probe = CommandOutput(
      "ffprobe -v error -show_entries stream=codec_type,codec_name,width,height "
      "-show_entries format=duration -of compact=p=0 '" +
      path + "'");
  EXPECT_NE(probe.find("codec_name=h264|codec_type=video|width=128|height=128"), std::string::npos)
      << probe;
  EXPECT_NE(probe.find("codec_name=aac|codec_type=audio"), std::string::npos) << probe;
  const size_t at = probe.find("duration=");
  ASSERT_NE(at, std::string::npos) << probe;
  EXPECT_NEAR(std::stod(probe.substr(at + 9)), dance->num_frames / 60.0, 0.15);

  // A failing ffmpeg reports its own message.
  options.audio_path = TempPath("missing.wav");
  auto failed = WritePreview(dance->positions, dance->num_frames, path, options);
  EXPECT_FALSE(failed.ok());
  EXPECT_NE(failed.status().message().find("missing.wav"), std::string::npos) << failed.status();
  std::remove(audio.c_str());
  std::remove(path.c_str());
}

}  // namespace
}  // namespace bailando::render
