# tests/render/: the preview renderer, the GIF writer (decoded back by giflib and ffmpeg) and the
# MP4 path through ffmpeg.
pkg_check_modules(GIFLIB_TEST REQUIRED IMPORTED_TARGET libgif)
bailando_add_test(NAME render_test SOURCES gif_writer_test.cc preview_test.cc
  LIBS bailando_render bailando_corpus PkgConfig::GIFLIB_TEST)
