// Every intermediate of the feature pipeline against the librosa 0.8.1 reference data of both
// profiles (tests/data/features*, docs/feature-spec.md section 13 for the tolerances), the DSP
// fed with the reference signal. Prints one "agreement" line per intermediate for the docs.
#include <cmath>
#include <cstdio>
#include <map>
#include <set>
#include <string>

#include "core/audio/feature_pipeline.h"
#include "gtest/gtest.h"
#include "tests/audio/reference_data.h"
#include "tests/support/status_matchers.h"

namespace bailando::audio {
namespace {

using testing::MaxAbsDiff;
using testing::ReferenceClip;
using testing::ReferenceClips;
using testing::ToDoubles;

// docs/feature-spec.md section 13, "expected tolerance for a faithful port".
constexpr double kMelDbTol = 1e-4;  // dB
constexpr double kMfccTol = 2e-4;   // values up to +-900
constexpr double kDeltaTol = 2e-4;
constexpr double kHpssTol = 1e-6;
constexpr double kChromaTol = 1e-4;  // given tau matches exactly
constexpr double kCqtTol = 1e-4;     // chroma is a normalised sum of these
// Onset: exact zeros where the reference is 0; 1e-5 at 7.5 fps as docs/feature-spec.md says. At 60
// fps the flux subtracts float32 dB values of 64-128 dB whose spacing is 7.6e-6, and numpy's SIMD
// log10f differs from glibc's by one ulp in about half of the cases, so two-ulp differences
// (1.5e-5) are float32 noise; the specification's own float64 port measured 1.1e-5 there.
constexpr double kOnsetTol = 1e-5;
constexpr double kOnsetTol60 = 2e-5;
// onset_melspec_db is a diagnostic dump (not in the specification's table): quiet bands of the
// percussive part carry the HPSS's float32 differences, ~3e-4 dB at -60 dB.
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

class FeaturePipelineReferenceTest : public ::testing::TestWithParam<Case> {
 protected:
  void SetUp() override {
    const Case& c = GetParam();
    sixty_ = c.profile == FeatureProfile::k60Fps;
    ASSERT_OK_AND_ASSIGN(ReferenceClip reference, ReferenceClip::Load(c.profile, c.clip));
    reference_.emplace(std::move(reference));
    // One pipeline run per clip and profile, shared by the tests of that case.
    static auto* cache = new std::map<std::string, FeatureIntermediates>();
    const std::string key = reference_->dir();
    if (!cache->count(key)) {
      ASSERT_OK_AND_ASSIGN(const std::vector<float> signal, reference_->Signal());
      ASSERT_OK_AND_ASSIGN(FeatureIntermediates result, RunFeaturePipeline(signal, c.profile));
      (*cache)[key] = std::move(result);
    }
    r_ = &cache->at(key);
  }

  const nlohmann::json& meta() const { return reference_->meta(); }

  bool Stores(const std::string& name) const { return reference_->Stores(name); }

  // Compares `actual` with the reference array `name` (same element count) within atol.
  void Compare(const std::string& name, const std::vector<double>& actual, double atol) {
    ASSERT_OK_AND_ASSIGN(const NpyArray expected, reference_->Array(name));
    const std::vector<double> ref = expected.ToDouble();
    EXPECT_EQ(ref.size(), actual.size()) << name << " shape " << expected.ShapeString();
    const double err = MaxAbsDiff(actual, ref);
    EXPECT_LE(err, atol) << name;
    Report(name, err, atol);
  }

  // Where the reference is exactly zero the port must be exactly zero too (a discrete decision).
  void ExpectZerosWhereReferenceZero(const std::string& name, const std::vector<double>& actual) {
    ASSERT_OK_AND_ASSIGN(const std::vector<double> ref, reference_->Values(name));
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
  std::optional<ReferenceClip> reference_;
  const FeatureIntermediates* r_ = nullptr;
};

TEST_P(FeaturePipelineReferenceTest, ShapesMatchTheReference) {
  EXPECT_EQ(r_->num_samples, meta()["N"].get<int64_t>());
  EXPECT_EQ(r_->num_frames, meta()["T"].get<int64_t>());
  EXPECT_EQ(r_->cqt_n_bins, (sixty_ ? 7 : 5) * 36);
}

TEST_P(FeaturePipelineReferenceTest, MelMfccDelta) {
  if (Stores("melspe_db")) Compare("melspe_db", ToDoubles(r_->melspe_db), kMelDbTol);
  Compare("mfcc", ToDoubles(r_->mfcc), kMfccTol);
  Compare("mfcc_delta", ToDoubles(r_->mfcc_delta), kDeltaTol);
}

TEST_P(FeaturePipelineReferenceTest, HarmonicPercussive) {
  // Sample-domain dumps are stored for every clip at 7.5 fps and for synth120 at 60 fps
  // (tests/data/README.md); ReferenceDataCoversEveryIntermediate checks that coverage.
  if (!Stores("harmonic")) return;
  Compare("harmonic", ToDoubles(r_->harmonic), kHpssTol);
  Compare("percussive", ToDoubles(r_->percussive), kHpssTol);
  // The istft tail: samples from hop * floor(N / hop) on are exactly 0.
  const int64_t tail = r_->params.hop_length * (r_->num_samples / r_->params.hop_length);
  for (int64_t i = tail; i < r_->num_samples; ++i) {
    ASSERT_EQ(r_->harmonic[i], 0.0f) << i;
    ASSERT_EQ(r_->percussive[i], 0.0f) << i;
  }
}

TEST_P(FeaturePipelineReferenceTest, TuningIsExact) {
  const double expected = meta()["tuning_bins36"].get<double>();
  EXPECT_NEAR(r_->tuning, expected, 1e-9) << "tau must be the same histogram bin";
  std::printf("agreement %-5s %-22s %-18s %.2f (reference %.2f)\n", sixty_ ? "60" : "7.5",
              GetParam().clip.c_str(), "tuning", r_->tuning, expected);
}

TEST_P(FeaturePipelineReferenceTest, CqtAndChroma) {
  if (Stores("cqt_mag")) Compare("cqt_mag", ToDoubles(r_->cqt_mag), kCqtTol);
  Compare("chroma_cqt", ToDoubles(r_->chroma_cqt), kChromaTol);
}

TEST_P(FeaturePipelineReferenceTest, OnsetStrength) {
  if (Stores("onset_melspec_db"))
    Compare("onset_melspec_db", ToDoubles(r_->onset_melspec_db), kOnsetMelDbTol);
  Compare("onset_env", ToDoubles(r_->onset_env), sixty_ ? kOnsetTol60 : kOnsetTol);
  ExpectZerosWhereReferenceZero("onset_env", ToDoubles(r_->onset_env));
  int64_t nonzero = 0;
  for (float v : r_->onset_env) nonzero += v != 0.0f;
  EXPECT_EQ(nonzero, meta()["onset_env_nonzero_frames"].get<int64_t>());
}

TEST_P(FeaturePipelineReferenceTest, Tempogram) {
  Compare("tempogram", r_->tempogram, kTempogramTol);
  // Columns are all-or-nothing (docs/feature-spec.md section 10): the zero columns must coincide.
  ASSERT_OK_AND_ASSIGN(const std::vector<double> ref, reference_->Values("tempogram"));
  const int64_t T = r_->num_frames;
  for (int64_t t = 0; t < T; ++t) {
    EXPECT_EQ(ref[t] == 0.0, r_->tempogram[t] == 0.0) << "lag-0 entry of column " << t;
  }
}

TEST_P(FeaturePipelineReferenceTest, TempoAndBeats) {
  EXPECT_EQ(r_->beats.bpm, meta()["bpm"].get<double>());
  const std::vector<int64_t> expected_frames = meta()["beat_frames"].get<std::vector<int64_t>>();
  EXPECT_EQ(r_->beats.beat_frames, expected_frames);
  ASSERT_OK_AND_ASSIGN(const NpyArray frames_npy, reference_->Array("beat_frames"));
  EXPECT_EQ(r_->beats.beat_frames, frames_npy.ToInt64().value_or(std::vector<int64_t>{-1}));
  Compare("beats_onehot", r_->beats_onehot, 0.0);
  if (Stores("tempo_acf_mean") && !r_->beats.mean_autocorrelation.empty()) {
    Compare("tempo_acf_mean", r_->beats.mean_autocorrelation, kTempogramTol);
  }
  if (meta().contains("beat_period_frames")) {
    EXPECT_EQ(r_->beats.period, meta()["beat_period_frames"].get<int64_t>());
    EXPECT_EQ(r_->beats.last_beat_before_trim, meta()["last_beat_before_trim"].get<int64_t>());
  }
  if (Stores("beat_backlink")) {
    ASSERT_OK_AND_ASSIGN(const NpyArray backlink, reference_->Array("beat_backlink"));
    EXPECT_EQ(r_->beats.backlink, backlink.ToInt64().value_or(std::vector<int64_t>{-1}));
    for (const char* name : {"beat_localscore", "beat_cumscore"}) {
      const std::vector<double>& actual = std::string(name) == "beat_localscore"
                                              ? r_->beats.local_score
                                              : r_->beats.cumulative_score;
      ASSERT_OK_AND_ASSIGN(const std::vector<double> ref, reference_->Values(name));
      double peak = 0.0;
      for (double v : ref) peak = std::max(peak, std::fabs(v));
      Compare(name, actual, kBeatScoreRelTol * peak);
    }
  }
}

TEST_P(FeaturePipelineReferenceTest, AssembledFeatures) {
  ASSERT_OK_AND_ASSIGN(const NpyArray expected, reference_->Array("features"));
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
    for (const std::string& clip : ReferenceClips()) cases.push_back({p, clip});
  }
  return cases;
}

INSTANTIATE_TEST_SUITE_P(Reference, FeaturePipelineReferenceTest, ::testing::ValuesIn(AllCases()),
                         CaseName);

// The reference set stores the large sample-domain and spectrogram dumps for some clips only
// (tests/data/README.md); every intermediate must still be compared at both profiles.
TEST(FeaturePipelineReferenceDataTest, CoversEveryIntermediateAtBothProfiles) {
  const std::set<std::string> intermediates = {
      "harmonic",         "percussive",    "melspe_db",    "cqt_mag",
      "onset_melspec_db", "features",      "beat_frames",  "tempo_acf_mean",
      "beat_localscore",  "beat_cumscore", "beat_backlink"};
  for (FeatureProfile p : {FeatureProfile::k7_5Fps, FeatureProfile::k60Fps}) {
    std::set<std::string> covered;
    for (const std::string& clip : ReferenceClips()) {
      ASSERT_OK_AND_ASSIGN(const ReferenceClip reference, ReferenceClip::Load(p, clip));
      for (const std::string& name : intermediates) {
        if (reference.Stores(name)) covered.insert(name);
      }
    }
    for (const std::string& name : intermediates) {
      EXPECT_TRUE(covered.count(name))
          << name << " is compared for no clip at " << ProfileFps(p) << " fps";
    }
  }
}

// The thread count must not change a single bit: the HPSS overlap-add and the tempo average are
// summed in a fixed order however the frames are split.
TEST(FeaturePipelineDeterminismTest, ResultsDoNotDependOnTheThreadCount) {
  for (FeatureProfile profile : {FeatureProfile::k7_5Fps, FeatureProfile::k60Fps}) {
    ASSERT_OK_AND_ASSIGN(const ReferenceClip reference, ReferenceClip::Load(profile, "synth120"));
    ASSERT_OK_AND_ASSIGN(const std::vector<float> signal, reference.Signal());
    std::vector<FeatureIntermediates> runs;
    for (int threads : {1, 2, 3}) {
      PipelineOptions options;
      options.num_threads = threads;
      ASSERT_OK_AND_ASSIGN(FeatureIntermediates r, RunFeaturePipeline(signal, profile, options));
      runs.push_back(std::move(r));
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
