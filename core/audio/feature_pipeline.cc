// The stage order of Bailando's extractor: mel/MFCC/delta on y, HPSS, chroma_cqt on the harmonic
// part (with estimated tuning), onset/tempogram/beats on the percussive part, then assembly.
#include "core/audio/feature_pipeline.h"

#include <algorithm>
#include <cmath>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/audio/chroma.h"
#include "core/audio/cqt.h"
#include "core/audio/delta.h"
#include "core/audio/hpss.h"
#include "core/audio/mel_filterbank.h"
#include "core/audio/mfcc.h"
#include "core/audio/onset.h"
#include "core/audio/power_to_db.h"
#include "core/audio/stft.h"
#include "core/audio/tempogram.h"
#include "core/audio/tuning.h"
#include "core/common/parallel_for.h"
#include "core/common/status_macros.h"

namespace bailando::audio {
namespace {

// Power mel spectrogram of a magnitude STFT: (n_mels, T) float32, mel-major.
std::vector<float> MelPower(const Spectrogram& magnitude, const MelFilterbank& bank,
                            int num_threads) {
  const int64_t num_frames = magnitude.num_frames;
  const int n_mels = bank.n_mels();
  std::vector<float> out(static_cast<size_t>(n_mels) * num_frames);
  ParallelFor(0, num_frames, num_threads, 64, [&](int64_t t0, int64_t t1) {
    std::vector<float> power(magnitude.num_bins), mel(n_mels);
    for (int64_t t = t0; t < t1; ++t) {
      const float* s = magnitude.frame(t);
      for (int k = 0; k < magnitude.num_bins; ++k) power[k] = s[k] * s[k];  // |X|**2 in float32
      bank.Apply(power.data(), mel.data());
      for (int m = 0; m < n_mels; ++m) out[static_cast<size_t>(m) * num_frames + t] = mel[m];
    }
  });
  return out;
}

template <typename T>
void Release(std::vector<T>& v) {
  std::vector<T>().swap(v);
}

}  // namespace

ProfileParams ParamsFor(FeatureProfile profile) {
  ProfileParams p;
  if (profile == FeatureProfile::k60Fps) {
    p.sr = 30720.0;
    p.n_octaves = 7;
  }
  return p;
}

absl::Status ValidateSignal(absl::Span<const float> signal, FeatureProfile profile) {
  const double sr = ParamsFor(profile).sr;
  if (static_cast<int64_t>(signal.size()) < kMinSignalSamples) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "audio too short: %d samples (%.3f s) at %.0f Hz; at least %d samples (%.3f s) are needed",
        signal.size(), signal.size() / sr, sr, kMinSignalSamples, kMinSignalSamples / sr));
  }
  for (size_t i = 0; i < signal.size(); ++i) {
    const float v = signal[i];
    if (!std::isfinite(v)) {
      return absl::InvalidArgumentError(
          absl::StrFormat("sample %d (%.3f s) is not finite", i, static_cast<double>(i) / sr));
    }
    if (std::fabs(v) > kMaxAbsSample) {
      return absl::InvalidArgumentError(
          absl::StrFormat("sample %d (%.3f s) is %g, beyond the +-%g an audio signal can hold", i,
                          static_cast<double>(i) / sr, v, kMaxAbsSample));
    }
  }
  return absl::OkStatus();
}

absl::StatusOr<BeatTrack> RunBeatPipeline(absl::Span<const float> signal, FeatureProfile profile,
                                          int num_threads) {
  RETURN_IF_ERROR(ValidateSignal(signal, profile));
  const int threads = num_threads > 0 ? num_threads : DefaultThreadCount();
  const ProfileParams p = ParamsFor(profile);
  const Stft stft(p.n_fft, p.hop_length, StftWindow::kHann);
  Spectrogram magnitude = MagnitudeSpectrogram(signal, stft, threads);
  HpssResult parts = Hpss(signal, magnitude, stft, p.hpss_kernel, threads);
  Release(parts.harmonic);
  ComputeMagnitudeSpectrogram(parts.percussive, stft, threads, &magnitude);
  Release(parts.percussive);
  const MelFilterbank onset_bank(p.sr, p.n_fft, p.n_mels, 0.0, kOnsetMelFmax);
  OnsetStrength onset =
      ComputeOnsetStrength(magnitude, onset_bank, p.n_fft, p.hop_length, p.onset_lag, threads);
  Release(magnitude.values);
  TempoConfig tempo_config;
  tempo_config.sr = p.sr;
  tempo_config.hop_length = p.hop_length;
  return TrackBeats(onset.onset, tempo_config, p.tightness, threads);
}

absl::StatusOr<FeatureIntermediates> RunFeaturePipeline(absl::Span<const float> signal,
                                                        FeatureProfile profile,
                                                        const PipelineOptions& options) {
  RETURN_IF_ERROR(ValidateSignal(signal, profile));
  const int threads = options.num_threads > 0 ? options.num_threads : DefaultThreadCount();
  const bool keep = options.keep_intermediates;
  const auto keep_going = [&options] {
    return options.keep_going ? options.keep_going() : absl::OkStatus();
  };

  FeatureIntermediates r;
  r.profile = profile;
  r.params = ParamsFor(profile);
  const ProfileParams& p = r.params;
  r.num_samples = static_cast<int64_t>(signal.size());
  r.num_frames = NumStftFrames(r.num_samples, p.hop_length);
  const int64_t T = r.num_frames;
  const Stft stft(p.n_fft, p.hop_length, StftWindow::kHann);

  // get_melspectrogram -> mfcc -> delta (docs/feature-spec.md sections 4-6).
  Spectrogram magnitude = MagnitudeSpectrogram(signal, stft, threads);
  const MelFilterbank mel_bank(p.sr, p.n_fft, p.n_mels, 0.0, p.sr / 2);
  r.melspe_db = MelPower(magnitude, mel_bank, threads);
  PowerToDbInPlace(absl::MakeSpan(r.melspe_db), DbReference::kMax);
  r.mfcc = Mfcc(r.melspe_db, p.n_mels, T, p.n_mfcc);
  r.mfcc_delta = DeltaWidth3(r.mfcc, p.n_mfcc, T);
  if (!keep) Release(r.melspe_db);
  RETURN_IF_ERROR(keep_going());

  // effects.hpss (docs/feature-spec.md section 7), sharing the STFT magnitude with the mel
  // spectrogram.
  HpssResult parts = Hpss(signal, magnitude, stft, p.hpss_kernel, threads);
  r.harmonic = std::move(parts.harmonic);
  r.percussive = std::move(parts.percussive);
  RETURN_IF_ERROR(keep_going());

  // chroma_cqt(harmonic, tuning=None) (docs/feature-spec.md section 8), first its tuning estimate.
  // `magnitude` is reused for each STFT.
  {
    ComputeMagnitudeSpectrogram(r.harmonic, stft, threads, &magnitude);
    TuningConfig tuning_config;
    tuning_config.sr = p.sr;
    tuning_config.n_fft = p.n_fft;
    tuning_config.bins_per_octave = p.bins_per_octave;
    r.tuning = EstimateTuning(magnitude, tuning_config, threads);
  }
  RETURN_IF_ERROR(keep_going());
  // onset_strength(percussive, aggregate=median) (docs/feature-spec.md section 9), before the CQT
  // so that the magnitude buffer and the percussive part are gone when the CQT allocates its octave
  // signals.
  {
    ComputeMagnitudeSpectrogram(r.percussive, stft, threads, &magnitude);
    if (!keep) Release(r.percussive);
    const MelFilterbank onset_bank(p.sr, p.n_fft, p.n_mels, 0.0, kOnsetMelFmax);
    OnsetStrength onset =
        ComputeOnsetStrength(magnitude, onset_bank, p.n_fft, p.hop_length, p.onset_lag, threads);
    Release(magnitude.values);
    r.onset_env = std::move(onset.onset);
    if (keep) r.onset_melspec_db = std::move(onset.mel_db);
  }
  RETURN_IF_ERROR(keep_going());
  // The CQT with the estimated tuning, and the chroma folding.
  CqtConfig cqt_config;
  cqt_config.sr = p.sr;
  cqt_config.hop_length = p.hop_length;
  cqt_config.n_bins = p.n_octaves * p.bins_per_octave;
  cqt_config.bins_per_octave = p.bins_per_octave;
  cqt_config.tuning = r.tuning;
  ASSIGN_OR_RETURN(CqtMagnitude cqt, ComputeCqtMagnitude(r.harmonic, cqt_config, threads));
  if (!keep) Release(r.harmonic);
  r.cqt_n_bins = cqt.n_bins;
  r.chroma_cqt = ChromaFromCqt(cqt.values, cqt.n_bins, T, p.bins_per_octave, p.n_chroma);
  if (keep) r.cqt_mag = std::move(cqt.values);
  RETURN_IF_ERROR(keep_going());

  // tempogram, beat_track (docs/feature-spec.md sections 10-11).
  TempoConfig tempo_config;
  tempo_config.sr = p.sr;
  tempo_config.hop_length = p.hop_length;
  r.beats = TrackBeats(r.onset_env, tempo_config, p.tightness, threads);
  r.beats_onehot.assign(T, 0.0);
  for (int64_t b : r.beats.beat_frames) {
    if (b >= 0 && b < T) r.beats_onehot[b] = 1.0;
  }

  // Assembly (docs/feature-spec.md section 12): rows mfcc | delta | chroma | onset | beat |
  // tempogram, transposed. The tempogram (the widest group) goes straight into its columns.
  const int dim = 2 * p.n_mfcc + p.n_chroma + 2 + p.tempogram_win;
  if (dim != kMusicFeatureDim)
    return absl::InternalError(absl::StrCat("feature width ", dim, " != ", kMusicFeatureDim));
  const int tempogram_col = dim - p.tempogram_win;
  r.features.resize(static_cast<size_t>(T) * dim);
  if (keep) r.tempogram.assign(static_cast<size_t>(p.tempogram_win) * T, 0.0);
  TempogramColumns(r.onset_env, p.tempogram_win, threads, [&](int64_t t, const double* column) {
    std::copy(column, column + p.tempogram_win,
              r.features.data() + static_cast<size_t>(t) * dim + tempogram_col);
    if (keep) {
      for (int l = 0; l < p.tempogram_win; ++l)
        r.tempogram[static_cast<size_t>(l) * T + t] = column[l];
    }
  });
  ParallelFor(0, T, threads, 256, [&](int64_t t0, int64_t t1) {
    for (int64_t t = t0; t < t1; ++t) {
      double* row = r.features.data() + static_cast<size_t>(t) * dim;
      int c = 0;
      for (int q = 0; q < p.n_mfcc; ++q) row[c++] = r.mfcc[q * T + t];
      for (int q = 0; q < p.n_mfcc; ++q) row[c++] = r.mfcc_delta[q * T + t];
      for (int q = 0; q < p.n_chroma; ++q) row[c++] = r.chroma_cqt[q * T + t];
      row[c++] = r.onset_env[t];
      row[c++] = r.beats_onehot[t];
    }
  });
  if (!keep) {
    Release(r.mfcc);
    Release(r.mfcc_delta);
    Release(r.chroma_cqt);
    Release(r.beats.local_score);
    Release(r.beats.cumulative_score);
    Release(r.beats.backlink);
  }
  return r;
}

}  // namespace bailando::audio
