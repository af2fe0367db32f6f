# bailando_render: watchable previews of joint sequences (the stick-figure renderer, MP4 through
# the ffmpeg executable, animated GIF through giflib). Linked only by what renders: the
# `render-preview` command and its tests.
pkg_check_modules(GIFLIB REQUIRED IMPORTED_TARGET libgif)
add_library(bailando_render
  gif_writer.cc
  preview_file.cc
  preview_renderer.cc
  video_writer.cc
)
add_library(bailando::render ALIAS bailando_render)
bailando_target_defaults(bailando_render)
target_link_libraries(bailando_render
  PUBLIC bailando_common absl::status absl::statusor absl::span
  PRIVATE absl::strings absl::str_format PkgConfig::GIFLIB)
