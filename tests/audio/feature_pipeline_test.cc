// Stage (a) of the spec's test plan: each fixture clip's audio.npy straight into the DSP, every
// intermediate compared with the librosa 0.8.1 reference dumps within the spec's tolerance table
// (section 13), for both profiles. Prints one "agreement" line per intermediate for the docs.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <string>
#include <tuple>

#include "core/audio/feature_pipeline.h"
#include "gtest/gtest.h"
#include "nlohmann/json.hpp"
#include "tests/audio/fixture_util.h"

namespace bailando::audio {
namespace {

using testing::FixtureClips;
using testing::FixtureDir;
using testing::FixtureExists;
using testing::LoadFixture;
using testing::MaxAbsDiff;
using testing::ToDoubles;

// Spec section 13, "expected tolerance for a faithful port".
constexpr double kMelDbTol = 1e-4;  // dB
constexpr double kMfccTol = 2e-4;   // values up to +-900
constexpr double kDeltaTol = 2e-4;
constexpr double kHpssTol = 1e-6;
constexpr double kChromaTol = 1e-4;  // given tau matches exactly
constexpr double kCqtTol = 1e-4;     // chroma is a normalised sum of these
// Onset: exact zeros where the reference is 0; 1e-5 at 7.5 fps as the spec says. At 60 fps the
// flux subtracts float32 dB values of 64-128 dB whose spacing is 7.6e-6, and numpy's SIMD log10f
// differs from glibc's by one ulp in about half of the cases, so two-ulp differences (1.5e-5) are
// float32 noise; the spec's own float64 port measured 1.1e-5 there.
constexpr double kOnsetTol = 1e-5;
constexpr double kOnsetTol60 = 2e-5;
// onset_melspec_db is a diagnostic dump (not in the spec's table): quiet bands of the percussive
// part carry the HPSS's float32 differences, ~3e-4 dB at -60 dB.
constexpr double kOnsetMelDbTol = 1e-3;
constexpr double kTempogramTol = 1e-6;  // and exact zero columns
constexpr double kBeatScoreRelTol = 1e-4;

struct Case {
  FeatureProfile profile;
  std::string clip;
};

std::string CaseName(const ::testing::TestParamInfo<Case>& info) {
  return std::string(info.param.profile == FeatureProfile::k60Fps ? "fps60_" : "fps7_5_") +
         info.param.clip;
}

class FeaturePipelineFixtureTest : public ::testing::TestWithParam<Case> {
 protected:
  void SetUp() override {
    const Case& c = GetParam();
    sixty_ = c.profile == FeatureProfile::k60Fps;
    dir_ = FixtureDir(sixty_, c.clip);
    std::ifstream meta_file(dir_ + "/meta.json");
    ASSERT_TRUE(meta_file) << "missing " << dir_ << "/meta.json";
    meta_ = nlohmann::json::parse(meta_file);
    // One pipeline run per clip and profile, shared by the tests of that case.
    static std::map<std::string, FeatureIntermediates>* cache =
        new std::map<std::string, FeatureIntermediates>();
    const std::string key = dir_;
    if (!cache->count(key)) {
      const std::vector<float> signal = LoadFixture(dir_, "audio").ToFloat();
      auto result = RunFeaturePipeline(signal, c.profile);
      ASSERT_TRUE(result.ok()) << result.status();
      (*cache)[key] = *std::move(result);
    }
    r_ = &cache->at(key);
  }

  bool Has(const std::string& name) const { return FixtureExists(dir_ + "/" + name + ".npy"); }

  // Compares `actual` with the fixture `name` (same element count) within atol; returns the error.
  double Compare(const std::string& name, const std::vector<double>& actual, double atol) {
    const NpyArray expected = LoadFixture(dir_, name);
    const std::vector<double> ref = expected.ToDouble();
    EXPECT_EQ(ref.size(), actual.size()) << name << " shape " << expected.ShapeString();
    const double err = MaxAbsDiff(actual, ref);
    EXPECT_LE(err, atol) << name;
    Report(name, err, atol);
    return err;
  }

  // Where the reference is exactly zero the port must be exactly zero too (a discrete decision).
  void ExpectZerosWhereReferenceZero(const std::string& name, const std::vector<double>& actual) {
    const std::vector<double> ref = LoadFixture(dir_, name).ToDouble();
    ASSERT_EQ(ref.size(), actual.size());
    int64_t mismatches = 0, first = -1;
    for (size_t i = 0; i < ref.size(); ++i) {
      if ((ref[i] == 0.0) != (actual[i] == 0.0)) {
        ++mismatches;
        if (first < 0) first = static_cast<int64_t>(i);
      }
    }
    EXPECT_EQ(mismatches, 0) << name << ": zero/non-zero pattern differs, first at index " << first;
  }

  void Report(const std::string& name, double err, double tol) const {
    std::printf("agreement %-5s %-22s %-18s max_abs_err %.3g (tolerance %.0e)\n",
                sixty_ ? "60" : "7.5", GetParam().clip.c_str(), name.c_str(), err, tol);
  }

  bool sixty_ = false;
  std::string dir_;
  nlohmann::json meta_;
  const FeatureIntermediates* r_ = nullptr;
};

TEST_P(FeaturePipelineFixtureTest, ShapesMatchTheReference) {
  EXPECT_EQ(r_->num_samples, meta_["N"].get<int64_t>());
  EXPECT_EQ(r_->num_frames, meta_["T"].get<int64_t>());
  EXPECT_EQ(r_->cqt_n_bins, (sixty_ ? 7 : 5) * 36);
}

TEST_P(FeaturePipelineFixtureTest, MelMfccDelta) {
  if (Has("melspe_db")) Compare("melspe_db", ToDoubles(r_->melspe_db), kMelDbTol);
  Compare("mfcc", ToDoubles(r_->mfcc), kMfccTol);
  Compare("mfcc_delta", ToDoubles(r_->mfcc_delta), kDeltaTol);
}

TEST_P(FeaturePipelineFixtureTest, HarmonicPercussive) {
  if (!Has("harmonic")) GTEST_SKIP() << "no HPSS dump for this clip/profile";
  Compare("harmonic", ToDoubles(r_->harmonic), kHpssTol);
  Compare("percussive", ToDoubles(r_->percussive), kHpssTol);
  // The istft tail: samples from hop * floor(N / hop) on are exactly 0.
  const int64_t tail = r_->params.hop_length * (r_->num_samples / r_->params.hop_length);
  for (int64_t i = tail; i < r_->num_samples; ++i) {
    ASSERT_EQ(r_->harmonic[i], 0.0f) << i;
    ASSERT_EQ(r_->percussive[i], 0.0f) << i;
  }
}

TEST_P(FeaturePipelineFixtureTest, TuningIsExact) {
  const double expected = meta_["tuning_bins36"].get<double>();
  EXPECT_NEAR(r_->tuning, expected, 1e-9) << "tau must be the same histogram bin";
  std::printf("agreement %-5s %-22s %-18s %.2f (reference %.2f)\n", sixty_ ? "60" : "7.5",
              GetParam().clip.c_str(), "tuning", r_->tuning, expected);
}

TEST_P(FeaturePipelineFixtureTest, CqtAndChroma) {
  if (Has("cqt_mag")) Compare("cqt_mag", ToDoubles(r_->cqt_mag), kCqtTol);
  Compare("chroma_cqt", ToDoubles(r_->chroma_cqt), kChromaTol);
}

TEST_P(FeaturePipelineFixtureTest, OnsetStrength) {
  if (Has("onset_melspec_db"))
    Compare("onset_melspec_db", ToDoubles(r_->onset_melspec_db), kOnsetMelDbTol);
  Compare("onset_env", ToDoubles(r_->onset_env), sixty_ ? kOnsetTol60 : kOnsetTol);
  ExpectZerosWhereReferenceZero("onset_env", ToDoubles(r_->onset_env));
  int64_t nonzero = 0;
  for (float v : r_->onset_env) nonzero += v != 0.0f;
  EXPECT_EQ(nonzero, meta_["onset_env_nonzero_frames"].get<int64_t>());
}

TEST_P(FeaturePipelineFixtureTest, Tempogram) {
  if (!Has("tempogram")) GTEST_SKIP() << "no tempogram dump for this clip/profile";
  Compare("tempogram", r_->tempogram, kTempogramTol);
  // Columns are all-or-nothing (section 10): the zero columns must coincide.
  const std::vector<double> ref = LoadFixture(dir_, "tempogram").ToDouble();
  const int64_t T = r_->num_frames;
  for (int64_t t = 0; t < T; ++t) {
    EXPECT_EQ(ref[t] == 0.0, r_->tempogram[t] == 0.0) << "lag-0 entry of column " << t;
  }
}

TEST_P(FeaturePipelineFixtureTest, TempoAndBeats) {
  EXPECT_EQ(r_->beats.bpm, meta_["bpm"].get<double>());
  const std::vector<int64_t> expected_frames = meta_["beat_frames"].get<std::vector<int64_t>>();
  EXPECT_EQ(r_->beats.beat_frames, expected_frames);
  auto frames_npy = LoadFixture(dir_, "beat_frames").ToInt64();
  ASSERT_TRUE(frames_npy.ok());
  EXPECT_EQ(r_->beats.beat_frames, *frames_npy);
  Compare("beats_onehot", r_->beats_onehot, 0.0);
  if (Has("tempo_acf_mean") && !r_->beats.mean_autocorrelation.empty()) {
    Compare("tempo_acf_mean", r_->beats.mean_autocorrelation, kTempogramTol);
  }
  if (meta_.contains("beat_period_frames")) {
    EXPECT_EQ(r_->beats.period, meta_["beat_period_frames"].get<int64_t>());
    EXPECT_EQ(r_->beats.last_beat_before_trim, meta_["last_beat_before_trim"].get<int64_t>());
  }
  if (Has("beat_backlink")) {
    auto backlink = LoadFixture(dir_, "beat_backlink").ToInt64();
    ASSERT_TRUE(backlink.ok());
    EXPECT_EQ(r_->beats.backlink, *backlink);
    for (const char* name : {"beat_localscore", "beat_cumscore"}) {
      const std::vector<double>& actual = std::string(name) == "beat_localscore"
                                              ? r_->beats.local_score
                                              : r_->beats.cumulative_score;
      const std::vector<double> ref = LoadFixture(dir_, name).ToDouble();
      double peak = 0.0;
      for (double v : ref) peak = std::max(peak, std::fabs(v));
      Compare(name, actual, kBeatScoreRelTol * peak);
    }
  }
}

TEST_P(FeaturePipelineFixtureTest, AssembledFeatures) {
  const NpyArray expected = LoadFixture(dir_, "features");
  ASSERT_EQ(expected.shape, (std::vector<int64_t>{r_->num_frames, 438}));
  const std::vector<double> ref = expected.ToDouble();
  ASSERT_EQ(ref.size(), r_->features.size());
  struct Group {
    const char* name;
    int begin, end;
    double tol;
  };
  const Group groups[] = {{"features[mfcc]", 0, 20, kMfccTol},
                          {"features[delta]", 20, 40, kDeltaTol},
                          {"features[chroma]", 40, 52, kChromaTol},
                          {"features[onset]", 52, 53, sixty_ ? kOnsetTol60 : kOnsetTol},
                          {"features[beat]", 53, 54, 0.0},
                          {"features[tempogram]", 54, 438, kTempogramTol}};
  for (const Group& g : groups) {
    double err = 0.0;
    for (int64_t t = 0; t < r_->num_frames; ++t) {
      for (int c = g.begin; c < g.end; ++c) {
        err = std::max(err, std::fabs(r_->features[t * 438 + c] - ref[t * 438 + c]));
      }
    }
    EXPECT_LE(err, g.tol) << g.name;
    Report(g.name, err, g.tol);
  }
}

std::vector<Case> AllCases() {
  std::vector<Case> cases;
  for (FeatureProfile p : {FeatureProfile::k7_5Fps, FeatureProfile::k60Fps}) {
    for (const std::string& clip : FixtureClips()) cases.push_back({p, clip});
  }
  return cases;
}

INSTANTIATE_TEST_SUITE_P(Fixtures, FeaturePipelineFixtureTest, ::testing::ValuesIn(AllCases()),
                         CaseName);

}  // namespace
}  // namespace bailando::audio

namespace bailando::audio {
namespace {

// The thread count must not change a single bit: the HPSS overlap-add and the tempo average are
// summed in a fixed order however the frames are split.
TEST(FeaturePipelineDeterminismTest, ResultsDoNotDependOnTheThreadCount) {
  for (FeatureProfile profile : {FeatureProfile::k7_5Fps, FeatureProfile::k60Fps}) {
    const std::string dir = FixtureDir(profile == FeatureProfile::k60Fps, "synth120");
    const std::vector<float> signal = LoadFixture(dir, "audio").ToFloat();
    std::vector<FeatureIntermediates> runs;
    for (int threads : {1, 2, 3}) {
      PipelineOptions options;
      options.num_threads = threads;
      auto r = RunFeaturePipeline(signal, profile, options);
      ASSERT_TRUE(r.ok()) << r.status();
      runs.push_back(*std::move(r));
    }
    for (size_t i = 1; i < runs.size(); ++i) {
      EXPECT_EQ(runs[i].features, runs[0].features) << "threads run " << i;
      EXPECT_EQ(runs[i].harmonic, runs[0].harmonic) << "threads run " << i;
      EXPECT_EQ(runs[i].percussive, runs[0].percussive) << "threads run " << i;
      EXPECT_EQ(runs[i].beats.mean_autocorrelation, runs[0].beats.mean_autocorrelation);
    }
  }
}

}  // namespace
}  // namespace bailando::audio
