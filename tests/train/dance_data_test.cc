// Clips: model-space conversion, validation and alignment, and the Bailando JSON layout reader.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "core/common/file_io.h"
#include "core/train/bailando_reader.h"
#include "core/train/dance_clip.h"
#include "core/train/dataset.h"
#include "tests/support/temp_dir.h"

namespace bailando::train {
namespace {

namespace fs = std::filesystem;

DanceClip MakeClip(int64_t music_frames, int64_t dance_frames) {
  DanceClip c;
  c.name = "clip";
  c.num_frames = dance_frames;
  c.num_music_frames = music_frames;
  c.joints.resize(dance_frames * 72);
  for (int64_t f = 0; f < dance_frames; ++f) {
    for (int j = 0; j < 24; ++j) {
      c.joints[f * 72 + 3 * j] = 0.01f * static_cast<float>(f) + 0.1f * static_cast<float>(j);
      c.joints[f * 72 + 3 * j + 1] = 0.9f + 0.02f * static_cast<float>(j);
      c.joints[f * 72 + 3 * j + 2] = std::sin(0.1f * static_cast<float>(f));
    }
  }
  c.music.assign(music_frames * kMusicFeatureDim, 0.5f);
  c.beat60.assign(dance_frames, 0.0f);
  return c;
}

TEST(ModelSpace, RootVelocityAndRelativeJointsAsTheOriginal) {
  DanceClip c = MakeClip(2, 16);
  std::vector<float> pose = WorldToModelSpace(c.joints, c.num_frames);
  // Channels 0..2: v[i] = p[i+1] - p[i], the last frame repeats the previous velocity.
  EXPECT_NEAR(pose[0], 0.01f, 1e-6);
  EXPECT_NEAR(pose[15 * 72 + 0], 0.01f, 1e-6);
  EXPECT_NEAR(pose[15 * 72 + 2], std::sin(1.5f) - std::sin(1.4f), 1e-6);
  // Joint 5 relative to the root: 0.5 in x, 0.1 in y, 0 in z.
  EXPECT_NEAR(pose[3 * 72 + 15], 0.5f, 1e-6);
  EXPECT_NEAR(pose[3 * 72 + 16], 0.1f, 1e-6);
  EXPECT_NEAR(pose[3 * 72 + 17], 0.0f, 1e-6);
  // And back: integrating from the true first root gives the world positions.
  const float root0[3] = {c.joints[0], c.joints[1], c.joints[2]};
  std::vector<float> world = ModelSpaceToWorldJoints(pose, c.num_frames, root0);
  for (size_t i = 0; i < world.size(); ++i) ASSERT_NEAR(world[i], c.joints[i], 1e-5) << i;
}

TEST(DanceClip, ValidationNamesTheProblem) {
  DanceClip c = MakeClip(2, 16);
  EXPECT_TRUE(ValidateClip(c).ok());
  DanceClip nan = c;
  nan.joints[5 * 72 + 7] = NAN;
  absl::Status s = ValidateClip(nan);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("dance frame 5, joint 2"), std::string::npos) << s;
  DanceClip mm = c;
  mm.joints[0] = 1700.0f * 10;
  EXPECT_NE(ValidateClip(mm).message().find("metres"), std::string::npos);
  DanceClip beats = c;
  beats.beat60[3] = 0.5f;
  EXPECT_FALSE(ValidateClip(beats).ok());
  DanceClip short_music = c;
  short_music.music.resize(10);
  EXPECT_FALSE(ValidateClip(short_music).ok());
}

TEST(DanceClip, AlignmentCutsToTheCommonLength) {
  DanceClip c = MakeClip(5, 30);  // 30 frames = 3 whole codes
  c.beat60.resize(26);            // up to 8 frames short: padded
  ASSERT_TRUE(AlignClip(&c, 2).ok());
  EXPECT_EQ(c.num_music_frames, 3);
  EXPECT_EQ(c.num_frames, 24);
  EXPECT_EQ(c.joints.size(), 24u * 72);
  EXPECT_EQ(c.beat60.size(), 24u);
  DanceClip tiny = MakeClip(5, 30);
  EXPECT_EQ(AlignClip(&tiny, 4).code(), absl::StatusCode::kOutOfRange);
  DanceClip no_beats = MakeClip(5, 40);
  no_beats.beat60.resize(10);
  EXPECT_EQ(AlignClip(&no_beats, 2).code(), absl::StatusCode::kInvalidArgument);
}

// Writes Bailando's layout: DIR/clips/<name>.json (60 fps) and DIR/music/<music>.json (7.5 fps).
class BailandoLayout : public ::testing::Test {
 protected:
  void SetUp() override {
    fs::create_directories(dir_ / "clips");
    fs::create_directories(dir_ / "music");
  }

  static std::string Matrix(int64_t rows, int width, float value, int beat_every = 0) {
    std::string s = "[";
    for (int64_t r = 0; r < rows; ++r) {
      s += r ? ",[" : "[";
      for (int c = 0; c < width; ++c) {
        float v = value + 0.001f * static_cast<float>(r);
        if (width == 438 && c == 53) v = beat_every > 0 && r % beat_every == 0 ? 1.0f : 0.0f;
        s += (c ? "," : "") + std::to_string(v);
      }
      s += "]";
    }
    return s + "]";
  }
  void Write(const fs::path& path, const std::string& text) {
    ASSERT_TRUE(WriteFileAtomically(path.string(), text).ok());
  }

  bailando::testing::TempDir temp_{"bailando-reader"};
  const fs::path dir_ = temp_.path();
};

TEST_F(BailandoLayout, ReadsClipsWithTheirMusicAndBeats) {
  const std::string name = "gBR_sBM_cAll_d04_mBR0_ch01.json";
  Write(dir_ / "clips" / name, "{\"music_array\": " + Matrix(48, 438, 0.0f, 10) +
                                   ", \"dance_array\": " + Matrix(48, 72, 0.2f) + "}");
  Write(dir_ / "music" / "mBR0.json", "{\"music_array\": " + Matrix(7, 438, 1.0f) + "}");
  auto clips = ReadBailandoClips((dir_ / "clips").string(), (dir_ / "music").string());
  ASSERT_TRUE(clips.ok()) << clips.status();
  ASSERT_EQ(clips->size(), 1u);
  const DanceClip& c = (*clips)[0];
  EXPECT_EQ(c.name, name);
  EXPECT_EQ(c.num_frames, 48);
  EXPECT_EQ(c.num_music_frames, 7);
  EXPECT_EQ(c.beat60[10], 1.0f);
  EXPECT_EQ(c.beat60[11], 0.0f);
  EXPECT_NEAR(c.joints[72 + 5], 0.201f, 1e-6);

  DataSpec spec;
  spec.format = DataFormat::kBailando;
  spec.dir = (dir_ / "clips").string();
  spec.music_dir = (dir_ / "music").string();
  auto loaded = LoadClips(spec, 6);  // 48 frames = 6 codes, music 7 -> aligned to 6
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  EXPECT_EQ(loaded->clips[0].num_music_frames, 6);
  auto too_short = LoadClips(spec, 30);
  EXPECT_FALSE(too_short.ok());
  EXPECT_NE(too_short.status().message().find("30 music frames"), std::string::npos)
      << too_short.status();
}

TEST_F(BailandoLayout, BadFilesGiveClearErrors) {
  const std::string name = "gBR_sBM_cAll_d04_mBR0_ch01.json";
  Write(dir_ / "clips" / name, "{\"music_array\": " + Matrix(16, 438, 0.0f) +
                                   ", \"dance_array\": " + Matrix(16, 71, 0.2f) + "}");
  Write(dir_ / "music" / "mBR0.json", "{\"music_array\": " + Matrix(2, 438, 1.0f) + "}");
  auto ragged = ReadBailandoClips((dir_ / "clips").string(), (dir_ / "music").string());
  ASSERT_FALSE(ragged.ok());
  EXPECT_NE(ragged.status().message().find("'dance_array' row 0 has 71 values, expected 72"),
            std::string::npos)
      << ragged.status();

  Write(dir_ / "clips" / name, "{\"music_array\": " + Matrix(16, 438, 0.0f) +
                                   ", \"dance_array\": " + Matrix(16, 72, 0.2f) + "}");
  fs::remove(dir_ / "music" / "mBR0.json");
  auto missing = ReadBailandoClips((dir_ / "clips").string(), (dir_ / "music").string());
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.status().message().find("mBR0.json"), std::string::npos) << missing.status();

  Write(dir_ / "clips" / name, "{not json");
  EXPECT_FALSE(ReadBailandoClips((dir_ / "clips").string(), (dir_ / "music").string()).ok());
  EXPECT_FALSE(BailandoMusicFileName("nounderscore.json").ok());
  EXPECT_EQ(*BailandoMusicFileName("gLH_sBM_cAll_d16_mLH1_ch02.json"), "mLH1.json");
  EXPECT_FALSE(ReadBailandoClips((dir_ / "nope").string(), (dir_ / "music").string()).ok());
}

}  // namespace
}  // namespace bailando::train
