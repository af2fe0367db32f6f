# Music front end benchmark: decode + resample + DSP for 30 s and 3 min clips at both profiles,
# plus a peak-memory mode (see docs/music-frontend.md).
add_executable(audio_frontend_bench music_frontend_bench.cc)
bailando_target_defaults(audio_frontend_bench)
target_link_libraries(audio_frontend_bench PRIVATE bailando_audio benchmark::benchmark PkgConfig::SNDFILE
                      absl::strings absl::str_format)
target_compile_definitions(audio_frontend_bench PRIVATE BAILANDO_TEST_DATA_DIR="${BAILANDO_TEST_DATA_DIR}")

# The live front end against the offline one, and its memory over hours of audio.
add_executable(live_fidelity live_fidelity.cc)
bailando_target_defaults(live_fidelity)
target_link_libraries(live_fidelity PRIVATE bailando_audio bailando_generation bailando_metrics
                      CLI11::CLI11 absl::str_format)
