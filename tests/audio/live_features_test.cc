// The live front end (core/audio/live_features.h and the online_* stages): each online stage
// against its offline counterpart where they must agree, independence of chunking and encoding,
// format validation, the delay, and online beats against librosa's offline beats.
#include "core/audio/live_features.h"

#include <cmath>
#include <cstring>
#include <random>

#include "core/audio/beat_track.h"
#include "core/audio/feature_pipeline.h"
#include "core/audio/hpss.h"
#include "core/audio/live_spectra.h"
#include "core/audio/median_filter.h"
#include "core/audio/online_beat_tracker.h"
#include "core/audio/online_hpss.h"
#include "core/audio/online_onset.h"
#include "core/audio/onset.h"
#include "core/audio/power_to_db.h"
#include "core/audio/stft.h"
#include "core/common/constants.h"
#include "core/common/field_error.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/support/status_matchers.h"
#include "tests/support/test_data.h"

namespace bailando::audio {
namespace {

using ::bailando::testing::StatusIs;
using ::testing::HasSubstr;

// Music-like test signal at `rate`: chords changing every 1.5 s, a percussive click every
// 60 / bpm s, low noise. Mono float in [-1, 1].
std::vector<float> TestMusic(int rate, double seconds, double bpm, uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> noise(0.0f, 1.0f);
  const double roots[] = {220.0, 293.66, 246.94, 329.63};
  const int64_t n = static_cast<int64_t>(seconds * rate);
  std::vector<float> y(n);
  const double period = 60.0 / bpm;
  for (int64_t i = 0; i < n; ++i) {
    const double t = static_cast<double>(i) / rate;
    const double root = roots[static_cast<int64_t>(t / 1.5) % 4];
    double v = 0.15 * std::sin(2 * kPi * root * t) + 0.1 * std::sin(2 * kPi * root * 1.25 * t) +
               0.08 * std::sin(2 * kPi * root * 1.5 * t);
    const double phase = std::fmod(t, period);
    if (phase < 0.04) v += 0.6 * std::exp(-phase * 80.0) * noise(rng);
    v += 0.005 * noise(rng);
    y[i] = static_cast<float>(std::clamp(v, -1.0, 1.0));
  }
  return y;
}

// Interleaved s16le bytes of a mono signal duplicated on `channels` channels.
std::vector<uint8_t> S16Bytes(const std::vector<float>& mono, int channels) {
  std::vector<uint8_t> bytes;
  bytes.reserve(mono.size() * channels * 2);
  for (float v : mono) {
    const int16_t s = static_cast<int16_t>(std::lround(std::clamp(v, -1.0f, 1.0f) * 32767.0f));
    for (int c = 0; c < channels; ++c) {
      bytes.push_back(static_cast<uint8_t>(s & 0xff));
      bytes.push_back(static_cast<uint8_t>((s >> 8) & 0xff));
    }
  }
  return bytes;
}

struct LiveRun {
  std::vector<float> frames;
  std::vector<double> beats;
};

// Pushes `bytes` in pieces whose sizes come from `piece_sizes` (cycled; 0 = all at once).
LiveRun RunLive(const PcmFormat& format, const std::vector<uint8_t>& bytes, uint32_t split_seed) {
  LiveRun run;
  auto extractor = LiveFeatureExtractor::Create(format);
  EXPECT_OK(extractor.status());
  if (!extractor.ok()) return run;
  std::mt19937 rng(split_seed);
  std::uniform_int_distribution<size_t> size(1, 9000);
  size_t pos = 0;
  while (pos < bytes.size()) {
    const size_t n = split_seed == 0 ? bytes.size() : std::min(size(rng), bytes.size() - pos);
    EXPECT_OK((*extractor)->PushBytes(absl::MakeConstSpan(bytes.data() + pos, n), &run.frames));
    pos += n;
    const std::vector<double> beats = (*extractor)->TakeNewBeats();
    run.beats.insert(run.beats.end(), beats.begin(), beats.end());
  }
  EXPECT_OK((*extractor)->Finish(&run.frames));
  const std::vector<double> beats = (*extractor)->TakeNewBeats();
  run.beats.insert(run.beats.end(), beats.begin(), beats.end());
  EXPECT_EQ(run.beats, (*extractor)->beats());
  return run;
}

TEST(LiveFeaturesTest, FramesDependOnTheSamplesAloneNotOnTheChunking) {
  const PcmFormat format{44100, 2, PcmEncoding::kS16Le};
  const std::vector<uint8_t> bytes = S16Bytes(TestMusic(44100, 12.0, 128, 1), 2);
  const LiveRun whole = RunLive(format, bytes, 0);
  ASSERT_EQ(whole.frames.size() % kMusicFeatureDim, 0u);
  EXPECT_GE(whole.frames.size() / kMusicFeatureDim, 89u);  // 12 s at 7.5 fps
  EXPECT_FALSE(whole.beats.empty());
  for (uint32_t seed : {1u, 2u, 3u}) {
    const LiveRun split = RunLive(format, bytes, seed);
    EXPECT_EQ(split.frames, whole.frames) << "split seed " << seed;  // bit for bit
    EXPECT_EQ(split.beats, whole.beats) << "split seed " << seed;
  }
}

TEST(LiveFeaturesTest, S16AndTheSameSamplesAsF32GiveTheSameFrames) {
  const std::vector<uint8_t> s16 = S16Bytes(TestMusic(48000, 4.0, 120, 2), 1);
  std::vector<uint8_t> f32;
  for (size_t i = 0; i + 1 < s16.size(); i += 2) {
    const float v = static_cast<float>(static_cast<int16_t>(s16[i] | (s16[i + 1] << 8))) / 32768;
    uint8_t b[4];
    std::memcpy(b, &v, 4);
    f32.insert(f32.end(), b, b + 4);
  }
  const LiveRun a = RunLive({48000, 1, PcmEncoding::kS16Le}, s16, 5);
  const LiveRun b = RunLive({48000, 1, PcmEncoding::kF32Le}, f32, 6);
  EXPECT_EQ(a.frames, b.frames);
}

TEST(LiveFeaturesTest, FormatIsValidatedFieldByField) {
  EXPECT_THAT(ValidatePcmFormat({7999, 2, PcmEncoding::kS16Le}),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("pcm.sample_rate_hz")));
  EXPECT_THAT(ValidatePcmFormat({192001, 2, PcmEncoding::kS16Le}),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("pcm.sample_rate_hz")));
  EXPECT_THAT(ValidatePcmFormat({48000, 0, PcmEncoding::kS16Le}),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("pcm.channels")));
  EXPECT_THAT(ValidatePcmFormat({48000, 9, PcmEncoding::kS16Le}),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("pcm.channels")));
  EXPECT_THAT(ValidatePcmFormat({48000, 2, static_cast<PcmEncoding>(7)}),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("pcm.encoding")));
  EXPECT_OK(ValidatePcmFormat({8000, 1, PcmEncoding::kF32Le}));
  EXPECT_OK(ValidatePcmFormat({192000, 8, PcmEncoding::kS16Le}));
}

// The field travels beside the message (field_error.h), so the service names it without parsing.
TEST(LiveFeaturesTest, FormatErrorsNameTheirFieldStructurally) {
  EXPECT_EQ(ErrorField(ValidatePcmFormat({7999, 2, PcmEncoding::kS16Le})), "pcm.sample_rate_hz");
  EXPECT_EQ(ErrorField(ValidatePcmFormat({48000, 9, PcmEncoding::kS16Le})), "pcm.channels");
  EXPECT_EQ(ErrorField(ValidatePcmFormat({48000, 2, static_cast<PcmEncoding>(7)})), "pcm.encoding");
  EXPECT_EQ(ErrorField(ValidatePcmFormat({48000, 2, PcmEncoding::kS16Le})), std::nullopt);
}

TEST(LiveFeaturesTest, NonFiniteF32SampleIsRejectedWithItsPosition) {
  ASSERT_OK_AND_ASSIGN(auto extractor,
                       LiveFeatureExtractor::Create({16000, 2, PcmEncoding::kF32Le}));
  std::vector<float> samples(2 * 1000, 0.1f);
  samples[2 * 700 + 1] = NAN;
  std::vector<uint8_t> bytes(samples.size() * 4);
  std::memcpy(bytes.data(), samples.data(), bytes.size());
  std::vector<float> frames;
  // Split inside a sample: the remainder is kept and the bad sample still found.
  ASSERT_OK(extractor->PushBytes(absl::MakeConstSpan(bytes.data(), 4001), &frames));
  EXPECT_EQ(extractor->pending_bytes(), 4001u % 8);
  EXPECT_THAT(
      extractor->PushBytes(absl::MakeConstSpan(bytes.data() + 4001, bytes.size() - 4001), &frames),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("sample 700 (channel 1")));
  EXPECT_THAT(extractor->Finish(&frames), StatusIs(absl::StatusCode::kFailedPrecondition));
}

TEST(LiveFeaturesTest, TooLittleAudioIsRefusedAtTheEnd) {
  ASSERT_OK_AND_ASSIGN(auto extractor,
                       LiveFeatureExtractor::Create({48000, 1, PcmEncoding::kS16Le}));
  std::vector<float> frames;
  ASSERT_OK(extractor->PushBytes(S16Bytes(std::vector<float>(4800, 0.1f), 1), &frames));
  EXPECT_THAT(extractor->Finish(&frames),
              StatusIs(absl::StatusCode::kFailedPrecondition, HasSubstr("at least")));
}

// Frame t must be out once the samples up to t / 7.5 + delay have been pushed, and the delay is
// what the header promises (<= 0.3 s).
TEST(LiveFeaturesTest, EachFrameIsOutWithinTheStatedDelay) {
  for (int rate : {8000, 16000, 44100, 48000, 96000}) {
    const double delay = LiveFeatureDelaySeconds(rate);
    EXPECT_GT(delay, 0.26) << rate;  // the STFT's half window alone is 1024 / 3840 s
    EXPECT_LE(delay, 0.3) << rate;
    ASSERT_OK_AND_ASSIGN(auto extractor,
                         LiveFeatureExtractor::Create({rate, 1, PcmEncoding::kS16Le}));
    EXPECT_EQ(extractor->feature_delay_seconds(), delay);
    const std::vector<uint8_t> bytes = S16Bytes(TestMusic(rate, 3.0, 120, 3), 1);
    std::vector<float> frames;
    const size_t step = 2 * static_cast<size_t>(rate / 100);  // 10 ms
    for (size_t pos = 0; pos < bytes.size(); pos += step) {
      ASSERT_OK(extractor->PushBytes(
          absl::MakeConstSpan(bytes.data() + pos, std::min(step, bytes.size() - pos)), &frames));
      const double pushed_seconds = static_cast<double>(pos + step) / 2 / rate;
      const int64_t due = static_cast<int64_t>(std::floor((pushed_seconds - delay) * kMusicFps));
      EXPECT_GE(extractor->frames_emitted(), std::max<int64_t>(0, due + 1) - 0)
          << "rate " << rate << " after " << pushed_seconds << " s";
    }
  }
}

// The online STFT frames are the offline frames (inside and, once the input ends, at the end).
TEST(OnlineStagesTest, LiveSpectraFramesEqualTheOfflineStft) {
  const std::vector<float> y = TestMusic(3840, 6.0, 120, 4);
  const Stft stft(2048, 512, StftWindow::kHann);
  const Spectrogram offline = MagnitudeSpectrogram(y, stft, 1);
  LiveSpectra live(2048, 512, 1024, 15, 31);
  SpectralFrame frame;
  int64_t done = 0;
  for (size_t pos = 0; pos < y.size(); pos += 300) {
    live.Append(absl::MakeConstSpan(y.data() + pos, std::min<size_t>(300, y.size() - pos)));
    while (live.Next(&frame)) {
      ASSERT_EQ(frame.index, done);
      EXPECT_EQ(0, std::memcmp(frame.magnitude.data(), offline.frame(done), 1025 * 4)) << done;
      ++done;
    }
  }
  live.End();
  while (live.Next(&frame)) {
    EXPECT_EQ(0, std::memcmp(frame.magnitude.data(), offline.frame(done), 1025 * 4)) << done;
    ++done;
  }
  EXPECT_EQ(done, offline.num_frames);
}

// The percussive median over frequency is the offline one; the harmonic median is over the past
// kernel frames (checked against a brute-force median).
TEST(OnlineStagesTest, HpssMasksUseThePastFramesMedian) {
  const int bins = 64, past = 5;
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  OnlineHpss hpss(bins, past, 31);
  std::vector<std::vector<float>> history;
  std::vector<float> mh(bins), mp(bins), p(bins);
  for (int t = 0; t < 20; ++t) {
    std::vector<float> x(bins);
    for (float& v : x) v = u(rng);
    history.push_back(x);
    hpss.Push(x.data(), mh.data(), mp.data());
    MedianFilterRow(x.data(), bins, 31, p.data());
    for (int k = 0; k < bins; ++k) {
      std::vector<float> column;
      for (int s = std::max(0, t - past + 1); s <= t; ++s) column.push_back(history[s][k]);
      std::sort(column.begin(), column.end());
      const float h = column[column.size() / 2];
      float want_h, want_p;
      SoftMasks(h, p[k], &want_h, &want_p);
      ASSERT_EQ(mh[k], want_h) << t << " " << k;
      ASSERT_EQ(mp[k], want_p) << t << " " << k;
    }
  }
}

// With the loudest frame first, the running maximum is the global one from the start, and the
// online onset strength equals librosa's (the offline port) frame for frame.
TEST(OnlineStagesTest, OnsetEqualsTheOfflineOnsetWhenTheLoudestFrameComesFirst) {
  for (const auto profile : {FeatureProfile::k7_5Fps, FeatureProfile::k60Fps}) {
    const ProfileParams p = ParamsFor(profile);
    std::vector<float> y = TestMusic(static_cast<int>(p.sr), 4.0, 120, 8);
    for (int i = 0; i < 64; ++i) y[i] = 1.0f;  // a loud first frame
    const Stft stft(p.n_fft, p.hop_length, StftWindow::kHann);
    const Spectrogram magnitude = MagnitudeSpectrogram(y, stft, 1);
    const MelFilterbank bank(p.sr, p.n_fft, p.n_mels, 0.0, kOnsetMelFmax);
    const OnsetStrength offline =
        ComputeOnsetStrength(magnitude, bank, p.n_fft, p.hop_length, p.onset_lag, 1);
    OnlineOnset online(p.sr, p.n_fft, p.hop_length, p.n_mels, p.onset_lag);
    int64_t nonzero = 0;
    for (int64_t t = 0; t < magnitude.num_frames; ++t) {
      const float v = online.Push(magnitude.frame(t));
      ASSERT_EQ(v, offline.onset[t]) << "frame " << t;
      nonzero += v != 0.0f;
    }
    if (profile == FeatureProfile::k60Fps) EXPECT_GT(nonzero, magnitude.num_frames / 4);
  }
}

TEST(OnlineStagesTest, PowerToDbWithTheGlobalMaximumEqualsTheOfflineConversion) {
  std::vector<float> x = {1e-12f, 3.0f, 0.5f, 7.25f, 1e-3f, 0.0f};
  std::vector<float> offline = x, part(x.begin() + 1, x.begin() + 4);
  PowerToDbInPlace(absl::MakeSpan(offline), DbReference::kMax);
  PowerToDbWithMaxInPlace(absl::MakeSpan(part), DbReference::kMax, 7.25f);
  for (size_t i = 0; i < part.size(); ++i) EXPECT_EQ(part[i], offline[i + 1]);
}

// The online beats of a steady click track agree with librosa's beats of the whole track.
TEST(OnlineStagesTest, OnlineBeatsMatchTheOfflineBeatTracker) {
  const ProfileParams p = ParamsFor(FeatureProfile::k60Fps);
  for (double bpm : {96.0, 120.0, 140.0}) {
    const std::vector<float> y = TestMusic(static_cast<int>(p.sr), 20.0, bpm, 9);
    ASSERT_OK_AND_ASSIGN(const BeatTrack offline, RunBeatPipeline(y, FeatureProfile::k60Fps, 1));
    LiveSpectra spectra(p.n_fft, p.hop_length, p.n_fft / 2, 31, p.hpss_kernel);
    OnlineOnset onset(p.sr, p.n_fft, p.hop_length, p.n_mels, p.onset_lag);
    TempoConfig config;
    config.sr = p.sr;
    config.hop_length = p.hop_length;
    OnlineBeatTracker tracker(config, p.tightness);
    std::vector<int64_t> beats;
    SpectralFrame frame;
    spectra.Append(y);
    spectra.End();
    std::vector<float> percussive;
    while (spectra.Next(&frame)) {
      percussive.resize(frame.magnitude.size());
      for (size_t k = 0; k < percussive.size(); ++k)
        percussive[k] = frame.mask_percussive[k] * frame.magnitude[k];
      tracker.Push(onset.Push(percussive.data()), &beats);
    }
    tracker.Finish(&beats);
    EXPECT_NEAR(tracker.bpm(), offline.bpm, 3.0) << bpm;
    // F-measure within +-70 ms (4 frames), greedy one-to-one.
    int64_t hits = 0;
    std::vector<bool> used(beats.size(), false);
    for (int64_t r : offline.beat_frames) {
      for (size_t i = 0; i < beats.size(); ++i) {
        if (!used[i] && std::abs(beats[i] - r) <= 4) {
          used[i] = true;
          ++hits;
          break;
        }
      }
    }
    const double precision = static_cast<double>(hits) / beats.size();
    const double recall = static_cast<double>(hits) / offline.beat_frames.size();
    std::string list;
    for (int64_t b : beats) list += std::to_string(b) + " ";
    list += "| ";
    for (int64_t b : offline.beat_frames) list += std::to_string(b) + " ";
    EXPECT_GT(2 * precision * recall / (precision + recall), 0.9)
        << list << bpm << " bpm: " << beats.size() << " online, " << offline.beat_frames.size()
        << " offline, " << hits << " matched";
  }
}

// The features of the test clips: the MFCCs of the live stream follow the offline ones once the
// running maximum has settled, chroma and delta correlate (docs/music-frontend.md's table gives
// the figures on real songs).
TEST(LiveFeaturesTest, LiveFeaturesOfTheTestClipsFollowTheOfflineOnes) {
  for (const char* clip : {"audio/synth120.flac", "audio/media_threat_80s_8s.flac"}) {
    ASSERT_OK_AND_ASSIGN(
        const MusicFeatures offline,
        ExtractFeaturesFromFile(bailando::testing::TestDataPath(clip), FeatureProfile::k7_5Fps));
    ASSERT_OK_AND_ASSIGN(const MusicFeatures online,
                         ExtractLiveFeaturesFromFile(bailando::testing::TestDataPath(clip)));
    ASSERT_EQ(online.num_frames, offline.num_frames) << clip;
    auto correlation = [&](int first_column, int end_column) {
      double sa = 0, sb = 0, saa = 0, sbb = 0, sab = 0;
      int64_t n = 0;
      for (int64_t t = 0; t < offline.num_frames; ++t) {
        for (int c = first_column; c < end_column; ++c) {
          const double a = offline.features[t * kMusicFeatureDim + c];
          const double b = online.features[t * kMusicFeatureDim + c];
          sa += a, sb += b, saa += a * a, sbb += b * b, sab += a * b, ++n;
        }
      }
      const double cov = sab / n - sa / n * sb / n;
      return cov / std::sqrt((saa / n - sa / n * sa / n) * (sbb / n - sb / n * sb / n));
    };
    EXPECT_GT(correlation(kMfccColumn, kMfccDeltaColumn), 0.99) << clip;
    EXPECT_GT(correlation(kMfccDeltaColumn, kChromaColumn), 0.7) << clip;
    EXPECT_GT(correlation(kChromaColumn, kOnsetColumn), 0.8) << clip;
  }
}

}  // namespace
}  // namespace bailando::audio
