// One generation stream's server-side state, shared by its reactor (music in, messages out) and
// the scheduler (model steps, streaming decode). The reactor side only appends input and takes
// output under a short lock; the GenerationSession and StreamingDecoder are touched only by the
// scheduler worker that has claimed the stream (one at a time).
#pragma once

#include <chrono>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/time/time.h"
#include "absl/types/span.h"
#include "bailando/v1/dance.pb.h"
#include "core/audio/music_features.h"
#include "core/generation/dance_model.h"
#include "core/motion/kinematics.h"
#include "service/observability/service_metrics.h"
#include "service/rpc/stream_options.h"

namespace bailando::service {

// Implemented by a stream's reactor: the outbox gained messages, or the stream ended.
class OutputSink {
 public:
  virtual ~OutputSink() = default;
  // Called from worker threads with no scheduler or session lock held.
  virtual void OnOutputReady() = 0;
};

class StreamSession {
 public:
  using Clock = std::chrono::steady_clock;

  struct Config {
    uint64_t id = 0;
    // Whose stream it is, for the per-token limit (Admission): the bearer token, or
    // Admission::kAnonymousClient. Never printed.
    std::string client;
    StreamOptions options;
    // The model version the stream runs on (its GenerationSession's): the scheduler steps it with
    // this model, and holding it keeps the version loaded until the stream ends
    // (service/models/model_registry.h).
    std::shared_ptr<const DanceModel> model;
    // Sent first: at once for feature and PCM input, once the frame count is known for audio
    // input.
    v1::StreamHeader header;
    int64_t frames_per_code = 8;
    // The decoder's lookahead (DanceModel::decode_context_codes): in exact mode a code can be
    // decoded once this many later codes exist.
    int64_t decode_context_codes = 0;
    // After the first motion chunk (sent as early as possible), the decoder runs once this many
    // new codes can be decoded: each run decodes its codes plus the context on both sides, so
    // larger chunks cost less per frame and arrive less often. The stream's end flushes the rest.
    // A live stream gathers codes only while it is behind the music (AfterStep).
    int64_t min_codes_per_chunk = 1;
    int outbox_capacity = 8;  // messages; at capacity the stream is not stepped
    // Per stream: max_music_frames, or for a live (PCM) stream max_live_duration x 7.5.
    int64_t max_music_frames = 4500;
    absl::Time deadline = absl::InfiniteFuture();
    // The skeleton of rotation outputs (options.rotations): the model's rest skeleton.
    motion::RestSkeleton skeleton;
  };

  // `metrics` may be null (unit tests).
  StreamSession(Config config, std::unique_ptr<GenerationSession> generation,
                std::unique_ptr<StreamingDecoder> decoder, ServiceMetrics* metrics);
  ~StreamSession();

  uint64_t id() const { return config_.id; }
  const std::string& client() const { return config_.client; }
  const StreamOptions& options() const { return config_.options; }
  const DanceModel& model() const { return *config_.model; }
  absl::Time deadline() const { return config_.deadline; }

  // ---- input: reactor and featurizer threads ----------------------------------------------
  // Feature input: (n, 438) frames already checked by ValidateFeatureFrames. INVALID_ARGUMENT
  // past max_music_frames or past the declared count.
  absl::Status AppendFeatures(absl::Span<const float> frames);
  // Audio input: the whole music (n, 438) from the front end, which ends the input. Sends the
  // header (now that the frame count is known).
  // Audio input: the extracted features (7.5 fps) and the music's beats (the summary's).
  void SetAudioFeatures(std::vector<float> frames, const MusicBeats& beats,
                        double featurize_seconds);
  // Live (PCM) input: what the front end made of one AudioChunk (or of the half-close).
  struct LiveInput {
    absl::Span<const float> frames;  // (n, 438), n >= 0: the frames that became complete
    std::vector<double> beats;     // committed since the last chunk, seconds from the first sample
    double bpm = 0;                // the online tempo estimate so far
    int64_t samples_received = 0;  // per channel, at the input rate, after this chunk
    Clock::time_point arrived;     // when the chunk reached the server
    double featurize_seconds = 0;  // spent in the front end on it
  };
  // Appends the frames (INVALID_ARGUMENT past max_music_frames, naming max_live_duration), queues
  // the beats for the next motion chunk and the summary, and records when the samples arrived
  // (for bailando_live_frame_latency_seconds).
  absl::Status AppendLiveInput(const LiveInput& input);
  // Bytes of music frames that arrived and no worker has taken yet (float32).
  int64_t pending_music_bytes() const;
  // Entries of the live stream's record of sample arrivals (bounded; tests check it).
  size_t sample_arrivals_kept() const;
  // The client half-closed (feature and PCM input: no more frames).
  void EndOfInput();
  // Ends the stream with a non-OK status (bad input, cancellation, featurizer error, shutdown):
  // pending output is dropped. No effect once the stream has ended.
  void Fail(const absl::Status& status);
  // The scheduler has nothing more to do: the summary is queued (OK) or the stream failed.
  bool ended() const;
  bool input_ended() const;

  // ---- output: the reactor ------------------------------------------------------------------
  enum class Output { kNone, kMessage, kFinish };
  // kMessage: `*message` is the next one to write. kFinish: write nothing more, finish the RPC
  // with `*final_status`. kNone: nothing yet. `*resume` is set when taking the message made room
  // for a paused stream (the caller then notifies the scheduler).
  Output TakeOutput(v1::GenerateResponse* message, absl::Status* final_status, bool* resume);
  void AttachSink(OutputSink* sink);
  void DetachSink();  // the reactor is going away; later notifications are dropped
  void NotifySink();

  // ---- scheduling: the worker that claimed the stream ---------------------------------------
  enum class Action {
    kStep,        // a model step is ready
    kFinish,      // every step has run: flush the decoder and send the summary
    kEnded,       // the stream is over (failed, or finished before)
    kWaitInput,   // the next music frame (or audio) has not arrived
    kWaitOutput,  // outbox full: paused until the reader catches up
  };
  // Moves arrived music into the generation session and decides what the stream needs. Fails
  // the stream (DEADLINE_EXCEEDED, INVALID_ARGUMENT for too little music) where due.
  Action Prepare(absl::Time now);
  GenerationSession* generation() { return generation_.get(); }
  // After a batched step that included this stream: streaming decode into the outbox.
  void AfterStep(int batch_size, double step_seconds);
  // Final decoder flush + summary; the stream then ends OK once its outbox drains.
  void Finish();
  // Whether the stream can make progress if scheduled again now (a step or the final flush is
  // due, or input has arrived that Prepare has not seen).
  bool Runnable() const;
  // Feature or PCM input still open: a frame may arrive at any moment (batch-fill heuristic).
  bool AwaitsStreamedInput() const;
  // Some motion frames are in the outbox (or were taken): the stream's first frames are out.
  bool first_frames_sent() const;
  void MarkActivated();               // got an active slot (ends the queue wait)
  void AddReadyWait(double seconds);  // time spent ready but waiting for a batch

 private:
  void EndWithStatusLocked(const absl::Status& status);  // requires mu_
  void EnqueueLocked(v1::GenerateResponse message);      // requires mu_
  absl::Status PushDecoded(bool final);                  // worker only
  bool MusicWaiting() const;  // music has arrived for a further step (worker only)
  double SecondsSinceStart(Clock::time_point t) const;
  // Requires mu_: appends (n, 438) frames within the frame limit; `beat_column`: the summary's
  // beats are the frames whose beat column is set (feature input).
  absl::Status AppendFramesLocked(absl::Span<const float> frames, bool beat_column);
  // Requires mu_, live streams: puts the beats since the last chunk into `chunk`, observes the
  // latency of its first frame and forgets the arrivals no later frame needs.
  void CompleteLiveChunkLocked(v1::MotionChunk* chunk, Clock::time_point queued);
  void EndLiveStreamLocked();  // requires mu_: the live gauge and the featurize histogram, once

  const Config config_;
  ServiceMetrics* const metrics_;
  const Clock::time_point created_at_ = Clock::now();

  // Worker-owned (the claiming worker only).
  std::unique_ptr<GenerationSession> generation_;
  std::unique_ptr<StreamingDecoder> decoder_;
  // With OutputOptions.rotations, foot_contacts or a cleanup: the stream's cleanup, IK and
  // contacts (their state runs across chunks).
  std::optional<motion::MotionCleaner> cleaner_;
  bool end_of_music_sent_ = false;
  bool flushed_ = false;
  int64_t steps_ = 0;
  int64_t batch_size_sum_ = 0;
  std::optional<Clock::time_point> first_step_at_;
  Clock::time_point last_frames_at_{};

  mutable std::mutex mu_;
  std::vector<float> pending_music_;  // arrived, not yet in generation_
  int64_t music_frames_received_ = 0;
  bool input_ended_ = false;
  std::vector<double> beat_times_;
  double bpm_ = 0;
  double featurize_seconds_ = 0;
  double queue_wait_seconds_ = 0;
  double ready_wait_seconds_ = 0;
  std::optional<double> time_to_first_frame_;
  std::deque<v1::GenerateResponse> outbox_;
  bool waiting_for_output_ = false;
  bool ended_ = false;
  absl::Status final_status_;  // valid once ended_

  // Live (PCM) streams. One entry per received chunk that added samples: the stream's sample count
  // after it and when it arrived. Entries wholly before the next unsent frame's sample are dropped
  // as chunks are queued, so the record spans only the music between the last sent frame and
  // the newest sample (bounded further by kMaxSampleArrivals).
  struct SampleArrival {
    int64_t end_sample = 0;  // samples (per channel) received up to and including this chunk
    Clock::time_point at;
  };
  std::deque<SampleArrival> arrivals_;
  std::vector<double> unsent_beats_;  // committed since the last motion chunk
  bool live_counted_ = false;         // counted in ServiceMetrics::live_streams

  std::mutex sink_mu_;  // ordered before any reactor lock, which is ordered before mu_
  OutputSink* sink_ = nullptr;
};

}  // namespace bailando::service
