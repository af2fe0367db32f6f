// The GIF writer: every frame decoded back by giflib's own decoder (and by ffmpeg when it is
// installed) equals the palette mapping of the input; no file is left behind by an unfinished
// writer.
#include "core/render/gif_writer.h"

#include <gif_lib.h>

#include <cstdlib>
#include <random>

#include "core/common/file_io.h"
#include "core/render/video_writer.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/support/status_matchers.h"
#include "tests/support/temp_dir.h"

namespace bailando::render {
namespace {

using ::bailando::testing::PathExists;
using ::bailando::testing::TempDir;

// The composited canvas (palette indices) after each frame, with its delay and the loop flag.
struct DecodedGif {
  int width = 0, height = 0;
  bool loops = false;
  std::vector<std::vector<uint8_t>> frames;
  std::vector<int> delays;
};

DecodedGif Decode(const std::string& path) {
  DecodedGif out;
  int error = 0;
  GifFileType* gif = DGifOpenFileName(path.c_str(), &error);
  if (gif == nullptr) {
    ADD_FAILURE() << path << ": " << GifErrorString(error);
    return out;
  }
  EXPECT_EQ(DGifSlurp(gif), GIF_OK) << GifErrorString(gif->Error);
  out.width = gif->SWidth;
  out.height = gif->SHeight;
  std::vector<uint8_t> canvas(static_cast<size_t>(out.width) * out.height, 0);
  for (int i = 0; i < gif->ImageCount; ++i) {
    const SavedImage& image = gif->SavedImages[i];
    for (int e = 0; e < image.ExtensionBlockCount; ++e) {
      const ExtensionBlock& block = image.ExtensionBlocks[e];
      if (block.Function == APPLICATION_EXT_FUNC_CODE && block.ByteCount == 11 &&
          std::string(reinterpret_cast<const char*>(block.Bytes), 11) == "NETSCAPE2.0") {
        out.loops = true;
      }
    }
    GraphicsControlBlock control{};
    EXPECT_EQ(DGifSavedExtensionToGCB(gif, i, &control), GIF_OK);
    EXPECT_EQ(control.DisposalMode, DISPOSE_DO_NOT);
    const GifImageDesc& d = image.ImageDesc;
    EXPECT_LE(d.Left + d.Width, out.width);
    EXPECT_LE(d.Top + d.Height, out.height);
    EXPECT_EQ(d.ColorMap, nullptr) << "frames use the global palette";
    for (int y = 0; y < d.Height; ++y) {
      for (int x = 0; x < d.Width; ++x) {
        canvas[static_cast<size_t>(d.Top + y) * out.width + d.Left + x] =
            image.RasterBits[static_cast<size_t>(y) * d.Width + x];
      }
    }
    out.frames.push_back(canvas);
    out.delays.push_back(control.DelayTime);
  }
  DGifCloseFile(gif, &error);
  return out;
}

// A noise band that changes every frame and a bar that moves, on the preview background.
std::vector<RgbImage> TestFrames(int w, int h, int n) {
  std::mt19937 rng(3);
  std::uniform_int_distribution<int> byte(0, 255);
  std::vector<RgbImage> frames;
  for (int f = 0; f < n; ++f) {
    RgbImage img(w, h, {28, 28, 34});
    for (int y = 0; y < h; ++y) {
      for (int x = 0; x < w; ++x) {
        uint8_t* p = img.at(x, y);
        if (y < h / 3) {
          p[0] = static_cast<uint8_t>(byte(rng));
          p[1] = static_cast<uint8_t>(byte(rng));
          p[2] = static_cast<uint8_t>(byte(rng));
        } else if (std::abs(x - (10 + 7 * f)) < 5) {
          p[0] = 255, p[1] = 130, p[2] = 70;
        }
      }
    }
    frames.push_back(img);
  }
  return frames;
}

TEST(GifWriterTest, PaletteMapsColoursToTheirNearestEntry) {
  ASSERT_EQ(GifPalette().size(), 256u);
  for (int i = 0; i < 256; ++i) {
    const Rgb& c = GifPalette()[i];
    EXPECT_EQ(GifPalette()[NearestPaletteIndex(c.r, c.g, c.b)].r, c.r);
  }
  EXPECT_EQ(NearestPaletteIndex(28, 28, 34), 252);  // the preview background is exact
}

TEST(GifWriterTest, EveryFrameDecodesToItsPaletteMapping) {
  const int w = 96, h = 64, n = 6;
  const std::vector<RgbImage> frames = TestFrames(w, h, n);
  TempDir dir("gif");
  const std::string path = dir.File("test.gif");
  ASSERT_OK_AND_ASSIGN(std::unique_ptr<GifWriter> gif, GifWriter::Create(path, w, h));
  for (int f = 0; f < n; ++f) ASSERT_OK(gif->AddFrame(frames[f], 3 + f % 2));
  EXPECT_FALSE(PathExists(path)) << "the file appears only when complete";
  ASSERT_OK(gif->Finish());
  EXPECT_FALSE(gif->AddFrame(frames[0], 3).ok());

  const DecodedGif decoded = Decode(path);
  EXPECT_EQ(decoded.width, w);
  EXPECT_EQ(decoded.height, h);
  EXPECT_TRUE(decoded.loops);
  ASSERT_EQ(decoded.frames.size(), static_cast<size_t>(n));
  for (int f = 0; f < n; ++f) {
    EXPECT_EQ(decoded.delays[f], 3 + f % 2);
    for (int i = 0; i < w * h; ++i) {
      const uint8_t* p = &frames[f].pixels[3 * i];
      ASSERT_EQ(decoded.frames[f][i], NearestPaletteIndex(p[0], p[1], p[2]))
          << "frame " << f << " pixel " << i;
    }
  }
}

TEST(GifWriterTest, UnchangedFramesStillCarryTheirDelay) {
  TempDir dir("gif");
  const std::string path = dir.File("still.gif");
  const RgbImage frame(32, 16, {28, 28, 34});
  ASSERT_OK_AND_ASSIGN(std::unique_ptr<GifWriter> gif, GifWriter::Create(path, 32, 16));
  for (int f = 0; f < 3; ++f) ASSERT_OK(gif->AddFrame(frame, 5));
  ASSERT_OK(gif->Finish());
  const DecodedGif decoded = Decode(path);
  ASSERT_EQ(decoded.frames.size(), 3u);
  EXPECT_EQ(decoded.delays, (std::vector<int>{5, 5, 5}));
  for (const auto& canvas : decoded.frames) EXPECT_EQ(canvas, decoded.frames[0]);
}

TEST(GifWriterTest, AnUnfinishedWriterLeavesNoFile) {
  TempDir dir("gif");
  const std::string path = dir.File("abandoned.gif");
  {
    ASSERT_OK_AND_ASSIGN(std::unique_ptr<GifWriter> gif, GifWriter::Create(path, 16, 16));
    ASSERT_OK(gif->AddFrame(RgbImage(16, 16), 4));
  }
  EXPECT_FALSE(PathExists(path));
  EXPECT_THAT(GifWriter::Create(path, 0, 16),
              ::bailando::testing::StatusIs(absl::StatusCode::kInvalidArgument));
  EXPECT_THAT(GifWriter::Create(dir.File("no/such/folder.gif"), 16, 16),
              ::bailando::testing::StatusIs(absl::StatusCode::kNotFound));
}

TEST(GifWriterTest, FfmpegDecodesTheSamePixels) {
  ASSERT_FALSE(FindExecutable("ffmpeg").empty())
      << "ffmpeg is not installed (scripts/install-deps.sh installs it)";
  const int w = 96, h = 64, n = 4;
  const std::vector<RgbImage> frames = TestFrames(w, h, n);
  TempDir dir("gif");
  const std::string path = dir.File("ffmpeg.gif"), raw = dir.File("ffmpeg.rgb");
  ASSERT_OK_AND_ASSIGN(std::unique_ptr<GifWriter> gif, GifWriter::Create(path, w, h));
  for (const RgbImage& f : frames) ASSERT_OK(gif->AddFrame(f, 4));
  ASSERT_OK(gif->Finish());
  const std::string command = "ffmpeg -v error -y -i '" + path +
                              "' -f rawvideo -pix_fmt rgb24 -vsync passthrough '" + raw + "'";
  ASSERT_EQ(std::system(command.c_str()), 0) << command;
  ASSERT_OK_AND_ASSIGN(const std::string pixels, ReadFile(raw));
  ASSERT_EQ(pixels.size(), static_cast<size_t>(w) * h * 3 * n);
  for (int f = 0; f < n; ++f) {
    for (int i = 0; i < w * h; ++i) {
      const uint8_t* p = &frames[f].pixels[3 * i];
      const Rgb& expected = GifPalette()[NearestPaletteIndex(p[0], p[1], p[2])];
      const size_t at = (static_cast<size_t>(f) * w * h + i) * 3;
      ASSERT_EQ(static_cast<uint8_t>(pixels[at]), expected.r) << "frame " << f << " pixel " << i;
      ASSERT_EQ(static_cast<uint8_t>(pixels[at + 1]), expected.g);
      ASSERT_EQ(static_cast<uint8_t>(pixels[at + 2]), expected.b);
    }
  }
}

}  // namespace
}  // namespace bailando::render
