// The model facade that service/ and tools/ use: plain types in, plain types out, no LibTorch in
// this header. Owns a loaded Bailando model (choreographic memory + GPT policy) and runs batched
// generation steps for many independent streams.
//
// Time alignment (docs/bailando-model.md, "Generation"): a stream has music frames m[0..N-1] at
// 7.5 fps and start codes (up0, down0) that stand for m[0]. Step k (k = 0..N-2) conditions on
// music m[1..k+1] (windowed) and the codes so far, and appends one (up, down) code pair. After all
// N-1 steps there are N codes per body half, which decode to 8N frames at 60 fps.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/types/span.h"
#include "core/common/constants.h"
#include "core/generation/sampling.h"
#include "core/model/precision.h"
#include "core/motion/rest_skeleton.h"

namespace bailando {

// One code sequence per body half, equal lengths.
struct DanceCodes {
  std::vector<int64_t> up;
  std::vector<int64_t> down;
};

// What a client may ask about the loaded model.
struct ModelInfo {
  std::string name;         // from the model config
  std::string config_json;  // the model directory's config.json, verbatim
  int64_t codebook_size_up = 0;
  int64_t codebook_size_down = 0;
  int64_t block_size = 0;  // GPT context in time steps (29 in Bailando: 28 steps of context + 1)
  int64_t frames_per_code = 0;  // 8 in Bailando
  int64_t default_start_up = 0;
  int64_t default_start_down = 0;
  int64_t num_parameters = 0;
  bool has_critic = false;  // actor-critic checkpoint
  // The skeleton rotation outputs use (BVH, glTF, MotionChunk.local_rotations): the canonical
  // T-pose with this model's bone lengths, the medians over the decode of a fixed code sequence,
  // so that it is the same on every load and known before a stream's first frame.
  motion::RestSkeleton rest_skeleton;
  // The arithmetic the GPT's linear layers run (core/model/precision.h): what LoadOptions or the
  // model config asked for, unless this CPU cannot (bf16 without AVX512-BF16 runs fp32), and then
  // why not (empty when it runs what was asked). The facade does not log; callers print it.
  model::Precision precision = model::Precision::kFp32;
  std::string precision_fallback_reason;
};

struct LoadOptions {
  // Intra-op threads LibTorch may use for one forward pass (0 = leave LibTorch's setting alone).
  int intra_op_threads = 0;
  // The GPT's linear-layer arithmetic; unset = the model config's "precision", else fp32.
  std::optional<model::Precision> precision;
};

struct SessionOptions {
  std::optional<int64_t> start_up;  // default: the model config's start codes
  std::optional<int64_t> start_down;
  // 0 = the reference's default sliding window (shift None). s in [1, block_size - 2] = the
  // reference's cyclic window with shift s (exact key/value reuse within a cycle);
  // s = block_size - 1 is accepted and equals the default window, as in the reference.
  int shift = 0;
  // Greedy by default (the reference's sampler); seeded sampling otherwise (sampling.h).
  SamplingOptions sampling;
};

// One stream's generation state: music received so far, codes generated so far, and the
// attention key/value cache. Not thread-safe; a session is stepped by one thread at a time.
class GenerationSession {
 public:
  virtual ~GenerationSession() = default;

  // Appends music frames (7.5 fps), a multiple of kMusicFeatureDim finite floats.
  virtual absl::Status AppendMusic(absl::Span<const float> frames) = 0;
  // No more music will come; the session finishes after the steps the music allows.
  virtual void EndOfMusic() = 0;

  virtual bool StepReady() const = 0;  // the next step's music frame has arrived
  virtual bool Finished() const = 0;   // EndOfMusic() was called and every step has run
  virtual int64_t music_frames() const = 0;
  virtual int64_t steps_done() const = 0;
  // Codes so far, including the start codes (length steps_done() + 1).
  virtual const DanceCodes& codes() const = 0;
};

class DanceModel {
 public:
  virtual ~DanceModel() = default;

  // Loads a model directory (config.json + weights). Every inconsistency is an error naming the
  // file, tensor or byte offset; a bad file never crashes the process.
  static absl::StatusOr<std::shared_ptr<DanceModel>> Load(const std::string& model_dir,
                                                          const LoadOptions& options = {});

  virtual const ModelInfo& info() const = 0;

  virtual absl::StatusOr<std::unique_ptr<GenerationSession>> NewSession(
      const SessionOptions& options) const = 0;

  // Runs one step for every session in one batched forward pass. Sessions may be at different
  // window lengths and modes. Each must be StepReady() and created by this model. The result for
  // a session does not depend on which other sessions share the batch. Thread-safe for disjoint
  // session sets.
  virtual absl::Status Step(absl::Span<GenerationSession* const> sessions) const = 0;

  // Offline generation: music (N, 438) row-major, N >= 2 -> N codes per half.
  virtual absl::StatusOr<DanceCodes> Generate(absl::Span<const float> music, int64_t num_frames,
                                              const SessionOptions& options) const = 0;

  // VQ-VAE decode of N codes -> (8N, 24, 3) world joint positions in metres, row-major.
  virtual absl::StatusOr<std::vector<float>> DecodeJoints(const DanceCodes& codes) const = 0;

  // Codes of context the decoder needs on each side of a code for its frames to equal the
  // offline decode (the decoder's receptive field, in codes).
  virtual int64_t decode_context_codes() const = 0;

  // Caps the LibTorch intra-op threads of this model's work on the calling thread from now on,
  // unless LoadOptions.intra_op_threads fixes a count for every call: for a thread that runs
  // beside the other workers (the service's express worker), so that their threads together do
  // not outnumber the cores. The default does nothing.
  virtual void LimitCallingThreadIntraOpThreads(int /*threads*/) const {}
};

// Turns a growing code sequence into world-joint frames incrementally.
//  - exact mode: a code's 8 frames are emitted once decode_context_codes() later codes exist (or
//    the stream ends), so the concatenated output equals DecodeJoints() of the whole sequence;
//  - low-latency mode: frames are emitted as soon as their code exists, decoded with the context
//    available then; they can differ from the offline decode near each chunk's right edge.
class StreamingDecoder {
 public:
  struct Chunk {
    int64_t first_frame = 0;  // index of the first frame in the stream (60 fps)
    int64_t num_frames = 0;
    std::vector<float> joints;  // (num_frames, 24, 3) world positions
    DanceCodes codes;           // the codes whose frames these are (num_frames / 8 each)
  };

  virtual ~StreamingDecoder() = default;
  static absl::StatusOr<std::unique_ptr<StreamingDecoder>> Create(
      std::shared_ptr<const DanceModel> model, bool low_latency);

  // Feeds all codes so far (the session's codes(); only the new tail is read) and returns the
  // frames that became ready (possibly none). `final` flushes everything.
  virtual absl::StatusOr<Chunk> Push(const DanceCodes& codes_so_far, bool final) = 0;
  virtual int64_t frames_emitted() const = 0;
};

}  // namespace bailando
