// The features step on the real music front end: shapes and frame
// counts agree with the dance, the 60 fps beats land on the clips' true beats, and adding features
// later gives the same bytes as computing them during generation.
#include <unistd.h>

#include <filesystem>

#include "core/audio/music_features.h"
#include "core/common/file_io.h"
#include "core/common/npy.h"
#include "core/corpus/corpus_features.h"
#include "core/corpus/corpus_writer.h"
#include "gtest/gtest.h"
#include "tests/support/temp_dir.h"

namespace bailando::corpus {
namespace {

namespace fs = std::filesystem;

std::string ReadBytes(const std::string& path) { return ReadFile(path).value_or(""); }

class CorpusFeaturesTest : public ::testing::Test {
 protected:
  CorpusOptions Tiny(const std::string& name, bool features) const {
    CorpusOptions o;
    o.out_dir = (root_ / name).string();
    o.seed = 21;
    o.num_train_clips = 1;
    o.num_heldout_clips = 1;
    o.min_seconds = 8;
    o.max_seconds = 10;
    o.compute_features = features;
    return o;
  }
  testing::TempDir temp_{"corpus-features"};
  const fs::path root_ = temp_.path();
};

TEST_F(CorpusFeaturesTest, FeaturesMatchTheDanceFramesAndTheBeats) {
  const CorpusOptions options = Tiny("a", true);
  auto written = GenerateCorpus(options);
  ASSERT_TRUE(written.ok()) << written.status();
  auto index = ReadCorpusIndex(options.out_dir);
  ASSERT_TRUE(index.ok()) << index.status();
  EXPECT_EQ(index->features_front_end, kFeatureFrontEndName);
  for (const ClipRecord& clip : index->clips) {
    SCOPED_TRACE(clip.id);
    ASSERT_TRUE(clip.has_features);
    auto data = LoadClip(options.out_dir, clip);  // checks (T/8, 438) and (T,) against the record
    ASSERT_TRUE(data.ok()) << data.status();
    const int frames = clip.num_music_frames;
    // The MFCCs vary over the clip and the chroma is normalised per frame (max 1 where not silent).
    double mfcc0_min = 1e9, mfcc0_max = -1e9;
    int chroma_frames = 0;
    for (int t = 0; t < frames; ++t) {
      const double* row = &data->features[static_cast<size_t>(t) * kMusicFeatureDim];
      mfcc0_min = std::min(mfcc0_min, row[0]);
      mfcc0_max = std::max(mfcc0_max, row[0]);
      double chroma_max = 0;
      for (int c = 40; c < 52; ++c) chroma_max = std::max(chroma_max, row[c]);
      chroma_frames += std::abs(chroma_max - 1.0) < 1e-6;
    }
    EXPECT_GT(mfcc0_max - mfcc0_min, 50);
    EXPECT_GT(chroma_frames, frames * 9 / 10);
    // Detected 60 fps beats sit on the true beats (or on every other one at fast tempi).
    int detected = 0, on_a_beat = 0;
    for (int f = 0; f < clip.num_dance_frames; ++f) {
      if (data->beat60[f] == 0) continue;
      ++detected;
      for (int64_t b : data->beats.frames60) on_a_beat += std::abs(b - f) <= 3;
    }
    EXPECT_GE(detected, clip.num_beats / 3);
    EXPECT_GE(on_a_beat, detected * 8 / 10) << on_a_beat << " of " << detected << " detected beats";
  }
}

TEST_F(CorpusFeaturesTest, AddingFeaturesLaterGivesTheSameBytes) {
  const CorpusOptions inline_features = Tiny("inline", true);
  const CorpusOptions later = Tiny("later", false);
  ASSERT_TRUE(GenerateCorpus(inline_features).ok());
  ASSERT_TRUE(GenerateCorpus(later).ok());
  auto before = ReadCorpusIndex(later.out_dir);
  ASSERT_TRUE(before.ok());
  EXPECT_TRUE(before->features_front_end.empty());
  ASSERT_TRUE(ComputeCorpusFeatures(later.out_dir, /*recompute=*/false, 2).ok());
  auto after = ReadCorpusIndex(later.out_dir);
  ASSERT_TRUE(after.ok());
  for (const ClipRecord& clip : after->clips) {
    EXPECT_TRUE(clip.has_features);
    for (const char* file : {kFeaturesFile, kBeat60File, kFeaturesMetadataFile}) {
      EXPECT_EQ(ReadBytes(ClipDir(later.out_dir, clip) + "/" + file),
                ReadBytes(ClipDir(inline_features.out_dir, clip) + "/" + file))
          << clip.id << "/" << file;
    }
  }
  EXPECT_EQ(ReadBytes(later.out_dir + "/index.json"),
            ReadBytes(inline_features.out_dir + "/index.json"));
  // Nothing left to do: the clips already have features.
  int redone = 0;
  ASSERT_TRUE(
      ComputeCorpusFeatures(later.out_dir, false, 2, [&](const ClipRecord&, double, int, int) {
        ++redone;
      }).ok());
  EXPECT_EQ(redone, 0);
}

}  // namespace
}  // namespace bailando::corpus
