// A small animated-GIF (GIF89a) encoder: fixed 256-colour palette (a 6x7x6 colour cube and grey
// ramp), LZW compression, per-frame delays, looping, and only the rectangle that changed since the
// previous frame is stored. Used for previews when ffmpeg is not installed.
#pragma once

#include <cstdint>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/corpus/rgb_image.h"

namespace bailando::corpus {

// The palette the encoder maps colours to (256 entries) and the mapping itself.
const std::vector<Rgb>& GifPalette();
uint8_t NearestPaletteIndex(uint8_t r, uint8_t g, uint8_t b);

// GIF's LZW variant over 8-bit indices: minimum code size 8, codes up to 12 bits, a clear code
// when the table is full. Returns the packed bytes (without the sub-block framing).
std::vector<uint8_t> LzwEncode(const std::vector<uint8_t>& indices);

struct FileCloser {
  void operator()(std::FILE* file) const { std::fclose(file); }
};

class GifWriter {
 public:
  static absl::StatusOr<std::unique_ptr<GifWriter>> Create(const std::string& path, int width,
                                                           int height);

  // delay_centiseconds: how long the frame shows (GIF's unit is 1/100 s).
  absl::Status AddFrame(const RgbImage& frame, int delay_centiseconds);
  // Writes the trailer and closes the file; the writer is unusable afterwards.
  absl::Status Finish();

 private:
  GifWriter(std::unique_ptr<std::FILE, FileCloser> file, std::string path, int width, int height);
  absl::Status Write(const void* data, size_t size);

  std::unique_ptr<std::FILE, FileCloser> file_;
  std::string path_;
  int width_, height_;
  std::vector<uint8_t> previous_;  // palette indices of the frame before
};

}  // namespace bailando::corpus
