# bailando_corpus: the synthetic corpus (music synthesiser, procedural choreography on the SMPL
# skeleton, corpus layout and writer, the features step through the music front end). No LibTorch;
# Eigen for the poses' geometry and bailando_motion's forward kinematics and rest skeleton.
find_package(Eigen3 3.3 CONFIG REQUIRED)
add_library(bailando_corpus
  random.cc
  skeleton.cc
  song_plan.cc
  instruments.cc
  music_synth.cc
  dance_moves.cc
  choreography.cc
  audio_file_writer.cc
  corpus_layout.cc
  corpus_writer.cc
  corpus_features.cc
  clip_features.cc
)
add_library(bailando::corpus ALIAS bailando_corpus)
bailando_target_defaults(bailando_corpus)
target_link_libraries(bailando_corpus
  PUBLIC bailando_common bailando_audio bailando_motion Eigen3::Eigen absl::status absl::statusor absl::strings absl::span
         absl::str_format
  PRIVATE PkgConfig::SNDFILE Threads::Threads)
