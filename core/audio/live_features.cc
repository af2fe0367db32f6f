// The live front end (see live_features.h): PCM -> mono -> streaming resampling -> per-frame
// stages. Two chains run on the same samples: the features at 3840 Hz (7.5 fps), and, for the
// reported beats, the 60 fps profile's onset chain at 30720 Hz with the online beat tracker.
#include "core/audio/live_features.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <map>
#include <mutex>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/audio/chroma.h"
#include "core/audio/downmix.h"
#include "core/audio/feature_pipeline.h"
#include "core/audio/live_spectra.h"
#include "core/audio/mel_filterbank.h"
#include "core/audio/mfcc.h"
#include "core/audio/online_beat_tracker.h"
#include "core/audio/online_cqt.h"
#include "core/audio/online_onset.h"
#include "core/audio/online_tuning.h"
#include "core/audio/power_to_db.h"
#include "core/audio/resampler.h"
#include "core/audio/tempogram.h"
#include "core/audio/window.h"
#include "core/common/field_error.h"
#include "core/common/status_macros.h"

namespace bailando {
namespace {

using audio::LiveSpectra;
using audio::ProfileParams;
using audio::SpectralFrame;

// The causal harmonic median's length at 7.5 fps (offline: 31 frames centred; docs/
// music-frontend.md, "Live input", for the choice).
constexpr int kFeatureHarmonicFrames = 15;
// At 60 fps the beat chain uses only the percussive mask: the offline kernel's length, causal.
constexpr int kBeatHarmonicFrames = 31;

audio::TempoConfig TempoConfigFor(const ProfileParams& p) {
  audio::TempoConfig config;
  config.sr = p.sr;
  config.hop_length = p.hop_length;
  return config;
}

// ---- the 7.5 fps features -------------------------------------------------------------------

class FeatureChain {
 public:
  FeatureChain()
      : p_(audio::ParamsFor(FeatureProfile::k7_5Fps)),
        stft_(p_.n_fft, p_.hop_length, audio::StftWindow::kHann),
        partial_gain_(PartialWindowGain(p_)),
        cqt_(CqtConfigFor(p_), p_.n_fft / 2),
        spectra_(p_.n_fft, p_.hop_length, std::max(cqt_.past(), p_.n_fft / 2),
                 kFeatureHarmonicFrames, p_.hpss_kernel),
        mel_bank_(p_.sr, p_.n_fft, p_.n_mels, 0.0, p_.sr / 2),
        mfcc_basis_(audio::MfccBasis(p_.n_mels, p_.n_mfcc)),
        onset_(p_.sr, p_.n_fft, p_.hop_length, p_.n_mels, p_.onset_lag),
        tempogram_(p_.tempogram_win),
        recent_onsets_(p_.tempogram_win, 0.0f),
        beats_(TempoConfigFor(p_), p_.tightness),
        tuning_(TuningConfigFor(p_)),
        mfcc_t1_(p_.n_mfcc, 0.0f),
        mfcc_t2_(p_.n_mfcc, 0.0f),
        work_(p_.n_fft),
        spectrum_(p_.n_fft / 2 + 1),
        cqt_window_(cqt_.past() + cqt_.future()),
        cqt_values_(cqt_.n_bins()),
        tempogram_column_(p_.tempogram_win) {}

  void Append(absl::Span<const float> samples) { spectra_.Append(samples); }
  void End() { spectra_.End(); }
  int64_t num_samples() const { return spectra_.signal().size(); }
  int64_t frames_done() const { return spectra_.frames_done(); }
  double bpm() const { return beats_.bpm(); }

  // Appends every frame that is ready, kMusicFeatureDim floats each.
  void Drain(std::vector<float>* frames) {
    while (spectra_.Next(&frame_)) AppendFeatures(frames);
  }

 private:
  static audio::CqtConfig CqtConfigFor(const ProfileParams& p) {
    audio::CqtConfig config;
    config.sr = p.sr;
    config.hop_length = p.hop_length;
    config.n_bins = p.n_octaves * p.bins_per_octave;
    config.bins_per_octave = p.bins_per_octave;
    return config;
  }
  static audio::TuningConfig TuningConfigFor(const ProfileParams& p) {
    audio::TuningConfig config;
    config.sr = p.sr;
    config.n_fft = p.n_fft;
    config.bins_per_octave = p.bins_per_octave;
    return config;
  }

  void AppendFeatures(std::vector<float>* frames) {
    const int64_t t = frame_.index;
    const int bins = static_cast<int>(frame_.magnitude.size());
    const size_t row = frames->size();
    frames->resize(row + kMusicFeatureDim, 0.0f);
    float* out = frames->data() + row;

    // get_melspectrogram (power, ref = the largest power so far) -> MFCC -> delta.
    const std::vector<float> mfcc = FrameMfcc(frame_.magnitude, /*update_max=*/true);
    std::copy(mfcc.begin(), mfcc.end(), out + kMfccColumn);
    // delta(width=3) at t is (x[t+1] - x[t-1]) / 2. Frame t+1's window reaches a hop past what
    // frame t may wait for, so its MFCC comes from the part of that window which has arrived
    // (the rest, the window's tapering last quarter, as zeros; power rescaled by the Hann
    // energy lost). Once the input has ended the true next frame is used, and the last frame
    // takes librosa's end rule (the slope through the last three frames).
    std::vector<float> next;
    if (spectra_.signal().FrameReady(t + 1) && spectra_.signal().ended()) {
      next = FrameMfcc(NextFrameMagnitude(t, /*partial=*/false), /*update_max=*/false);
    } else if (!spectra_.signal().ended()) {
      next = FrameMfcc(NextFrameMagnitude(t, /*partial=*/true), /*update_max=*/false);
    }
    for (int q = 0; q < p_.n_mfcc; ++q) {
      double delta = 0.0;
      if (!next.empty()) {
        delta = t >= 1 ? 0.5 * (static_cast<double>(next[q]) - mfcc_t1_[q])
                       : static_cast<double>(next[q]) - mfcc[q];
      } else if (t >= 2) {
        delta = 0.5 * (static_cast<double>(mfcc[q]) - mfcc_t2_[q]);
      }
      out[kMfccDeltaColumn + q] = static_cast<float>(delta);
    }
    mfcc_t2_.swap(mfcc_t1_);
    mfcc_t1_ = mfcc;

    // chroma_cqt of the harmonic part: tuning from the harmonic spectrum, the CQT of the signal
    // weighted by the harmonic mask at each bin's frequency.
    harmonic_.resize(bins);
    percussive_.resize(bins);
    for (int k = 0; k < bins; ++k) {
      harmonic_[k] = frame_.mask_harmonic[k] * frame_.magnitude[k];
      percussive_[k] = frame_.mask_percussive[k] * frame_.magnitude[k];
    }
    cqt_.SetTuning(tuning_.Push(harmonic_.data()));
    spectra_.signal().Window(t, cqt_.past(), cqt_.future(), audio::WindowPadding::kZero,
                             cqt_window_.data());
    cqt_.Compute(cqt_window_.data(), cqt_values_.data());
    const double bin_hz = p_.sr / p_.n_fft;
    for (int b = 0; b < cqt_.n_bins(); ++b) {
      const double k = cqt_.frequency(b) / bin_hz;
      const int k0 = std::min(static_cast<int>(k), bins - 2);
      const double w = k - k0;
      const double mask = (1.0 - w) * frame_.mask_harmonic[k0] + w * frame_.mask_harmonic[k0 + 1];
      cqt_values_[b] = static_cast<float>(cqt_values_[b] * mask);
    }
    const std::vector<float> chroma =
        audio::ChromaFromCqt(cqt_values_, cqt_.n_bins(), 1, p_.bins_per_octave, p_.n_chroma);
    std::copy(chroma.begin(), chroma.end(), out + kChromaColumn);

    // onset_strength of the percussive part, the beat column, the trailing tempogram.
    const float onset = onset_.Push(percussive_.data());
    beat_scratch_.clear();
    beats_.Push(onset, &beat_scratch_);
    out[kOnsetColumn] = onset;
    out[kBeatColumn] = beats_.newest_frame_is_beat() ? 1.0f : 0.0f;
    std::rotate(recent_onsets_.begin(), recent_onsets_.begin() + 1, recent_onsets_.end());
    recent_onsets_.back() = onset;
    tempogram_.Compute(recent_onsets_.data(), tempogram_column_.data());
    for (int l = 0; l < p_.tempogram_win; ++l)
      out[kTempogramColumn + l] = static_cast<float>(tempogram_column_[l]);
  }

  // The MFCCs of one magnitude frame; update_max: the frame counts towards the running maximum
  // of the mel power (the dB reference).
  std::vector<float> FrameMfcc(const std::vector<float>& magnitude, bool update_max) {
    const int bins = static_cast<int>(magnitude.size());
    power_.resize(bins);
    for (int k = 0; k < bins; ++k) power_[k] = magnitude[k] * magnitude[k];
    mel_.resize(p_.n_mels);
    mel_bank_.Apply(power_.data(), mel_.data());
    if (update_max) {
      mel_max_power_ = std::max(mel_max_power_, *std::max_element(mel_.begin(), mel_.end()));
    }
    audio::PowerToDbWithMaxInPlace(absl::MakeSpan(mel_), audio::DbReference::kMax,
                                   std::max(mel_max_power_, 0.0f));
    std::vector<float> mfcc(p_.n_mfcc);
    audio::MfccFrame(mel_.data(), mfcc_basis_, p_.n_mels, p_.n_mfcc, mfcc.data());
    return mfcc;
  }

  // |STFT| of frame t + 1; partial: only its samples up to frame t's window end, the rest zero,
  // with the power rescaled by the Hann energy of the whole window over that of the part.
  const std::vector<float>& NextFrameMagnitude(int64_t t, bool partial) {
    const int n_fft = p_.n_fft;
    const int half = n_fft / 2;
    next_window_.resize(n_fft);
    spectra_.signal().Window(t + 1, half, partial ? half - p_.hop_length : half,
                             audio::WindowPadding::kReflect, next_window_.data());
    if (partial) std::fill(next_window_.begin() + n_fft - p_.hop_length, next_window_.end(), 0.0f);
    stft_.Frame(next_window_, half / p_.hop_length, work_.data(), spectrum_.data());
    next_magnitude_.resize(n_fft / 2 + 1);
    audio::Complex64Magnitudes(spectrum_.data(), n_fft / 2 + 1, next_magnitude_.data());
    if (partial) {
      for (float& m : next_magnitude_) m *= partial_gain_;
    }
    return next_magnitude_;
  }

  static float PartialWindowGain(const ProfileParams& p) {
    const std::vector<double> hann = audio::HannPeriodic(p.n_fft);
    double full = 0.0, kept = 0.0;
    for (int j = 0; j < p.n_fft; ++j) {
      full += hann[j] * hann[j];
      if (j < p.n_fft - p.hop_length) kept += hann[j] * hann[j];
    }
    return static_cast<float>(std::sqrt(full / kept));  // on magnitudes: sqrt of the power ratio
  }

  const ProfileParams p_;
  const audio::Stft stft_;
  const float partial_gain_;
  audio::OnlineConstantQ cqt_;
  LiveSpectra spectra_;
  const audio::MelFilterbank mel_bank_;
  const std::vector<double> mfcc_basis_;  // (n_mfcc, n_mels)
  audio::OnlineOnset onset_;
  audio::AutocorrelationColumn tempogram_;
  std::vector<float> recent_onsets_;  // (tempogram_win,) oldest first, zeros before the start
  audio::OnlineBeatTracker beats_;
  audio::OnlineTuning tuning_;
  float mel_max_power_ = 0.0f;
  std::vector<float> mfcc_t1_, mfcc_t2_;  // the MFCCs of frames t-1 and t-2 (n_mfcc each)
  std::vector<float> next_window_, next_magnitude_;
  std::vector<double> work_;
  std::vector<audio::Complex> spectrum_;
  SpectralFrame frame_;
  std::vector<float> power_, mel_, harmonic_, percussive_, cqt_window_, cqt_values_;
  std::vector<double> tempogram_column_;
  std::vector<int64_t> beat_scratch_;
};

// ---- the music's beats (60 fps profile) -------------------------------------------------------

class BeatChain {
 public:
  BeatChain()
      : p_(audio::ParamsFor(FeatureProfile::k60Fps)),
        spectra_(p_.n_fft, p_.hop_length, p_.n_fft / 2, kBeatHarmonicFrames, p_.hpss_kernel),
        onset_(p_.sr, p_.n_fft, p_.hop_length, p_.n_mels, p_.onset_lag),
        tracker_(TempoConfigFor(p_), p_.tightness) {}

  void Append(absl::Span<const float> samples) { spectra_.Append(samples); }
  // Appends the beats (seconds) committed by the frames that became ready.
  void Drain(std::vector<double>* beats) {
    while (spectra_.Next(&frame_)) {
      percussive_.resize(frame_.magnitude.size());
      for (size_t k = 0; k < percussive_.size(); ++k)
        percussive_[k] = frame_.mask_percussive[k] * frame_.magnitude[k];
      committed_.clear();
      tracker_.Push(onset_.Push(percussive_.data()), &committed_);
      AppendSeconds(beats);
    }
  }
  void Finish(std::vector<double>* beats) {
    spectra_.End();
    Drain(beats);
    committed_.clear();
    tracker_.Finish(&committed_);
    AppendSeconds(beats);
  }
  double bpm() const { return tracker_.bpm(); }

 private:
  void AppendSeconds(std::vector<double>* beats) const {
    const double fps = p_.sr / p_.hop_length;
    for (int64_t f : committed_) beats->push_back(static_cast<double>(f) / fps);
  }

  const ProfileParams p_;
  LiveSpectra spectra_;
  audio::OnlineOnset onset_;
  audio::OnlineBeatTracker tracker_;
  SpectralFrame frame_;
  std::vector<float> percussive_;
  std::vector<int64_t> committed_;
};

// ---- PCM --------------------------------------------------------------------------------------

// Raw little-endian bytes -> interleaved float samples, keeping a partial sample frame.
class PcmUnpacker {
 public:
  explicit PcmUnpacker(const PcmFormat& format) : format_(format) {}

  absl::Status Unpack(absl::Span<const uint8_t> bytes, std::vector<float>* samples) {
    const size_t frame_bytes = static_cast<size_t>(format_.bytes_per_frame());
    size_t used = 0;
    if (!partial_.empty()) {  // complete the frame the last push split
      const size_t take = std::min(frame_bytes - partial_.size(), bytes.size());
      partial_.insert(partial_.end(), bytes.begin(), bytes.begin() + take);
      used = take;
      if (partial_.size() < frame_bytes) return absl::OkStatus();
      RETURN_IF_ERROR(Convert(partial_.data(), 1, samples));
      partial_.clear();
    }
    const size_t whole = (bytes.size() - used) / frame_bytes;
    RETURN_IF_ERROR(Convert(bytes.data() + used, whole, samples));
    used += whole * frame_bytes;
    partial_.assign(bytes.begin() + used, bytes.end());
    return absl::OkStatus();
  }
  size_t pending_bytes() const { return partial_.size(); }

 private:
  absl::Status Convert(const uint8_t* data, size_t frames, std::vector<float>* samples) {
    const size_t n = frames * static_cast<size_t>(format_.channels);
    const size_t first = samples->size();
    samples->resize(first + n);
    float* out = samples->data() + first;
    for (size_t i = 0; i < n; ++i) {
      if (format_.encoding == PcmEncoding::kS16Le) {
        const int16_t v = static_cast<int16_t>(data[2 * i] | (data[2 * i + 1] << 8));
        out[i] = static_cast<float>(v) / 32768.0f;
      } else {
        uint32_t bits = static_cast<uint32_t>(data[4 * i]) | (data[4 * i + 1] << 8) |
                        (data[4 * i + 2] << 16) | (static_cast<uint32_t>(data[4 * i + 3]) << 24);
        float v;
        std::memcpy(&v, &bits, sizeof(v));
        if (!std::isfinite(v)) {
          const int64_t index = samples_seen_ + static_cast<int64_t>(i);
          return absl::InvalidArgumentError(absl::StrFormat(
              "PCM sample %d (channel %d, %.3f s) is %g: f32 samples must be finite",
              index / format_.channels, index % format_.channels,
              static_cast<double>(index / format_.channels) / format_.sample_rate_hz, v));
        }
        out[i] = v;
      }
    }
    samples_seen_ += static_cast<int64_t>(n);
    return absl::OkStatus();
  }

  const PcmFormat format_;
  std::vector<uint8_t> partial_;
  int64_t samples_seen_ = 0;  // interleaved samples converted so far
};

// ---- the extractor ---------------------------------------------------------------------------

class LiveFeatureExtractorImpl final : public LiveFeatureExtractor {
 public:
  // to_beats: null without the music beats (LiveFeatureOptions::music_beats).
  LiveFeatureExtractorImpl(const PcmFormat& format,
                           std::unique_ptr<audio::EssentiaResampler> to_features,
                           std::unique_ptr<audio::EssentiaResampler> to_beats)
      : format_(format),
        unpacker_(format),
        to_features_(std::move(to_features)),
        to_beats_(std::move(to_beats)),
        delay_seconds_(LiveFeatureDelaySeconds(format.sample_rate_hz)) {
    if (to_beats_ != nullptr) beat_chain_ = std::make_unique<BeatChain>();
  }

  absl::Status PushBytes(absl::Span<const uint8_t> bytes, std::vector<float>* frames) override {
    RETURN_IF_ERROR(CheckUsable());
    interleaved_.clear();
    absl::Status unpacked = unpacker_.Unpack(bytes, &interleaved_);
    if (!unpacked.ok()) return Broken(unpacked);
    return PushInterleaved(frames);
  }

  absl::Status PushSamples(absl::Span<const float> interleaved,
                           std::vector<float>* frames) override {
    RETURN_IF_ERROR(CheckUsable());
    if (interleaved.size() % static_cast<size_t>(format_.channels) != 0) {
      return Broken(absl::InvalidArgumentError(absl::StrCat(interleaved.size(),
                                                            " samples is not a whole number of ",
                                                            format_.channels, "-channel frames")));
    }
    interleaved_.assign(interleaved.begin(), interleaved.end());
    for (size_t i = 0; i < interleaved_.size(); ++i) {
      if (!std::isfinite(interleaved_[i])) {
        return Broken(absl::InvalidArgumentError(
            absl::StrCat("sample ", samples_received_ + static_cast<int64_t>(i) / format_.channels,
                         " is not finite")));
      }
    }
    return PushInterleaved(frames);
  }

  absl::Status Finish(std::vector<float>* frames) override {
    RETURN_IF_ERROR(CheckUsable());
    finished_ = true;
    ASSIGN_OR_RETURN(std::vector<float> tail, to_features_->Finish());
    features_.Append(tail);
    if (features_.num_samples() < audio::kMinSignalSamples) {
      return absl::FailedPreconditionError(
          absl::StrFormat("the live input ended after %.3f s of audio; at least %.3f s are needed",
                          static_cast<double>(samples_received_) / format_.sample_rate_hz,
                          static_cast<double>(audio::kMinSignalSamples) /
                              ProfileSampleRate(FeatureProfile::k7_5Fps)));
    }
    features_.End();
    features_.Drain(frames);
    if (beat_chain_) {
      ASSIGN_OR_RETURN(std::vector<float> beat_tail, to_beats_->Finish());
      beat_chain_->Append(beat_tail);
      const size_t before = new_beats_.size();
      beat_chain_->Finish(&new_beats_);
      all_beats_.insert(all_beats_.end(), new_beats_.begin() + before, new_beats_.end());
    }
    return absl::OkStatus();
  }

  int64_t frames_emitted() const override { return features_.frames_done(); }
  int64_t samples_received() const override { return samples_received_; }
  size_t pending_bytes() const override { return unpacker_.pending_bytes(); }
  std::vector<double> TakeNewBeats() override {
    std::vector<double> out;
    out.swap(new_beats_);
    return out;
  }
  const std::vector<double>& beats() const override { return all_beats_; }
  double bpm() const override { return beat_chain_ ? beat_chain_->bpm() : features_.bpm(); }
  double feature_delay_seconds() const override { return delay_seconds_; }

 private:
  absl::Status CheckUsable() const {
    if (broken_) return absl::FailedPreconditionError("the live front end failed earlier");
    if (finished_) return absl::FailedPreconditionError("the live input has already ended");
    return absl::OkStatus();
  }
  absl::Status Broken(absl::Status status) {
    broken_ = true;
    return status;
  }

  // interleaved_ -> mono -> both resamplers -> the chains.
  absl::Status PushInterleaved(std::vector<float>* frames) {
    const size_t count = interleaved_.size() / static_cast<size_t>(format_.channels);
    mono_.resize(count);
    for (size_t i = 0; i < count; ++i) {
      mono_[i] = audio::DownmixFrame(interleaved_.data() + i * format_.channels, format_.channels);
    }
    samples_received_ += static_cast<int64_t>(count);
    resampled_.clear();
    absl::Status pushed = to_features_->Push(mono_);
    if (!pushed.ok()) return Broken(pushed);
    to_features_->TakeOutput(&resampled_);
    features_.Append(resampled_);
    features_.Drain(frames);
    if (beat_chain_) {
      resampled_.clear();
      pushed = to_beats_->Push(mono_);
      if (!pushed.ok()) return Broken(pushed);
      to_beats_->TakeOutput(&resampled_);
      beat_chain_->Append(resampled_);
      const size_t before = new_beats_.size();
      beat_chain_->Drain(&new_beats_);
      all_beats_.insert(all_beats_.end(), new_beats_.begin() + before, new_beats_.end());
    }
    return absl::OkStatus();
  }

  const PcmFormat format_;
  PcmUnpacker unpacker_;
  std::unique_ptr<audio::EssentiaResampler> to_features_, to_beats_;
  FeatureChain features_;
  std::unique_ptr<BeatChain> beat_chain_;
  const double delay_seconds_;
  std::vector<float> interleaved_, mono_, resampled_;
  std::vector<double> new_beats_;  // committed since the last TakeNewBeats
  std::vector<double> all_beats_;
  int64_t samples_received_ = 0;
  bool finished_ = false;
  bool broken_ = false;
};

// The delay of the 7.5 fps chain for one input rate: frame t needs the 3840 Hz samples up to
// 512 t + n_fft / 2 (+1 for frame 0's reflection), which the resampler produces only once its
// chunk is complete and its filter has seen enough input. Measured by running the resampler on
// silence (the output count does not depend on the values): the worst frame over 4 s.
double MeasureDelaySeconds(int rate) {
  const ProfileParams p = audio::ParamsFor(FeatureProfile::k7_5Fps);
  absl::StatusOr<std::unique_ptr<audio::EssentiaResampler>> resampler =
      audio::EssentiaResampler::Create(rate, p.sr, audio::LiveResampleChunk(rate));
  if (!resampler.ok()) return 0.0;
  const std::vector<float> zeros(audio::LiveResampleChunk(rate), 0.0f);
  std::vector<float> out;
  int64_t pushed = 0, produced = 0, next_frame = 0;
  double worst = 0.0;
  while (pushed < int64_t{4} * rate) {
    if (!(*resampler)->Push(zeros).ok()) return 0.0;
    pushed += static_cast<int64_t>(zeros.size());
    out.clear();
    (*resampler)->TakeOutput(&out);
    produced += static_cast<int64_t>(out.size());
    while (next_frame * p.hop_length + p.n_fft / 2 + 1 <= produced) {
      const double music_time = static_cast<double>(next_frame * p.hop_length) / p.sr;
      worst = std::max(worst, static_cast<double>(pushed) / rate - music_time);
      ++next_frame;
    }
  }
  return worst;
}

}  // namespace

absl::Status ValidatePcmFormat(const PcmFormat& format) {
  if (format.sample_rate_hz < kMinPcmSampleRateHz || format.sample_rate_hz > kMaxPcmSampleRateHz) {
    return InvalidFieldArgument(
        "pcm.sample_rate_hz",
        absl::StrCat("pcm.sample_rate_hz = ", format.sample_rate_hz, " is outside [",
                     kMinPcmSampleRateHz, ", ", kMaxPcmSampleRateHz, "]"));
  }
  if (format.channels < 1 || format.channels > kMaxPcmChannels) {
    return InvalidFieldArgument(
        "pcm.channels",
        absl::StrCat("pcm.channels = ", format.channels, " is outside [1, ", kMaxPcmChannels, "]"));
  }
  if (format.encoding != PcmEncoding::kS16Le && format.encoding != PcmEncoding::kF32Le) {
    return InvalidFieldArgument("pcm.encoding", "pcm.encoding must be S16LE or F32LE");
  }
  return absl::OkStatus();
}

double LiveFeatureDelaySeconds(int sample_rate_hz) {
  static std::mutex mu;
  static std::map<int, double>* cache = new std::map<int, double>();
  std::lock_guard<std::mutex> lock(mu);
  auto it = cache->find(sample_rate_hz);
  if (it == cache->end())
    it = cache->emplace(sample_rate_hz, MeasureDelaySeconds(sample_rate_hz)).first;
  return it->second;
}

absl::StatusOr<std::unique_ptr<LiveFeatureExtractor>> LiveFeatureExtractor::Create(
    const PcmFormat& format, const LiveFeatureOptions& options) {
  RETURN_IF_ERROR(ValidatePcmFormat(format));
  ASSIGN_OR_RETURN(std::unique_ptr<audio::EssentiaResampler> to_features,
                   audio::EssentiaResampler::Create(
                       format.sample_rate_hz, ProfileSampleRate(FeatureProfile::k7_5Fps),
                       audio::LiveResampleChunk(format.sample_rate_hz)));
  std::unique_ptr<audio::EssentiaResampler> to_beats;
  if (options.music_beats) {
    ASSIGN_OR_RETURN(to_beats, audio::EssentiaResampler::Create(
                                   format.sample_rate_hz, ProfileSampleRate(FeatureProfile::k60Fps),
                                   audio::LiveResampleChunk(format.sample_rate_hz)));
  }
  auto extractor = std::make_unique<LiveFeatureExtractorImpl>(format, std::move(to_features),
                                                              std::move(to_beats));
  return std::unique_ptr<LiveFeatureExtractor>(std::move(extractor));
}

absl::StatusOr<MusicFeatures> ExtractLiveFeaturesFromFile(const std::string& path,
                                                          const AudioLimits& limits,
                                                          const LiveFeatureOptions& options) {
  ASSIGN_OR_RETURN(DecodedAudio audio, DecodeAudioFile(path, limits));
  PcmFormat format;
  format.sample_rate_hz = static_cast<int>(audio.sample_rate);
  format.channels = 1;
  format.encoding = PcmEncoding::kF32Le;
  ASSIGN_OR_RETURN(std::unique_ptr<LiveFeatureExtractor> extractor,
                   LiveFeatureExtractor::Create(format, options));
  std::vector<float> frames;
  // Pushed in 20 ms pieces as a live client would; the frames do not depend on the split.
  const size_t piece = static_cast<size_t>(std::max(1, format.sample_rate_hz / 50));
  for (size_t i = 0; i < audio.samples.size(); i += piece) {
    const size_t n = std::min(piece, audio.samples.size() - i);
    RETURN_IF_ERROR(
        extractor->PushSamples(absl::MakeConstSpan(audio.samples.data() + i, n), &frames));
  }
  RETURN_IF_ERROR(extractor->Finish(&frames));
  MusicFeatures out;
  out.profile = FeatureProfile::k7_5Fps;
  out.num_frames = static_cast<int64_t>(frames.size() / kMusicFeatureDim);
  out.features.assign(frames.begin(), frames.end());
  for (int64_t t = 0; t < out.num_frames; ++t) {
    if (frames[static_cast<size_t>(t) * kMusicFeatureDim + kBeatColumn] != 0.0f)
      out.beat_frames.push_back(t);
  }
  out.music_beats.tracked = options.music_beats;
  out.music_beats.seconds = extractor->beats();
  out.music_beats.bpm = extractor->bpm();
  return out;
}

}  // namespace bailando
