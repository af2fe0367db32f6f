// GIF89a encoding with giflib; the palette mapping and the changed-rectangle logic are ours.
#include "core/render/gif_writer.h"

#include <gif_lib.h>

#include <algorithm>

#include "absl/strings/str_cat.h"
#include "core/common/file_io.h"
#include "core/common/status_macros.h"

namespace bailando::render {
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

// giflib's output callback: appends to the AtomicFileWriter in UserData.
int WriteToFile(GifFileType* gif, const GifByteType* data, int length) {
  auto* file = static_cast<AtomicFileWriter*>(gif->UserData);
  return file->Write(data, static_cast<size_t>(length)).ok() ? length : 0;
}

}  // namespace

struct GifWriter::State {
  AtomicFileWriter file;
  GifFileType* gif = nullptr;
  int width = 0, height = 0;
  std::vector<uint8_t> previous;  // palette indices of the frame before

  absl::Status Error(const char* what, int code) const {
    return absl::DataLossError(
        absl::StrCat(file.path(), ": GIF ", what, ": ", GifErrorString(code)));
  }
};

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

GifWriter::GifWriter(std::unique_ptr<State> state) : state_(std::move(state)) {}

GifWriter::~GifWriter() {
  if (state_ && state_->gif != nullptr) {
    int error = 0;
    EGifCloseFile(state_->gif, &error);  // the AtomicFileWriter then removes the partial file
  }
}

absl::StatusOr<std::unique_ptr<GifWriter>> GifWriter::Create(const std::string& path, int width,
                                                             int height) {
  if (width < 1 || height < 1 || width > 65535 || height > 65535) {
    return absl::InvalidArgumentError(
        absl::StrCat("GIF size ", width, "x", height, " is outside 1..65535"));
  }
  ASSIGN_OR_RETURN(AtomicFileWriter file, AtomicFileWriter::Open(path));
  auto state = std::make_unique<State>(State{std::move(file), nullptr, width, height, {}});
  int error = 0;
  state->gif = EGifOpen(&state->file, WriteToFile, &error);
  if (state->gif == nullptr) return state->Error("open", error);
  std::unique_ptr<GifWriter> writer(new GifWriter(std::move(state)));
  State& s = *writer->state_;
  EGifSetGifVersion(s.gif, /*gif89=*/true);

  std::vector<GifColorType> colours;
  for (const Rgb& c : GifPalette()) colours.push_back({c.r, c.g, c.b});
  ColorMapObject* map = GifMakeMapObject(static_cast<int>(colours.size()), colours.data());
  if (map == nullptr) return absl::ResourceExhaustedError("GIF colour map");
  const int put = EGifPutScreenDesc(s.gif, width, height, /*GifColorRes=*/8, /*background=*/0, map);
  GifFreeMapObject(map);
  if (put == GIF_ERROR) return s.Error("screen descriptor", s.gif->Error);

  // NETSCAPE2.0 application extension: loop forever.
  static const GifByteType kNetscape[] = {'N', 'E', 'T', 'S', 'C', 'A', 'P', 'E', '2', '.', '0'};
  static const GifByteType kLoopForever[] = {0x01, 0x00, 0x00};
  if (EGifPutExtensionLeader(s.gif, APPLICATION_EXT_FUNC_CODE) == GIF_ERROR ||
      EGifPutExtensionBlock(s.gif, sizeof(kNetscape), kNetscape) == GIF_ERROR ||
      EGifPutExtensionBlock(s.gif, sizeof(kLoopForever), kLoopForever) == GIF_ERROR ||
      EGifPutExtensionTrailer(s.gif) == GIF_ERROR) {
    return s.Error("loop extension", s.gif->Error);
  }
  return writer;
}

absl::Status GifWriter::AddFrame(const RgbImage& frame, int delay_centiseconds) {
  if (!state_ || state_->gif == nullptr) {
    return absl::FailedPreconditionError("the GIF is already finished");
  }
  State& s = *state_;
  if (frame.width != s.width || frame.height != s.height) {
    return absl::InvalidArgumentError(absl::StrCat("frame is ", frame.width, "x", frame.height,
                                                   ", the GIF is ", s.width, "x", s.height));
  }
  std::vector<uint8_t> indices(static_cast<size_t>(s.width) * s.height);
  for (size_t i = 0; i < indices.size(); ++i) {
    indices[i] =
        NearestPaletteIndex(frame.pixels[3 * i], frame.pixels[3 * i + 1], frame.pixels[3 * i + 2]);
  }
  // Store only the bounding box of what changed; the rest stays from the previous frame
  // (disposal method 1, "do not dispose").
  int left = 0, top = 0, right = s.width - 1, bottom = s.height - 1;
  if (!s.previous.empty()) {
    left = s.width, top = s.height, right = -1, bottom = -1;
    for (int y = 0; y < s.height; ++y) {
      for (int x = 0; x < s.width; ++x) {
        const size_t i = static_cast<size_t>(y) * s.width + x;
        if (indices[i] != s.previous[i]) {
          left = std::min(left, x), right = std::max(right, x);
          top = std::min(top, y), bottom = std::max(bottom, y);
        }
      }
    }
    if (right < 0) left = top = right = bottom = 0;  // unchanged: a 1x1 patch carries the delay
  }
  GraphicsControlBlock control{};
  control.DisposalMode = DISPOSE_DO_NOT;
  control.DelayTime = std::clamp(delay_centiseconds, 0, 65535);
  control.TransparentColor = NO_TRANSPARENT_COLOR;
  GifByteType extension[4];
  const size_t extension_size = EGifGCBToExtension(&control, extension);
  if (EGifPutExtension(s.gif, GRAPHICS_EXT_FUNC_CODE, static_cast<int>(extension_size),
                       extension) == GIF_ERROR) {
    return s.Error("control block", s.gif->Error);
  }
  const int w = right - left + 1, h = bottom - top + 1;
  if (EGifPutImageDesc(s.gif, left, top, w, h, /*interlace=*/false, nullptr) == GIF_ERROR) {
    return s.Error("image descriptor", s.gif->Error);
  }
  for (int y = top; y <= bottom; ++y) {
    GifPixelType* row = &indices[static_cast<size_t>(y) * s.width + left];
    if (EGifPutLine(s.gif, row, w) == GIF_ERROR) return s.Error("image data", s.gif->Error);
  }
  s.previous = std::move(indices);
  return absl::OkStatus();
}

absl::Status GifWriter::Finish() {
  if (!state_ || state_->gif == nullptr) {
    return absl::FailedPreconditionError("the GIF is already finished");
  }
  State& s = *state_;
  int error = 0;
  const int closed = EGifCloseFile(s.gif, &error);  // writes the trailer, frees the handle
  s.gif = nullptr;
  if (closed == GIF_ERROR) return s.Error("close", error);
  return s.file.Commit();
}

}  // namespace bailando::render
