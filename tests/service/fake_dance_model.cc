// TEST DOUBLE of the generation facade and the audio front end (see fake_dance_model.h).
#include "tests/service/fake_dance_model.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <new>
#include <stdexcept>
#include <thread>

#include "absl/strings/ascii.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "core/common/file_io.h"

namespace bailando::testing {
namespace {

constexpr int64_t kCodebook = 64;

class FakeSession : public GenerationSession {
 public:
  FakeSession(const FakeDanceModel* owner, int64_t up, int64_t down, int shift)
      : owner_(owner), shift_(shift) {
    codes_.up.push_back(up);
    codes_.down.push_back(down);
  }

  absl::Status AppendMusic(absl::Span<const float> frames) override {
    if (frames.size() % kMusicFeatureDim != 0) {
      return absl::InvalidArgumentError("fake: music is not a multiple of 438 floats");
    }
    for (float v : frames) {
      if (!std::isfinite(v)) return absl::InvalidArgumentError("fake: non-finite music");
    }
    music_.insert(music_.end(), frames.begin(), frames.end());
    return absl::OkStatus();
  }
  void EndOfMusic() override { end_of_music_ = true; }
  bool StepReady() const override { return music_frames() >= steps_done() + 2; }
  bool Finished() const override { return end_of_music_ && steps_done() + 1 >= music_frames(); }
  int64_t music_frames() const override {
    return static_cast<int64_t>(music_.size() / kMusicFeatureDim);
  }
  int64_t steps_done() const override { return static_cast<int64_t>(codes_.up.size()) - 1; }
  const DanceCodes& codes() const override { return codes_; }

  const FakeDanceModel* owner() const { return owner_; }
  const float* frame(int64_t index) const { return music_.data() + index * kMusicFeatureDim; }
  void Advance() {
    const int64_t k = steps_done();
    auto [up, down] =
        FakeDanceModel::NextCodes(codes_.up.back(), codes_.down.back(), frame(k + 1), shift_, k);
    codes_.up.push_back(up);
    codes_.down.push_back(down);
  }

 private:
  const FakeDanceModel* owner_;
  const int shift_;
  std::vector<float> music_;
  bool end_of_music_ = false;
  DanceCodes codes_;
};

uint64_t Mix(uint64_t h, uint64_t v) {
  h ^= v + 0x9e3779b97f4a7c15ULL + (h << 6) + (h >> 2);
  return h * 0xff51afd7ed558ccdULL;
}

uint64_t FloatBits(float f) {
  uint32_t bits = 0;
  std::memcpy(&bits, &f, sizeof(bits));
  return bits;
}

}  // namespace

FakeDanceModel::FakeDanceModel(Options options) : options_(options) {
  info_.name = options_.name;
  info_.config_json = absl::StrCat("{\"name\": \"", options_.name, "\"}");
  info_.codebook_size_up = kCodebook;
  info_.codebook_size_down = kCodebook;
  info_.block_size = 29;
  info_.frames_per_code = kFramesPerCode;
  info_.default_start_up = (5 + options_.start_code_offset) % kCodebook;
  info_.default_start_down = (7 + options_.start_code_offset) % kCodebook;
  info_.num_parameters = 1;
  std::array<double, kNumJoints> lengths{};
  for (int j = 1; j < kNumJoints; ++j) lengths[j] = 0.1;
  info_.rest_skeleton = motion::MakeRestSkeleton(lengths);
}

std::pair<int64_t, int64_t> FakeDanceModel::NextCodes(int64_t up, int64_t down,
                                                      const float* music_frame, int shift,
                                                      int64_t step) {
  uint64_t h = Mix(static_cast<uint64_t>(up), static_cast<uint64_t>(down));
  for (int column : {0, 5, 53, 100, 437}) h = Mix(h, FloatBits(music_frame[column]));
  h = Mix(h, static_cast<uint64_t>(shift));
  h = Mix(h, static_cast<uint64_t>(step));
  return {static_cast<int64_t>(h % kCodebook), static_cast<int64_t>((h >> 20) % kCodebook)};
}

absl::StatusOr<std::unique_ptr<GenerationSession>> FakeDanceModel::NewSession(
    const SessionOptions& options) const {
  const int64_t up = options.start_up.value_or(info_.default_start_up);
  const int64_t down = options.start_down.value_or(info_.default_start_down);
  if (up < 0 || up >= kCodebook || down < 0 || down >= kCodebook) {
    return absl::InvalidArgumentError("fake: start code out of range");
  }
  if (options.shift < 0 || options.shift > info_.block_size - 1) {
    return absl::InvalidArgumentError("fake: shift out of range");
  }
  return std::make_unique<FakeSession>(this, up, down, options.shift);
}

absl::Status FakeDanceModel::Step(absl::Span<GenerationSession* const> sessions) const {
  std::vector<FakeSession*> fakes;
  for (GenerationSession* s : sessions) {
    auto* fake = dynamic_cast<FakeSession*>(s);
    if (fake == nullptr || fake->owner() != this)
      return absl::InvalidArgumentError("fake: foreign session");
    if (!fake->StepReady()) return absl::FailedPreconditionError("fake: session not StepReady");
    if (fake->frame(fake->steps_done() + 1)[1] == kPoisonValue) {
      return absl::InternalError("fake: poisoned music frame");  // nobody advanced
    }
    if (fake->frame(fake->steps_done() + 1)[1] == kThrowValue) throw std::bad_alloc();
    fakes.push_back(fake);
  }
  if (options_.before_step) options_.before_step(sessions);
  if (options_.step_delay.count() > 0) std::this_thread::sleep_for(options_.step_delay);
  for (FakeSession* fake : fakes) fake->Advance();
  steps_run_ += static_cast<int64_t>(fakes.size());
  std::lock_guard<std::mutex> lock(mu_);
  batch_sizes_.push_back(static_cast<int>(fakes.size()));
  return absl::OkStatus();
}

absl::StatusOr<DanceCodes> FakeDanceModel::Generate(absl::Span<const float> music,
                                                    int64_t num_frames,
                                                    const SessionOptions& options) const {
  if (num_frames < 2 || music.size() != static_cast<size_t>(num_frames) * kMusicFeatureDim) {
    return absl::InvalidArgumentError("fake: Generate needs (N >= 2, 438) music");
  }
  DanceCodes codes;
  codes.up.push_back(options.start_up.value_or(info_.default_start_up));
  codes.down.push_back(options.start_down.value_or(info_.default_start_down));
  for (int64_t k = 0; k + 1 < num_frames; ++k) {
    auto [up, down] = NextCodes(codes.up.back(), codes.down.back(),
                                music.data() + (k + 1) * kMusicFeatureDim, options.shift, k);
    codes.up.push_back(up);
    codes.down.push_back(down);
  }
  return codes;
}

void FakeDanceModel::DecodeCode(const DanceCodes& codes, int64_t index, int64_t available,
                                float* out) const {
  const int64_t context = options_.decode_context_codes;
  double base = 0;
  for (int64_t c = std::max<int64_t>(0, index - context); c <= index + context && c < available;
       ++c) {
    base +=
        (codes.up[c] * 0.01 + codes.down[c] * 0.001) * (1.0 + 0.1 * static_cast<double>(c - index));
  }
  for (int64_t f = 0; f < kFramesPerCode; ++f) {
    for (int j = 0; j < kNumJoints; ++j) {
      for (int a = 0; a < 3; ++a) {
        *out++ = static_cast<float>(base + 0.001 * static_cast<double>(index * kFramesPerCode + f) +
                                    0.0001 * j + 0.00001 * a);
      }
    }
  }
}

absl::StatusOr<std::vector<float>> FakeDanceModel::DecodeJoints(const DanceCodes& codes) const {
  const int64_t n = static_cast<int64_t>(codes.up.size());
  std::vector<float> joints(static_cast<size_t>(n * kFramesPerCode * kNumJoints * 3));
  for (int64_t i = 0; i < n; ++i)
    DecodeCode(codes, i, n, joints.data() + i * kFramesPerCode * kNumJoints * 3);
  return joints;
}

std::vector<int> FakeDanceModel::batch_sizes() const {
  std::lock_guard<std::mutex> lock(mu_);
  return batch_sizes_;
}

int FakeDanceModel::max_batch_size() const {
  std::lock_guard<std::mutex> lock(mu_);
  int best = 0;
  for (int b : batch_sizes_) best = std::max(best, b);
  return best;
}

absl::StatusOr<StreamingDecoder::Chunk> FakeStreamingDecoder::Push(const DanceCodes& codes_so_far,
                                                                   bool final) {
  const int64_t n = static_cast<int64_t>(codes_so_far.up.size());
  const int64_t context = model_->decode_context_codes();
  const int64_t ready = (final || low_latency_) ? n : std::max<int64_t>(0, n - context);
  Chunk chunk;
  chunk.first_frame = codes_emitted_ * kFramesPerCode;
  if (ready <= codes_emitted_) return chunk;
  const int64_t count = ready - codes_emitted_;
  chunk.num_frames = count * kFramesPerCode;
  chunk.joints.resize(static_cast<size_t>(chunk.num_frames * kNumJoints * 3));
  for (int64_t i = 0; i < count; ++i) {
    model_->DecodeCode(codes_so_far, codes_emitted_ + i, n,
                       chunk.joints.data() + i * kFramesPerCode * kNumJoints * 3);
  }
  chunk.codes.up.assign(codes_so_far.up.begin() + codes_emitted_, codes_so_far.up.begin() + ready);
  chunk.codes.down.assign(codes_so_far.down.begin() + codes_emitted_,
                          codes_so_far.down.begin() + ready);
  codes_emitted_ = ready;
  return chunk;
}

absl::StatusOr<MusicFeatures> FakeExtractFeatures(absl::Span<const uint8_t> audio,
                                                  FeatureProfile profile, const AudioLimits& limits,
                                                  const ExtractOptions& options) {
  if (audio.size() >= 4 && std::memcmp(audio.data(), "SLOW", 4) == 0) {
    for (int i = 0; i < 1200; ++i) {
      if (options.keep_going) {
        absl::Status going = options.keep_going();
        if (!going.ok()) return going;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
  }
  if (audio.size() >= 5 && std::memcmp(audio.data(), "THROW", 5) == 0) {
    throw std::runtime_error("fake front end: thrown on request");
  }
  if (audio.size() < 3 || std::memcmp(audio.data(), "BAD", 3) == 0) {
    return absl::InvalidArgumentError(
        "fake front end: cannot decode the audio (not a known format)");
  }
  if (static_cast<int64_t>(audio.size()) > limits.max_input_bytes) {
    return absl::InvalidArgumentError("fake front end: input too large");
  }
  MusicFeatures out;
  out.profile = profile;
  out.num_frames = 1 + static_cast<int64_t>(audio.size() / 64);
  if (static_cast<double>(out.num_frames) / 7.5 > limits.max_duration_seconds) {
    return absl::InvalidArgumentError("fake front end: audio longer than max_duration_seconds");
  }
  out.features.resize(static_cast<size_t>(out.num_frames * kMusicFeatureDim));
  for (int64_t t = 0; t < out.num_frames; ++t) {
    for (int c = 0; c < kMusicFeatureDim; ++c) {
      out.features[t * kMusicFeatureDim + c] = audio[(t * 64 + c) % audio.size()] / 255.0;
    }
    const bool beat = t % 4 == 0;
    out.features[t * kMusicFeatureDim + 53] = beat ? 1.0 : 0.0;
    if (beat) out.beat_frames.push_back(t);
  }
  out.bpm = 112.5;
  if (options.music_beats) {  // not the beat column: a beat every 0.5 s, 120 bpm
    out.music_beats.tracked = true;
    out.music_beats.bpm = 120;
    for (double t = 0.25; t < out.num_frames / 7.5; t += 0.5) out.music_beats.seconds.push_back(t);
  }
  return out;
}

void LoadGate::Open() {
  std::lock_guard<std::mutex> lock(mu);
  open = true;
  cv.notify_all();
}

void LoadGate::Wait() {
  std::unique_lock<std::mutex> lock(mu);
  cv.wait(lock, [&] { return open; });
}

service::ModelBackend FakeBackend(std::shared_ptr<FakeDanceModel> model,
                                  std::shared_ptr<LoadGate> load_gate) {
  service::ModelBackend backend;
  backend.load_model = [model, load_gate](
                           const std::string&,
                           const LoadOptions&) -> absl::StatusOr<std::shared_ptr<DanceModel>> {
    if (load_gate != nullptr) load_gate->Wait();
    return std::static_pointer_cast<DanceModel>(model);
  };
  backend.make_decoder = [](std::shared_ptr<const DanceModel> m,
                            bool low_latency) -> absl::StatusOr<std::unique_ptr<StreamingDecoder>> {
    auto fake = std::dynamic_pointer_cast<const FakeDanceModel>(m);
    if (fake == nullptr) return absl::InternalError("fake decoder needs the fake model");
    return std::make_unique<FakeStreamingDecoder>(fake, low_latency);
  };
  backend.extract_features = FakeExtractFeatures;
  backend.validate_pcm_format = [](const PcmFormat& format) { return ValidatePcmFormat(format); };
  backend.make_live_extractor = [](const PcmFormat& format, const LiveFeatureOptions& options) {
    return LiveFeatureExtractor::Create(format, options);
  };
  return backend;
}

FakeDanceModel::Options FakeModelOptionsFor(FakeDanceModel::Options options, int64_t offset) {
  options.start_code_offset = offset;
  return options;
}

service::ModelBackend FakeRepositoryBackend(FakeDanceModel::Options options) {
  service::ModelBackend backend = FakeBackend(nullptr);
  backend.load_model = [options](
                           const std::string& dir,
                           const LoadOptions&) -> absl::StatusOr<std::shared_ptr<DanceModel>> {
    absl::StatusOr<std::string> text =
        ReadFile((std::filesystem::path(dir) / kFakeModelFile).string(), 1024);
    if (!text.ok()) return text.status();
    int64_t offset = 0;
    if (!absl::SimpleAtoi(absl::StripAsciiWhitespace(*text), &offset) || offset < 0) {
      return absl::InvalidArgumentError(
          absl::StrCat(dir, "/", kFakeModelFile, ": not a start code offset: '", *text, "'"));
    }
    return std::make_shared<FakeDanceModel>(FakeModelOptionsFor(options, offset));
  };
  return backend;
}

void WriteFakeModelVersion(const std::string& dir, int64_t offset) {
  std::filesystem::create_directories(dir);
  if (!WriteFileAtomically((std::filesystem::path(dir) / kFakeModelFile).string(),
                           absl::StrCat(offset, "\n"))
           .ok()) {
    std::abort();  // a test's own temporary folder
  }
}

std::vector<float> MakeMusic(int64_t frames, uint32_t seed) {
  std::vector<float> music(static_cast<size_t>(frames * kMusicFeatureDim));
  uint32_t state = seed * 2654435761u + 12345u;
  for (int64_t t = 0; t < frames; ++t) {
    for (int c = 0; c < kMusicFeatureDim; ++c) {
      state = state * 1664525u + 1013904223u;
      music[t * kMusicFeatureDim + c] =
          static_cast<float>(state >> 8) / static_cast<float>(1 << 24) * 2.0f - 1.0f;
    }
    music[t * kMusicFeatureDim + 53] = (t % 4 == 0) ? 1.0f : 0.0f;
  }
  return music;
}

}  // namespace bailando::testing
