// TEST DOUBLE of the generation facade (DanceModel, GenerationSession, StreamingDecoder) and of
// the audio front end, for the service's unit and protocol tests. Deterministic and cheap; NOT
// Bailando: codes are a hash of the music and the previous codes, joints a function of the codes.
// It follows the facade's contract where the service relies on it: step k needs music frame
// k + 1, N music frames give N codes and 8N frames, results do not depend on batching, the
// exact-mode decoder equals the offline decode and the low-latency one differs near chunk edges.
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "core/audio/music_features.h"
#include "core/generation/dance_model.h"
#include "service/model_backend.h"

namespace bailando::testing {

// Music frames whose column 1 holds this value make the fake's Step fail for that stream
// (to test that one stream's failure leaves the others alone).
inline constexpr float kPoisonValue = 12345.0f;
// ... and this value makes it throw std::bad_alloc instead (to test that an exception on a worker
// thread fails that stream only). Audio bytes that begin with "THROW" make the fake front end
// throw std::runtime_error; "SLOW" makes it take a minute, asking options.keep_going every
// 50 ms (to test that a cancelled extraction stops).
inline constexpr float kThrowValue = 54321.0f;

class FakeDanceModel : public DanceModel {
 public:
  struct Options {
    std::chrono::microseconds step_delay{0};  // sleep per batched Step (emulates compute)
    int64_t decode_context_codes = 2;
    // Called at the start of every valid batched Step with its sessions (tests hold a step here).
    std::function<void(absl::Span<GenerationSession* const>)> before_step;
    std::string name = "fake-test-double";  // ModelInfo::name
    // Added to the default start codes (mod the codebook): models that differ by it give
    // different codes for the same music (model versions in the repository tests).
    int64_t start_code_offset = 0;
  };
  explicit FakeDanceModel(Options options);
  FakeDanceModel() : FakeDanceModel(Options{}) {}

  const ModelInfo& info() const override { return info_; }
  absl::StatusOr<std::unique_ptr<GenerationSession>> NewSession(
      const SessionOptions& options) const override;
  absl::Status Step(absl::Span<GenerationSession* const> sessions) const override;
  absl::StatusOr<DanceCodes> Generate(absl::Span<const float> music, int64_t num_frames,
                                      const SessionOptions& options) const override;
  absl::StatusOr<std::vector<float>> DecodeJoints(const DanceCodes& codes) const override;
  int64_t decode_context_codes() const override { return options_.decode_context_codes; }

  // Joints (8 frames, 24 x 3) of code `index` of `codes`, seeing codes[index - C .. index + C]
  // within [0, available) (C = decode_context_codes).
  void DecodeCode(const DanceCodes& codes, int64_t index, int64_t available, float* out) const;
  // Next code pair from the previous pair, the music frame it conditions on and the shift.
  static std::pair<int64_t, int64_t> NextCodes(int64_t up, int64_t down, const float* music_frame,
                                               int shift, int64_t step);

  // Batch sizes of every Step call so far.
  std::vector<int> batch_sizes() const;
  int max_batch_size() const;
  int64_t steps_run() const { return steps_run_.load(); }

 private:
  const Options options_;
  ModelInfo info_;
  mutable std::mutex mu_;
  mutable std::vector<int> batch_sizes_;
  mutable std::atomic<int64_t> steps_run_{0};
};

class FakeStreamingDecoder : public StreamingDecoder {
 public:
  FakeStreamingDecoder(std::shared_ptr<const FakeDanceModel> model, bool low_latency)
      : model_(std::move(model)), low_latency_(low_latency) {}
  absl::StatusOr<Chunk> Push(const DanceCodes& codes_so_far, bool final) override;
  int64_t frames_emitted() const override { return codes_emitted_ * 8; }

 private:
  std::shared_ptr<const FakeDanceModel> model_;
  const bool low_latency_;
  int64_t codes_emitted_ = 0;
};

// Deterministic "front end": one 7.5 fps frame per 64 bytes of input (at least 2 for any input of
// 128+ bytes); bytes starting with "BAD" are undecodable (INVALID_ARGUMENT). Music beats, when
// asked for, every 0.5 s from 0.25 s at 120 bpm (unlike the beat column: every 4th frame).
absl::StatusOr<MusicFeatures> FakeExtractFeatures(absl::Span<const uint8_t> audio,
                                                  FeatureProfile profile, const AudioLimits& limits,
                                                  const ExtractOptions& options);

// A ModelBackend whose load returns `model` (after `load_gate` opens, if given). Its live (PCM)
// front end is the real one (core/audio/live_features.h): PCM is samples, which a double could
// only featurise by doing the same work, and the real one is deterministic and cheap.
struct LoadGate {
  std::mutex mu;
  std::condition_variable cv;
  bool open = false;
  void Open();
  void Wait();
};
service::ModelBackend FakeBackend(std::shared_ptr<FakeDanceModel> model,
                                  std::shared_ptr<LoadGate> load_gate = nullptr);

// A ModelBackend for model repositories: load_model reads the version folder's kFakeModelFile,
// which holds FakeDanceModel's start_code_offset (an integer; anything else fails the load with
// INVALID_ARGUMENT), and makes a new model with it and `options` (FakeModelOptionsFor).
inline constexpr char kFakeModelFile[] = "fake-model.txt";
service::ModelBackend FakeRepositoryBackend(FakeDanceModel::Options options = {});
// The options a version folder's model gets (to build its offline reference).
FakeDanceModel::Options FakeModelOptionsFor(FakeDanceModel::Options options, int64_t offset);
// Writes a version folder `dir` (created) holding a fake model with that offset.
void WriteFakeModelVersion(const std::string& dir, int64_t offset);

// Deterministic pseudo-random finite features (n, 438), different per seed.
std::vector<float> MakeMusic(int64_t frames, uint32_t seed);

}  // namespace bailando::testing
