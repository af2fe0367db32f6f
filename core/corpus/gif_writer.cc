// GIF89a encoding (the format as in the W3C-hosted GIF89a specification, section numbers below).
#include "core/corpus/gif_writer.h"

#include <algorithm>
#include <cmath>

#include "absl/strings/str_cat.h"
#include "core/common/status_macros.h"

namespace bailando::corpus {
namespace {

constexpr int kRedLevels = 6, kGreenLevels = 7, kBlueLevels = 6;  // 252 cube colours
// Four extra greys, chosen to match the preview renderer's background and floor exactly.
constexpr Rgb kExtraGreys[4] = {{28, 28, 34}, {62, 62, 72}, {110, 110, 122}, {235, 235, 235}};

int Level(uint8_t value, int levels) { return (value * (levels - 1) + 127) / 255; }
uint8_t LevelValue(int level, int levels) {
  return static_cast<uint8_t>((level * 255 + (levels - 1) / 2) / (levels - 1));
}

int CubeIndex(int r, int g, int b) { return (r * kGreenLevels + g) * kBlueLevels + b; }

int DistanceSquared(const Rgb& c, uint8_t r, uint8_t g, uint8_t b) {
  const int dr = c.r - r, dg = c.g - g, db = c.b - b;
  return dr * dr + dg * dg + db * db;
}

// LSB-first bit packing (spec section 22).
class BitWriter {
 public:
  void Put(int code, int bits) {
    buffer_ |= static_cast<uint32_t>(code) << count_;
    count_ += bits;
    while (count_ >= 8) {
      bytes_.push_back(static_cast<uint8_t>(buffer_ & 0xFF));
      buffer_ >>= 8;
      count_ -= 8;
    }
  }
  std::vector<uint8_t> Finish() {
    if (count_ > 0) bytes_.push_back(static_cast<uint8_t>(buffer_ & 0xFF));
    buffer_ = 0;
    count_ = 0;
    return std::move(bytes_);
  }

 private:
  uint32_t buffer_ = 0;
  int count_ = 0;
  std::vector<uint8_t> bytes_;
};

// Open-addressing map (prefix code, next index) -> code for the LZW string table.
class LzwTable {
 public:
  LzwTable() : keys_(kSize, -1), codes_(kSize, 0) {}
  void Clear() { std::fill(keys_.begin(), keys_.end(), -1); }
  int Find(int key) const {
    for (int slot = Hash(key);; slot = (slot + 1) & (kSize - 1)) {
      if (keys_[slot] == key) return codes_[slot];
      if (keys_[slot] < 0) return -1;
    }
  }
  void Insert(int key, int code) {
    int slot = Hash(key);
    while (keys_[slot] >= 0) slot = (slot + 1) & (kSize - 1);
    keys_[slot] = key;
    codes_[slot] = static_cast<int16_t>(code);
  }

 private:
  static constexpr int kSize = 16384;  // > 2 x 4096 entries keeps probes short
  static int Hash(int key) {
    return static_cast<int>((static_cast<uint32_t>(key) * 2654435761u) >> 18);
  }
  std::vector<int> keys_;
  std::vector<int16_t> codes_;
};

void WriteLe16(std::vector<uint8_t>& out, int value) {
  out.push_back(static_cast<uint8_t>(value & 0xFF));
  out.push_back(static_cast<uint8_t>((value >> 8) & 0xFF));
}

}  // namespace

const std::vector<Rgb>& GifPalette() {
  static const std::vector<Rgb> palette = [] {
    std::vector<Rgb> p;
    for (int r = 0; r < kRedLevels; ++r) {
      for (int g = 0; g < kGreenLevels; ++g) {
        for (int b = 0; b < kBlueLevels; ++b) {
          p.push_back(
              {LevelValue(r, kRedLevels), LevelValue(g, kGreenLevels), LevelValue(b, kBlueLevels)});
        }
      }
    }
    for (const Rgb& grey : kExtraGreys) p.push_back(grey);
    return p;
  }();
  return palette;
}

uint8_t NearestPaletteIndex(uint8_t r, uint8_t g, uint8_t b) {
  // The cube is a separable grid, so rounding each channel finds its nearest cube entry.
  int best = CubeIndex(Level(r, kRedLevels), Level(g, kGreenLevels), Level(b, kBlueLevels));
  int best_distance = DistanceSquared(GifPalette()[best], r, g, b);
  for (int i = 0; i < 4; ++i) {
    const int d = DistanceSquared(kExtraGreys[i], r, g, b);
    if (d < best_distance) best = kRedLevels * kGreenLevels * kBlueLevels + i, best_distance = d;
  }
  return static_cast<uint8_t>(best);
}

std::vector<uint8_t> LzwEncode(const std::vector<uint8_t>& indices) {
  constexpr int kMinCodeSize = 8;
  constexpr int kClear = 1 << kMinCodeSize, kEnd = kClear + 1, kFirstFree = kClear + 2;
  constexpr int kMaxCodes = 4096;  // 12-bit codes
  BitWriter bits;
  LzwTable table;
  int code_size = kMinCodeSize + 1;
  int next = kFirstFree;
  // The decoder adds its table entries one code later than the encoder, so it reads a code with
  // enough bits for (next - 1): widen once next exceeds 2^code_size.
  auto emit = [&](int code) {
    if (next > (1 << code_size) && code_size < 12) ++code_size;
    bits.Put(code, code_size);
  };
  emit(kClear);
  if (indices.empty()) {
    emit(kEnd);
    return bits.Finish();
  }
  int prefix = indices[0];
  for (size_t i = 1; i < indices.size(); ++i) {
    const int key = (prefix << 8) | indices[i];
    const int found = table.Find(key);
    if (found >= 0) {
      prefix = found;
      continue;
    }
    emit(prefix);
    if (next < kMaxCodes) {
      table.Insert(key, next++);
    } else {
      emit(kClear);
      table.Clear();
      code_size = kMinCodeSize + 1;
      next = kFirstFree;
    }
    prefix = indices[i];
  }
  emit(prefix);
  emit(kEnd);
  return bits.Finish();
}

GifWriter::GifWriter(std::unique_ptr<std::FILE, FileCloser> file, std::string path, int width,
                     int height)
    : file_(std::move(file)), path_(std::move(path)), width_(width), height_(height) {}

absl::Status GifWriter::Write(const void* data, size_t size) {
  if (!file_) return absl::FailedPreconditionError(absl::StrCat(path_, " is already finished"));
  if (std::fwrite(data, 1, size, file_.get()) != size) {
    return absl::DataLossError(absl::StrCat("short write to ", path_));
  }
  return absl::OkStatus();
}

absl::StatusOr<std::unique_ptr<GifWriter>> GifWriter::Create(const std::string& path, int width,
                                                             int height) {
  if (width < 1 || height < 1 || width > 65535 || height > 65535) {
    return absl::InvalidArgumentError(
        absl::StrCat("GIF size ", width, "x", height, " is outside 1..65535"));
  }
  std::unique_ptr<std::FILE, FileCloser> file(std::fopen(path.c_str(), "wb"));
  if (!file) return absl::UnavailableError(absl::StrCat("cannot create ", path));
  std::unique_ptr<GifWriter> writer(new GifWriter(std::move(file), path, width, height));
  std::vector<uint8_t> header = {'G', 'I', 'F', '8', '9', 'a'};
  // Logical screen descriptor (section 18): global colour table of 2^(7+1) entries, 8-bit colour.
  WriteLe16(header, width);
  WriteLe16(header, height);
  header.push_back(0xF7);
  header.push_back(0);  // background colour index
  header.push_back(0);  // pixel aspect ratio: unspecified
  for (const Rgb& c : GifPalette()) {
    header.push_back(c.r), header.push_back(c.g), header.push_back(c.b);
  }
  // NETSCAPE2.0 application extension: loop forever.
  const uint8_t loop[] = {0x21, 0xFF, 0x0B, 'N', 'E',  'T',  'S',  'C',  'A', 'P',
                          'E',  '2',  '.',  '0', 0x03, 0x01, 0x00, 0x00, 0x00};
  header.insert(header.end(), std::begin(loop), std::end(loop));
  RETURN_IF_ERROR(writer->Write(header.data(), header.size()));
  return writer;
}

absl::Status GifWriter::AddFrame(const RgbImage& frame, int delay_centiseconds) {
  if (frame.width != width_ || frame.height != height_) {
    return absl::InvalidArgumentError(absl::StrCat("frame is ", frame.width, "x", frame.height,
                                                   ", the GIF is ", width_, "x", height_));
  }
  std::vector<uint8_t> indices(static_cast<size_t>(width_) * height_);
  for (size_t i = 0; i < indices.size(); ++i) {
    indices[i] =
        NearestPaletteIndex(frame.pixels[3 * i], frame.pixels[3 * i + 1], frame.pixels[3 * i + 2]);
  }
  // Store only the bounding box of what changed; the rest stays from the previous frame
  // (disposal method 1, "do not dispose").
  int left = 0, top = 0, right = width_ - 1, bottom = height_ - 1;
  if (!previous_.empty()) {
    left = width_, top = height_, right = -1, bottom = -1;
    for (int y = 0; y < height_; ++y) {
      for (int x = 0; x < width_; ++x) {
        const size_t i = static_cast<size_t>(y) * width_ + x;
        if (indices[i] != previous_[i]) {
          left = std::min(left, x), right = std::max(right, x);
          top = std::min(top, y), bottom = std::max(bottom, y);
        }
      }
    }
    if (right < 0) left = top = right = bottom = 0;  // unchanged: a 1x1 patch carries the delay
  }
  const int w = right - left + 1, h = bottom - top + 1;
  std::vector<uint8_t> patch;
  patch.reserve(static_cast<size_t>(w) * h);
  for (int y = top; y <= bottom; ++y) {
    for (int x = left; x <= right; ++x)
      patch.push_back(indices[static_cast<size_t>(y) * width_ + x]);
  }
  std::vector<uint8_t> out;
  // Graphic control extension (section 23): disposal 1, no transparency.
  out.insert(out.end(), {0x21, 0xF9, 0x04, 0x04});
  WriteLe16(out, std::clamp(delay_centiseconds, 0, 65535));
  out.insert(out.end(), {0x00, 0x00});
  // Image descriptor (section 20), no local colour table, not interlaced.
  out.push_back(0x2C);
  WriteLe16(out, left);
  WriteLe16(out, top);
  WriteLe16(out, w);
  WriteLe16(out, h);
  out.push_back(0x00);
  // Table-based image data (section 22): code size, then sub-blocks of at most 255 bytes.
  out.push_back(8);
  const std::vector<uint8_t> lzw = LzwEncode(patch);
  for (size_t pos = 0; pos < lzw.size(); pos += 255) {
    const size_t n = std::min<size_t>(255, lzw.size() - pos);
    out.push_back(static_cast<uint8_t>(n));
    out.insert(out.end(), lzw.begin() + pos, lzw.begin() + pos + n);
  }
  out.push_back(0x00);
  RETURN_IF_ERROR(Write(out.data(), out.size()));
  previous_ = std::move(indices);
  return absl::OkStatus();
}

absl::Status GifWriter::Finish() {
  const uint8_t trailer = 0x3B;
  RETURN_IF_ERROR(Write(&trailer, 1));
  std::FILE* file = file_.release();
  if (std::fclose(file) != 0)
    return absl::DataLossError(absl::StrCat("closing ", path_, " failed"));
  return absl::OkStatus();
}

}  // namespace bailando::corpus
