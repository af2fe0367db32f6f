// An 8-bit RGB raster, (height, width, 3) row-major: what the preview renderer draws and the GIF
// and video writers consume.
#pragma once

#include <cstdint>
#include <vector>

namespace bailando::render {

struct Rgb {
  uint8_t r = 0, g = 0, b = 0;
};

struct RgbImage {
  RgbImage(int w, int h, Rgb fill = {})
      : width(w), height(h), pixels(static_cast<size_t>(w) * h * 3) {
    for (size_t i = 0; i < pixels.size(); i += 3) {
      pixels[i] = fill.r, pixels[i + 1] = fill.g, pixels[i + 2] = fill.b;
    }
  }
  uint8_t* at(int x, int y) { return &pixels[(static_cast<size_t>(y) * width + x) * 3]; }
  const uint8_t* at(int x, int y) const {
    return &pixels[(static_cast<size_t>(y) * width + x) * 3];
  }

  int width;
  int height;
  std::vector<uint8_t> pixels;
};

}  // namespace bailando::render
