# bailando_corpus: the synthetic corpus (music synthesiser, SMPL skeleton and procedural
# choreography, corpus layout and writer) and the stick-figure preview renderer. No LibTorch.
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
  gif_writer.cc
  preview_renderer.cc
  video_writer.cc
  preview_file.cc
)
bailando_target_defaults(bailando_corpus)
target_link_libraries(bailando_corpus
  PUBLIC bailando_common absl::status absl::statusor absl::strings absl::span absl::str_format
  PRIVATE PkgConfig::SNDFILE nlohmann_json::nlohmann_json Threads::Threads)

# The features step runs the music front end when core/audio provides it (core/CMakeLists.txt adds
# audio before corpus); otherwise the corpus is written without features and says why.
if(TARGET bailando_audio)
  target_sources(bailando_corpus PRIVATE clip_features.cc)
  target_link_libraries(bailando_corpus PUBLIC bailando_audio)
else()
  target_sources(bailando_corpus PRIVATE clip_features_unlinked.cc)
endif()
