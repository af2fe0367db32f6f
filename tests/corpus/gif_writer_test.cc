// The GIF encoder: file structure, an independent LZW decode of every frame, and (when ffmpeg is
// installed) a decode by ffmpeg itself.
#include "core/corpus/gif_writer.h"

#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/corpus/random.h"
#include "core/corpus/video_writer.h"
#include "gtest/gtest.h"

namespace bailando::corpus {
namespace {

namespace fs = std::filesystem;

// A reference GIF LZW decoder written from the specification, independent of the encoder.
std::vector<uint8_t> LzwDecode(const std::vector<uint8_t>& data, int min_code_size) {
  const int clear = 1 << min_code_size, end = clear + 1;
  std::vector<std::vector<uint8_t>> table;
  auto reset = [&] {
    table.assign(clear + 2, {});
    for (int i = 0; i < clear; ++i) table[i] = {static_cast<uint8_t>(i)};
  };
  reset();
  int code_size = min_code_size + 1;
  size_t bit = 0;
  std::vector<uint8_t> out;
  int previous = -1;
  while (bit + code_size <= data.size() * 8) {
    int code = 0;
    for (int b = 0; b < code_size; ++b, ++bit) code |= ((data[bit / 8] >> (bit % 8)) & 1) << b;
    if (code == clear) {
      reset();
      code_size = min_code_size + 1;
      previous = -1;
      continue;
    }
    if (code == end) return out;
    std::vector<uint8_t> entry;
    if (code < static_cast<int>(table.size())) {
      entry = table[code];
    } else if (code == static_cast<int>(table.size()) && previous >= 0) {
      entry = table[previous];
      entry.push_back(table[previous][0]);
    } else {
      ADD_FAILURE() << "invalid LZW code " << code;
      return out;
    }
    out.insert(out.end(), entry.begin(), entry.end());
    if (previous >= 0 && table.size() < 4096) {
      std::vector<uint8_t> added = table[previous];
      added.push_back(entry[0]);
      table.push_back(added);
      if (table.size() == (1u << code_size) && code_size < 12) ++code_size;
    }
    previous = code;
  }
  ADD_FAILURE() << "LZW data ended without an end code";
  return out;
}

struct DecodedGif {
  int width = 0, height = 0;
  bool loops = false;
  std::vector<std::vector<uint8_t>> frames;  // full-canvas palette indices
  std::vector<int> delays;
};

int Le16(const std::string& s, size_t pos) {
  return static_cast<uint8_t>(s[pos]) | (static_cast<uint8_t>(s[pos + 1]) << 8);
}

// Parses every block of the file; any structural error fails the test.
DecodedGif ParseGif(const std::string& s) {
  DecodedGif gif;
  EXPECT_EQ(s.substr(0, 6), "GIF89a");
  gif.width = Le16(s, 6);
  gif.height = Le16(s, 8);
  EXPECT_EQ(static_cast<uint8_t>(s[10]), 0xF7);  // global colour table of 256 entries
  size_t pos = 13 + 3 * 256;
  std::vector<uint8_t> canvas(static_cast<size_t>(gif.width) * gif.height, 0);
  int delay = -1;
  while (pos < s.size()) {
    const uint8_t block = s[pos++];
    if (block == 0x3B) {
      EXPECT_EQ(pos, s.size()) << "bytes after the trailer";
      return gif;
    }
    if (block == 0x21) {
      const uint8_t label = s[pos++];
      std::string payload;
      for (uint8_t n = s[pos++]; n != 0; n = s[pos++]) {
        payload += s.substr(pos, n);
        pos += n;
      }
      if (label == 0xFF && payload.substr(0, 11) == "NETSCAPE2.0") gif.loops = true;
      if (label == 0xF9) {
        EXPECT_EQ(payload.size(), 4u);
        delay = Le16(payload, 1);
      }
      continue;
    }
    EXPECT_EQ(block, 0x2C) << "unknown block at byte " << pos - 1;
    if (block != 0x2C) return gif;
    const int left = Le16(s, pos), top = Le16(s, pos + 2), w = Le16(s, pos + 4),
              h = Le16(s, pos + 6);
    EXPECT_EQ(static_cast<uint8_t>(s[pos + 8]), 0);  // no local table, not interlaced
    pos += 9;
    EXPECT_LE(left + w, gif.width);
    EXPECT_LE(top + h, gif.height);
    const int min_code_size = static_cast<uint8_t>(s[pos++]);
    std::vector<uint8_t> data;
    for (uint8_t n = s[pos++]; n != 0; n = s[pos++]) {
      data.insert(data.end(), s.begin() + pos, s.begin() + pos + n);
      pos += n;
    }
    const std::vector<uint8_t> pixels = LzwDecode(data, min_code_size);
    EXPECT_EQ(pixels.size(), static_cast<size_t>(w) * h);
    for (int y = 0; y < h && static_cast<size_t>(y) * w < pixels.size(); ++y) {
      for (int x = 0; x < w; ++x)
        canvas[static_cast<size_t>(top + y) * gif.width + left + x] = pixels[y * w + x];
    }
    gif.frames.push_back(canvas);
    gif.delays.push_back(delay);
  }
  ADD_FAILURE() << "no trailer";
  return gif;
}

// Frames with flat areas (long LZW runs), noise (a full code table, so clear codes), and motion.
std::vector<RgbImage> TestFrames(int w, int h, int n) {
  Random rng(3);
  std::vector<RgbImage> frames;
  for (int f = 0; f < n; ++f) {
    RgbImage img(w, h, {28, 28, 34});
    for (int y = 0; y < h; ++y) {
      for (int x = 0; x < w; ++x) {
        uint8_t* p = img.at(x, y);
        if (y < h / 3) {  // noise band, changes every frame
          p[0] = static_cast<uint8_t>(rng.UniformInt(0, 255));
          p[1] = static_cast<uint8_t>(rng.UniformInt(0, 255));
          p[2] = static_cast<uint8_t>(rng.UniformInt(0, 255));
        } else if (std::abs(x - (10 + 7 * f)) < 5) {  // a moving bar
          p[0] = 255, p[1] = 130, p[2] = 70;
        }
      }
    }
    frames.push_back(img);
  }
  return frames;
}

std::string TempPath(const std::string& name) {
  return (fs::temp_directory_path() / (std::to_string(getpid()) + "_" + name)).string();
}

std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(GifWriterTest, PaletteMapsColoursToTheirNearestEntry) {
  ASSERT_EQ(GifPalette().size(), 256u);
  for (int i = 0; i < 256; ++i) {
    const Rgb& c = GifPalette()[i];
    EXPECT_EQ(GifPalette()[NearestPaletteIndex(c.r, c.g, c.b)].r, c.r);
  }
  EXPECT_EQ(NearestPaletteIndex(28, 28, 34), 252);  // the preview background is exact
}

TEST(GifWriterTest, FileStructureAndEveryFrameDecode) {
  const int w = 96, h = 64, n = 6;
  const std::vector<RgbImage> frames = TestFrames(w, h, n);
  const std::string path = TempPath("test.gif");
  auto gif = GifWriter::Create(path, w, h);
  ASSERT_TRUE(gif.ok()) << gif.status();
  for (int f = 0; f < n; ++f) ASSERT_TRUE((*gif)->AddFrame(frames[f], 3 + f % 2).ok());
  ASSERT_TRUE((*gif)->Finish().ok());
  EXPECT_FALSE((*gif)->AddFrame(frames[0], 3).ok());

  const DecodedGif decoded = ParseGif(ReadFile(path));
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
  std::remove(path.c_str());
}

TEST(GifWriterTest, LzwHandlesEmptyAndTableOverflowingInput) {
  EXPECT_TRUE(LzwDecode(LzwEncode({}), 8).empty());
  Random rng(1);
  std::vector<uint8_t> noise(50000);
  for (uint8_t& v : noise) v = static_cast<uint8_t>(rng.UniformInt(0, 255));
  EXPECT_EQ(LzwDecode(LzwEncode(noise), 8), noise);
  std::vector<uint8_t> flat(100000, 7);
  const std::vector<uint8_t> packed = LzwEncode(flat);
  EXPECT_LT(packed.size(), 1000u);
  EXPECT_EQ(LzwDecode(packed, 8), flat);
}

TEST(GifWriterTest, FfmpegDecodesTheSamePixels) {
  if (FindExecutable("ffmpeg").empty()) GTEST_SKIP() << "ffmpeg not installed";
  const int w = 96, h = 64, n = 4;
  const std::vector<RgbImage> frames = TestFrames(w, h, n);
  const std::string path = TempPath("ffmpeg.gif"), raw = TempPath("ffmpeg.rgb");
  auto gif = GifWriter::Create(path, w, h);
  ASSERT_TRUE(gif.ok());
  for (const RgbImage& f : frames) ASSERT_TRUE((*gif)->AddFrame(f, 4).ok());
  ASSERT_TRUE((*gif)->Finish().ok());
  const std::string command = "ffmpeg -v error -y -i '" + path +
                              "' -f rawvideo -pix_fmt rgb24 -vsync passthrough '" + raw + "'";
  ASSERT_EQ(std::system(command.c_str()), 0) << command;
  const std::string pixels = ReadFile(raw);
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
  std::remove(path.c_str());
  std::remove(raw.c_str());
}

}  // namespace
}  // namespace bailando::corpus
