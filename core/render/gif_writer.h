// Animated GIF previews through giflib (Debian libgif): a fixed 256-colour palette (a 6x7x6 colour
// cube plus the renderer's greys), per-frame delays, looping, and only the rectangle that changed
// since the previous frame stored. Used when ffmpeg is not installed. The file appears only once
// it is complete (core/common/file_io.h).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/render/rgb_image.h"

namespace bailando::render {

// The palette the encoder maps colours to (256 entries) and the mapping itself.
const std::vector<Rgb>& GifPalette();
uint8_t NearestPaletteIndex(uint8_t r, uint8_t g, uint8_t b);

class GifWriter {
 public:
  static absl::StatusOr<std::unique_ptr<GifWriter>> Create(const std::string& path, int width,
                                                           int height);
  ~GifWriter();  // without Finish(): no file is left at the path

  // delay_centiseconds: how long the frame shows (GIF's unit is 1/100 s).
  absl::Status AddFrame(const RgbImage& frame, int delay_centiseconds);
  // Writes the trailer and puts the file in place; the writer is unusable afterwards.
  absl::Status Finish();

 private:
  struct State;
  explicit GifWriter(std::unique_ptr<State> state);

  std::unique_ptr<State> state_;
};

}  // namespace bailando::render
