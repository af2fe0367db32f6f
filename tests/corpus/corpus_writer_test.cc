// Corpus generation end to end on a tiny corpus: the layout round-trips, the arrays agree in shape
// and timing, the audio decodes, and the bytes are a function of the seed alone.
#include "core/corpus/corpus_writer.h"

#include <sndfile.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <set>

#include "core/common/file_io.h"
#include "core/corpus/corpus_features.h"
#include "core/corpus/skeleton.h"
#include "gtest/gtest.h"
#include "tests/support/temp_dir.h"

namespace bailando::corpus {
namespace {

namespace fs = std::filesystem;

std::string ReadBytes(const std::string& path) { return ReadFile(path).value_or(""); }

class CorpusWriterTest : public ::testing::Test {
 protected:
  CorpusOptions Tiny(const std::string& name, uint64_t seed) const {
    CorpusOptions o;
    o.out_dir = (root_ / name).string();
    o.seed = seed;
    o.num_train_clips = 3;
    o.num_validation_clips = 1;
    o.num_heldout_clips = 2;
    o.min_seconds = 4;
    o.max_seconds = 6;
    o.compute_features = false;
    o.threads = 2;
    return o;
  }

  testing::TempDir temp_{"corpus"};
  const fs::path root_ = temp_.path();
};

TEST_F(CorpusWriterTest, LayoutRoundTripsWithConsistentShapes) {
  CorpusOptions options = Tiny("a", 5);
  options.three_four_probability = 0.5;
  auto written = GenerateCorpus(options);
  ASSERT_TRUE(written.ok()) << written.status();
  auto index = ReadCorpusIndex(options.out_dir);
  ASSERT_TRUE(index.ok()) << index.status();
  EXPECT_EQ(index->generator_version, kGeneratorVersion);
  EXPECT_EQ(index->corpus_seed, 5u);
  ASSERT_EQ(index->joint_names.size(), 24u);
  EXPECT_EQ(index->joint_names[16], "left_shoulder");
  EXPECT_EQ(index->joint_parents[16], 13);
  ASSERT_EQ(index->clips.size(), 6u);
  std::set<uint64_t> seeds;
  for (const ClipRecord& clip : index->clips) {
    SCOPED_TRACE(clip.id);
    seeds.insert(clip.seed);
    EXPECT_EQ(clip.split, clip.id.substr(0, clip.id.find('_')));
    EXPECT_TRUE(IsCorpusSplit(clip.split)) << clip.split;
    const auto& bands = clip.split == "train" ? TrainTempoBands() : HeldoutTempoBands();
    bool in_band = false;
    for (const auto& [lo, hi] : bands) in_band |= clip.bpm >= lo && clip.bpm < hi;
    EXPECT_TRUE(in_band) << clip.bpm;
    EXPECT_EQ(clip.num_dance_frames, 8 * clip.num_music_frames);
    EXPECT_NEAR(clip.duration_seconds, (clip.num_music_frames - 0.1) / 7.5, 1e-9);
    EXPECT_FALSE(clip.has_features);

    auto data = LoadClip(options.out_dir, clip);
    ASSERT_TRUE(data.ok()) << data.status();
    EXPECT_EQ(data->dance.size(), static_cast<size_t>(clip.num_dance_frames) * 24 * 3);
    ASSERT_EQ(static_cast<int>(data->beats.seconds.size()), clip.num_beats);
    for (size_t b = 0; b < data->beats.seconds.size(); ++b) {
      EXPECT_EQ(data->beats.frames60[b], std::llround(data->beats.seconds[b] * 60));
      EXPECT_LT(data->beats.frames60[b], clip.num_dance_frames);
      EXPECT_EQ(data->beats.downbeat[b], b % clip.beats_per_bar == 0);
      if (b > 0) {
        EXPECT_NEAR(data->beats.seconds[b] - data->beats.seconds[b - 1], 60.0 / clip.bpm, 1e-9);
      }
    }

    // The audio decodes to exactly the clip's duration, in the recorded format.
    const std::string audio = ClipDir(options.out_dir, clip) + "/" + clip.audio_file;
    SF_INFO info{};
    SNDFILE* file = sf_open(audio.c_str(), SFM_READ, &info);
    ASSERT_NE(file, nullptr) << sf_strerror(nullptr);
    sf_close(file);
    EXPECT_EQ(info.samplerate, clip.sample_rate);
    EXPECT_EQ(info.channels, 2);
    EXPECT_EQ(info.frames, std::llround(clip.duration_seconds * clip.sample_rate));
    const bool flac = (info.format & SF_FORMAT_TYPEMASK) == SF_FORMAT_FLAC;
    EXPECT_EQ(flac, clip.audio_encoding.rfind("flac", 0) == 0);
  }
  EXPECT_EQ(seeds.size(), 6u);
}

TEST_F(CorpusWriterTest, SameSeedGivesIdenticalBytesOtherSeedDiffers) {
  CorpusOptions a = Tiny("a", 9), b = Tiny("b", 9), c = Tiny("c", 10);
  b.threads = 1;  // the thread count must not matter
  a.encoding = b.encoding = c.encoding = std::nullopt;
  ASSERT_TRUE(GenerateCorpus(a).ok());
  ASSERT_TRUE(GenerateCorpus(b).ok());
  ASSERT_TRUE(GenerateCorpus(c).ok());
  auto index_a = ReadCorpusIndex(a.out_dir);
  auto index_c = ReadCorpusIndex(c.out_dir);
  ASSERT_TRUE(index_a.ok() && index_c.ok());
  std::set<std::string> encodings;
  for (size_t i = 0; i < index_a->clips.size(); ++i) {
    const ClipRecord& clip = index_a->clips[i];
    encodings.insert(clip.audio_encoding);
    for (const std::string& file :
         {clip.audio_file, std::string(kDanceFile), std::string(kClipMetadataFile)}) {
      const std::string bytes_a = ReadBytes(ClipDir(a.out_dir, clip) + "/" + file);
      ASSERT_FALSE(bytes_a.empty());
      EXPECT_EQ(bytes_a, ReadBytes(ClipDir(b.out_dir, clip) + "/" + file))
          << clip.id << "/" << file;
    }
    const ClipRecord& other = index_c->clips[i];
    EXPECT_NE(ReadBytes(ClipDir(a.out_dir, clip) + "/" + kDanceFile),
              ReadBytes(ClipDir(c.out_dir, other) + "/" + kDanceFile));
    EXPECT_NE(clip.seed, other.seed);
  }
  EXPECT_EQ(ReadBytes(a.out_dir + "/index.json"), ReadBytes(b.out_dir + "/index.json"));
}

TEST_F(CorpusWriterTest, EveryAudioEncodingIsWrittenAndDecodable) {
  for (AudioEncoding e : {AudioEncoding::kFlac16, AudioEncoding::kFlac24, AudioEncoding::kWavPcm16,
                          AudioEncoding::kWavFloat}) {
    CorpusOptions o = Tiny(AudioEncodingName(e), 3);
    o.num_train_clips = 1;
    o.num_heldout_clips = 0;
    o.encoding = e;
    auto index = GenerateCorpus(o);
    ASSERT_TRUE(index.ok()) << index.status();
    const ClipRecord& clip = index->clips[0];
    EXPECT_EQ(clip.audio_encoding, AudioEncodingName(e));
    SF_INFO info{};
    SNDFILE* file =
        sf_open((ClipDir(o.out_dir, clip) + "/" + clip.audio_file).c_str(), SFM_READ, &info);
    ASSERT_NE(file, nullptr);
    std::vector<float> samples(info.frames * info.channels);
    EXPECT_EQ(sf_readf_float(file, samples.data(), info.frames), info.frames);
    sf_close(file);
    float peak = 0;
    for (float v : samples) peak = std::max(peak, std::abs(v));
    EXPECT_NEAR(peak, 0.891, 0.002) << AudioEncodingName(e);
  }
}

TEST_F(CorpusWriterTest, RefusesToOverwriteAndRejectsBadOptions) {
  CorpusOptions o = Tiny("a", 1);
  o.num_train_clips = 1;
  o.num_heldout_clips = 0;
  ASSERT_TRUE(GenerateCorpus(o).ok());
  EXPECT_EQ(GenerateCorpus(o).status().code(), absl::StatusCode::kAlreadyExists);
  // Overwriting a bigger corpus removes the clips the new one does not have, and only those.
  o.overwrite = true;
  o.num_train_clips = 2;
  ASSERT_TRUE(GenerateCorpus(o).ok());
  ASSERT_TRUE(WriteFileAtomically(o.out_dir + "/notes.txt", "kept").ok());
  o.num_train_clips = 1;
  EXPECT_TRUE(GenerateCorpus(o).ok());
  EXPECT_TRUE(fs::exists(o.out_dir + "/train_0000/dance.npy"));
  EXPECT_FALSE(fs::exists(o.out_dir + "/train_0001"));
  EXPECT_TRUE(fs::exists(o.out_dir + "/notes.txt"));

  CorpusOptions bad = Tiny("bad", 1);
  bad.num_train_clips = bad.num_validation_clips = bad.num_heldout_clips = 0;
  EXPECT_EQ(GenerateCorpus(bad).status().code(), absl::StatusCode::kInvalidArgument);
  bad = Tiny("bad", 1);
  bad.min_seconds = 0.5;
  EXPECT_EQ(GenerateCorpus(bad).status().code(), absl::StatusCode::kInvalidArgument);
  bad = Tiny("bad", 1);
  bad.num_validation_clips = -1;
  EXPECT_EQ(GenerateCorpus(bad).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_FALSE(ReadCorpusIndex((root_ / "missing").string()).ok());
}

TEST(CorpusClipSpecsTest, ASplitsClipsDoNotDependOnTheOtherSplitsCounts) {
  CorpusOptions few, many;
  few.num_train_clips = 2;
  few.num_heldout_clips = 2;
  many = few;
  many.num_validation_clips = 3;
  const std::vector<ClipSpec> a = CorpusClipSpecs(few), b = CorpusClipSpecs(many);
  ASSERT_EQ(a.size(), 4u);
  ASSERT_EQ(b.size(), 7u);
  std::set<uint64_t> seeds;
  for (const ClipSpec& spec : b) seeds.insert(spec.seed);
  EXPECT_EQ(seeds.size(), b.size()) << "two clips share a seed";
  for (const ClipSpec& spec : a) {
    const auto same = std::find_if(b.begin(), b.end(), [&](const ClipSpec& other) {
      return other.id == spec.id && other.seed == spec.seed && other.split == spec.split;
    });
    EXPECT_NE(same, b.end()) << spec.id;
  }
  EXPECT_EQ(b[2].id, "validation_0000");
  EXPECT_EQ(b[2].plan.bpm_bands, HeldoutTempoBands());
}

TEST_F(CorpusWriterTest, IndexReaderNamesTheBrokenField) {
  CorpusOptions o = Tiny("a", 1);
  o.num_train_clips = 1;
  o.num_heldout_clips = 0;
  ASSERT_TRUE(GenerateCorpus(o).ok());
  std::string text = ReadBytes(o.out_dir + "/index.json");
  const std::string field = "\"num_music_frames\":";
  const size_t pos = text.find(field);
  ASSERT_NE(pos, std::string::npos);
  text.insert(pos + field.size(), "\"x\",\"ignored\":");
  ASSERT_TRUE(WriteFileAtomically(o.out_dir + "/index.json", text).ok());
  auto index = ReadCorpusIndex(o.out_dir);
  ASSERT_FALSE(index.ok());
  EXPECT_NE(index.status().message().find("num_music_frames"), std::string::npos) << index.status();
}

TEST_F(CorpusWriterTest, IndexReaderRefusesUnknownFields) {
  CorpusOptions o = Tiny("a", 1);
  o.num_train_clips = 1;
  o.num_heldout_clips = 0;
  ASSERT_TRUE(GenerateCorpus(o).ok());
  std::string text = ReadBytes(o.out_dir + "/index.json");
  text.insert(text.find('{') + 1, "\"dance_fsp\": 60,");
  ASSERT_TRUE(WriteFileAtomically(o.out_dir + "/index.json", text).ok());
  auto index = ReadCorpusIndex(o.out_dir);
  ASSERT_FALSE(index.ok());
  EXPECT_NE(index.status().message().find("'dance_fsp' is not a known key"), std::string::npos)
      << index.status();
}

}  // namespace
}  // namespace bailando::corpus
