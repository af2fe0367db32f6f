# bailando_audio: the music front end (decode -> essentia-equivalent resample -> librosa 0.8.1
# features). No LibTorch: its own double-precision FFT, libsndfile and libsamplerate only.
pkg_check_modules(FFTW REQUIRED IMPORTED_TARGET fftw3)
add_library(bailando_audio
  audio_decoder.cc
  audio_loader.cc
  beat_track.cc
  chroma.cc
  cqt.cc
  delta.cc
  feature_pipeline.cc
  fft.cc
  hpss.cc
  live_features.cc
  live_spectra.cc
  median_filter.cc
  mel_filterbank.cc
  mfcc.cc
  music_features.cc
  onset.cc
  online_beat_tracker.cc
  online_cqt.cc
  online_hpss.cc
  online_onset.cc
  online_signal.cc
  online_tuning.cc
  power_to_db.cc
  resampler.cc
  resampy_halfband.cc
  stft.cc
  tempogram.cc
  tuning.cc
  window.cc
)
add_library(bailando::audio ALIAS bailando_audio)
bailando_target_defaults(bailando_audio)
target_link_libraries(bailando_audio
  PUBLIC bailando_common absl::status absl::statusor absl::span
  PRIVATE absl::strings absl::str_format PkgConfig::SNDFILE PkgConfig::SAMPLERATE PkgConfig::FFTW
          Threads::Threads)
# The float32 emulation of numpy's arithmetic (softmasks, dB, the resampy accumulator) must not be
# contracted into fused multiply-adds when someone builds with -march=native or -mfma.
target_compile_options(bailando_audio PRIVATE -ffp-contract=off)
