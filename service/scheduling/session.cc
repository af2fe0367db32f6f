// A generation stream's state machine: input buffering, stepping hooks, outbox.
#include "service/scheduling/session.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include "absl/strings/str_cat.h"
#include "service/rpc/status_util.h"
#include "service/rpc/stream_messages.h"

namespace bailando::service {
namespace {

const char* ResultLabel(const absl::Status& status) {
  switch (status.code()) {
    case absl::StatusCode::kOk:
      return "ok";
    case absl::StatusCode::kInvalidArgument:
      return "invalid_argument";
    case absl::StatusCode::kCancelled:
      return "cancelled";
    case absl::StatusCode::kDeadlineExceeded:
      return "deadline_exceeded";
    case absl::StatusCode::kUnavailable:
      return "unavailable";
    default:
      return "error";
  }
}

double Seconds(StreamSession::Clock::duration d) {
  return std::chrono::duration<double>(d).count();
}

// The arrival record of a live stream whose frames are not sent (a paused reader) grows by one
// entry per chunk; past this many (16 bytes each) the newest chunk is merged into the previous
// entry, whose earlier arrival time then stands for both (latencies of those frames read high,
// never low).
constexpr size_t kMaxSampleArrivals = 4096;

}  // namespace

StreamSession::StreamSession(Config config, std::unique_ptr<GenerationSession> generation,
                             std::unique_ptr<StreamingDecoder> decoder, ServiceMetrics* metrics)
    : config_(std::move(config)),
      metrics_(metrics),
      generation_(std::move(generation)),
      decoder_(std::move(decoder)) {
  const StreamOptions& options = config_.options;
  if (options.rotations || options.foot_contacts ||
      options.cleanup != motion::MotionCleanup::kNone) {
    motion::MotionCleaner::Outputs outputs;
    outputs.rotations = options.rotations;
    outputs.foot_contacts = options.foot_contacts;
    cleaner_.emplace(config_.skeleton, options.cleanup, outputs, kDanceFps);
  }
  if (config_.options.input == v1::INPUT_KIND_FEATURES || config_.options.live()) {
    v1::GenerateResponse header;
    *header.mutable_header() = config_.header;
    outbox_.push_back(std::move(header));
  }
  if (config_.options.live() && metrics_ != nullptr) {
    live_counted_ = true;
    metrics_->live_streams.fetch_add(1);
    metrics_->live_feature_delay_seconds.Observe(config_.header.feature_delay_seconds());
  }
}

StreamSession::~StreamSession() {
  std::lock_guard<std::mutex> lock(mu_);
  EndLiveStreamLocked();  // a session dropped without an end (its start failed)
}

double StreamSession::SecondsSinceStart(Clock::time_point t) const {
  return Seconds(t - created_at_);
}

// ---- input ----------------------------------------------------------------------------------

absl::Status StreamSession::AppendFeatures(absl::Span<const float> frames) {
  std::lock_guard<std::mutex> lock(mu_);
  if (ended_) return absl::OkStatus();  // the stream's outcome is already decided
  return AppendFramesLocked(frames, /*beat_column=*/true);
}

absl::Status StreamSession::AppendFramesLocked(absl::Span<const float> frames, bool beat_column) {
  const int64_t n = static_cast<int64_t>(frames.size() / kMusicFeatureDim);
  if (music_frames_received_ + n > config_.max_music_frames) {
    const double seconds = static_cast<double>(config_.max_music_frames) / kMusicFps;
    return absl::InvalidArgumentError(
        config_.options.live()
            ? absl::StrCat("the live stream's music passed ", config_.max_music_frames, " frames (",
                           seconds, " s at 7.5 fps: the server's max_live_duration)")
            : absl::StrCat("the stream sent more than ", config_.max_music_frames,
                           " music frames (the server's max_music_frames limit, ", seconds,
                           " s at 7.5 fps)"));
  }
  const int64_t declared = config_.options.declared_music_frames;
  if (declared > 0 && music_frames_received_ + n > declared) {
    return absl::InvalidArgumentError(absl::StrCat("the stream sent more music frames than the ",
                                                   declared, " declared in options.music_frames"));
  }
  if (beat_column) AppendBeatTimes(frames, music_frames_received_, &beat_times_);
  pending_music_.insert(pending_music_.end(), frames.begin(), frames.end());
  music_frames_received_ += n;
  return absl::OkStatus();
}

absl::Status StreamSession::AppendLiveInput(const LiveInput& input) {
  std::lock_guard<std::mutex> lock(mu_);
  if (ended_) return absl::OkStatus();
  featurize_seconds_ += input.featurize_seconds;
  const int64_t received = arrivals_.empty() ? 0 : arrivals_.back().end_sample;
  if (input.samples_received > received) {
    if (arrivals_.size() >= kMaxSampleArrivals) {
      arrivals_.back().end_sample = input.samples_received;
    } else {
      arrivals_.push_back({input.samples_received, input.arrived});
    }
  }
  // The online beats, not the beat column: they are what the summary reports for PCM input.
  beat_times_.insert(beat_times_.end(), input.beats.begin(), input.beats.end());
  unsent_beats_.insert(unsent_beats_.end(), input.beats.begin(), input.beats.end());
  bpm_ = input.bpm;
  return AppendFramesLocked(input.frames, /*beat_column=*/false);
}

size_t StreamSession::sample_arrivals_kept() const {
  std::lock_guard<std::mutex> lock(mu_);
  return arrivals_.size();
}

int64_t StreamSession::pending_music_bytes() const {
  std::lock_guard<std::mutex> lock(mu_);
  return static_cast<int64_t>(pending_music_.size() * sizeof(float));
}

void StreamSession::SetAudioFeatures(std::vector<float> frames, const MusicBeats& beats,
                                     double featurize_seconds) {
  std::lock_guard<std::mutex> lock(mu_);
  if (ended_) return;
  const int64_t n = static_cast<int64_t>(frames.size() / kMusicFeatureDim);
  v1::GenerateResponse header;
  *header.mutable_header() = config_.header;
  header.mutable_header()->set_expected_frames(n * config_.frames_per_code);
  EnqueueLocked(std::move(header));
  // The music's own beats (the 7.5 fps beat column is zero for audio, music_features.h).
  beat_times_ = beats.seconds;
  pending_music_ = std::move(frames);
  music_frames_received_ = n;
  input_ended_ = true;
  bpm_ = beats.bpm;
  featurize_seconds_ = featurize_seconds;
  if (metrics_ != nullptr) metrics_->featurize_seconds.Observe(featurize_seconds);
}

void StreamSession::EndOfInput() {
  std::lock_guard<std::mutex> lock(mu_);
  input_ended_ = true;
}

void StreamSession::Fail(const absl::Status& status) {
  std::lock_guard<std::mutex> lock(mu_);
  EndWithStatusLocked(status.ok() ? absl::InternalError("stream failed with an OK status")
                                  : status);
}

bool StreamSession::ended() const {
  std::lock_guard<std::mutex> lock(mu_);
  return ended_;
}

bool StreamSession::input_ended() const {
  std::lock_guard<std::mutex> lock(mu_);
  return input_ended_;
}

void StreamSession::EndWithStatusLocked(const absl::Status& status) {
  if (ended_) return;
  ended_ = true;
  final_status_ = status;
  if (!status.ok()) {
    outbox_.clear();
    pending_music_.clear();
  }
  arrivals_.clear();
  EndLiveStreamLocked();
  if (metrics_ != nullptr) metrics_->streams_finished.WithLabel(ResultLabel(status)).Increment();
}

void StreamSession::EndLiveStreamLocked() {
  if (!live_counted_) return;
  live_counted_ = false;
  metrics_->live_streams.fetch_sub(1);
  // Audio files observe the histogram once per file; a live stream once, with its total.
  metrics_->featurize_seconds.Observe(featurize_seconds_);
}

void StreamSession::EnqueueLocked(v1::GenerateResponse message) {
  outbox_.push_back(std::move(message));
}

// ---- output ---------------------------------------------------------------------------------

StreamSession::Output StreamSession::TakeOutput(v1::GenerateResponse* message,
                                                absl::Status* final_status, bool* resume) {
  std::lock_guard<std::mutex> lock(mu_);
  *resume = false;
  if (ended_ && !final_status_.ok()) {
    outbox_.clear();
    *final_status = final_status_;
    return Output::kFinish;
  }
  if (!outbox_.empty()) {
    *message = std::move(outbox_.front());
    outbox_.pop_front();
    if (message->has_motion() && metrics_ != nullptr) {
      metrics_->frames_generated.Increment(static_cast<uint64_t>(message->motion().num_frames()));
    }
    if (waiting_for_output_ && static_cast<int>(outbox_.size()) < config_.outbox_capacity) {
      waiting_for_output_ = false;
      *resume = true;
    }
    return Output::kMessage;
  }
  if (ended_) {
    *final_status = absl::OkStatus();
    return Output::kFinish;
  }
  return Output::kNone;
}

void StreamSession::AttachSink(OutputSink* sink) {
  std::lock_guard<std::mutex> lock(sink_mu_);
  sink_ = sink;
}

void StreamSession::DetachSink() {
  std::lock_guard<std::mutex> lock(sink_mu_);
  sink_ = nullptr;
}

void StreamSession::NotifySink() {
  std::lock_guard<std::mutex> lock(sink_mu_);
  if (sink_ != nullptr) sink_->OnOutputReady();
}

// ---- scheduling -----------------------------------------------------------------------------

StreamSession::Action StreamSession::Prepare(absl::Time now) {
  std::vector<float> arrived;
  bool input_ended = false;
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (ended_) return Action::kEnded;
    if (now >= config_.deadline) {
      EndWithStatusLocked(absl::DeadlineExceededError(
          absl::StrCat("deadline exceeded after ", steps_, " generation steps")));
      return Action::kEnded;
    }
    arrived.swap(pending_music_);
    input_ended = input_ended_;
  }
  if (!arrived.empty()) {
    absl::Status appended = generation_->AppendMusic(arrived);
    if (!appended.ok()) {
      Fail(appended);
      return Action::kEnded;
    }
  }
  if (input_ended && !end_of_music_sent_) {
    const int64_t frames = generation_->music_frames();
    const int64_t declared = config_.options.declared_music_frames;
    if (frames < 2) {
      Fail(absl::InvalidArgumentError(absl::StrCat("the input has ", frames,
                                                   " music frame(s); generation needs at least 2 (",
                                                   2.0 / kMusicFps, " s of music at 7.5 fps)")));
      return Action::kEnded;
    }
    if (declared > 0 && frames != declared) {
      Fail(absl::InvalidArgumentError(
          absl::StrCat("the stream sent ", frames,
                       " music frames but options.music_frames declared ", declared)));
      return Action::kEnded;
    }
    generation_->EndOfMusic();
    end_of_music_sent_ = true;
  }
  if (generation_->StepReady()) {
    std::lock_guard<std::mutex> lock(mu_);
    if (static_cast<int>(outbox_.size()) >= config_.outbox_capacity) {
      waiting_for_output_ = true;
      return Action::kWaitOutput;
    }
    return Action::kStep;
  }
  if (generation_->Finished() && !flushed_) return Action::kFinish;
  return Action::kWaitInput;
}

void StreamSession::AfterStep(int batch_size, double step_seconds) {
  const Clock::time_point now = Clock::now();
  if (!first_step_at_) {
    first_step_at_ = now - std::chrono::duration_cast<Clock::duration>(
                               std::chrono::duration<double>(step_seconds));
  }
  ++steps_;
  batch_size_sum_ += batch_size;
  if (metrics_ != nullptr) metrics_->codes_generated.Increment();
  // Codes the decoder would emit now (exact mode holds back the lookahead).
  const int64_t codes = static_cast<int64_t>(generation_->codes().up.size());
  const int64_t decodable =
      config_.options.low_latency ? codes : codes - config_.decode_context_codes;
  const int64_t pending = decodable - decoder_->frames_emitted() / config_.frames_per_code;
  const bool first_chunk = decoder_->frames_emitted() == 0;
  if (pending <= 0) return;
  // After the first chunk, the decoder waits for min_codes_per_chunk codes: fewer, larger runs.
  // A live stream waits only while it is behind the music (more music is there to step): once
  // it has caught up, its frames are for now and go out at once; when it falls behind (a loaded
  // server), its codes are gathered into larger runs, which is what lets it catch up.
  const bool gather = !config_.options.live() || MusicWaiting();
  if (!first_chunk && gather && pending < config_.min_codes_per_chunk) return;
  absl::Status pushed = PushDecoded(/*final=*/false);
  if (!pushed.ok())
    Fail(absl::InternalError(absl::StrCat("streaming decode failed: ", pushed.message())));
}

absl::Status StreamSession::PushDecoded(bool final) {
  const Clock::time_point start = Clock::now();
  absl::StatusOr<StreamingDecoder::Chunk> chunk = StatusFromExceptions(
      "the decoder", [&] { return decoder_->Push(generation_->codes(), final); });
  const Clock::time_point done = Clock::now();
  if (metrics_ != nullptr) metrics_->decode_seconds.Observe(Seconds(done - start));
  if (!chunk.ok()) return chunk.status();
  if (chunk->num_frames == 0) return absl::OkStatus();
  const int64_t expected_joints = chunk->num_frames * kNumJoints * 3;
  if (static_cast<int64_t>(chunk->joints.size()) != expected_joints ||
      chunk->num_frames % config_.frames_per_code != 0) {
    return absl::InternalError(absl::StrCat("decoder chunk of ", chunk->num_frames, " frames has ",
                                            chunk->joints.size(), " joint values (expected ",
                                            expected_joints, ")"));
  }
  std::optional<motion::CleanedMotion> cleaned;
  if (cleaner_) {
    absl::StatusOr<motion::CleanedMotion> converted =
        cleaner_->Convert(chunk->joints, chunk->num_frames);
    if (!converted.ok()) {
      return absl::Status(converted.status().code(),
                          absl::StrCat("rotations: ", converted.status().message()));
    }
    cleaned = *std::move(converted);
  }
  v1::GenerateResponse message;
  FillMotionChunk(*chunk, config_.options, config_.frames_per_code, cleaned ? &*cleaned : nullptr,
                  message.mutable_motion());
  last_frames_at_ = done;
  std::lock_guard<std::mutex> lock(mu_);
  if (ended_) return absl::OkStatus();
  if (!time_to_first_frame_) {
    time_to_first_frame_ = SecondsSinceStart(done);
    if (metrics_ != nullptr) metrics_->time_to_first_frame_seconds.Observe(*time_to_first_frame_);
  }
  if (config_.options.live()) CompleteLiveChunkLocked(message.mutable_motion(), done);
  EnqueueLocked(std::move(message));
  return absl::OkStatus();
}

void StreamSession::CompleteLiveChunkLocked(v1::MotionChunk* chunk, Clock::time_point queued) {
  chunk->mutable_beat_times_seconds()->Add(unsent_beats_.begin(), unsent_beats_.end());
  unsent_beats_.clear();
  if (arrivals_.empty()) return;
  // Dance frame f belongs to the music f / 60 s after the first sample: sample floor(f * rate /
  // 60) of the input (per channel).
  const double rate = config_.options.pcm.sample_rate_hz;
  auto sample_of = [rate](int64_t frame) {
    return static_cast<int64_t>(std::floor(static_cast<double>(frame) * rate / kDanceFps));
  };
  const int64_t sample = sample_of(chunk->first_frame());
  // The first chunk that brought that sample; a sample past the input's end (the last frames,
  // computed with the front end's end padding) counts from the last chunk.
  auto holder = std::upper_bound(
      arrivals_.begin(), arrivals_.end(), sample,
      [](int64_t s, const SampleArrival& arrival) { return s < arrival.end_sample; });
  const Clock::time_point arrived = holder != arrivals_.end() ? holder->at : arrivals_.back().at;
  if (metrics_ != nullptr) {
    metrics_->live_frame_latency_seconds.Observe(std::max(0.0, Seconds(queued - arrived)));
  }
  // Later chunks start at or after the next frame: keep the entry holding its sample, and the
  // last entry (the input's end).
  const int64_t next_sample = sample_of(chunk->first_frame() + chunk->num_frames());
  while (arrivals_.size() > 1 && arrivals_.front().end_sample <= next_sample) {
    arrivals_.pop_front();
  }
}

void StreamSession::Finish() {
  absl::Status pushed = PushDecoded(/*final=*/true);
  if (!pushed.ok()) {
    Fail(absl::InternalError(absl::StrCat("streaming decode failed: ", pushed.message())));
    return;
  }
  flushed_ = true;
  const int64_t codes = static_cast<int64_t>(generation_->codes().up.size());
  const int64_t frames = decoder_->frames_emitted();
  if (frames != codes * config_.frames_per_code) {
    Fail(absl::InternalError(absl::StrCat("the decoder emitted ", frames, " frames for ", codes,
                                          " codes (expected ", codes * config_.frames_per_code,
                                          ")")));
    return;
  }
  const Clock::time_point now = Clock::now();
  v1::GenerateResponse message;
  v1::GenerationSummary* summary = message.mutable_summary();
  summary->set_frames(frames);
  summary->set_codes(codes);
  summary->set_music_frames(generation_->music_frames());
  std::lock_guard<std::mutex> lock(mu_);
  if (ended_) return;
  summary->mutable_beat_times_seconds()->Add(beat_times_.begin(), beat_times_.end());
  summary->set_bpm(bpm_);
  v1::Timings* timings = summary->mutable_timings();
  timings->set_queue_wait_seconds(queue_wait_seconds_);
  timings->set_featurize_seconds(featurize_seconds_);
  timings->set_ready_wait_seconds(ready_wait_seconds_);
  timings->set_time_to_first_frame_seconds(time_to_first_frame_.value_or(0));
  timings->set_generation_seconds(first_step_at_ ? Seconds(last_frames_at_ - *first_step_at_) : 0);
  timings->set_total_seconds(SecondsSinceStart(now));
  timings->set_steps(steps_);
  timings->set_mean_batch_size(steps_ > 0 ? static_cast<double>(batch_size_sum_) / steps_ : 0);
  EnqueueLocked(std::move(message));
  EndWithStatusLocked(absl::OkStatus());
}

bool StreamSession::MusicWaiting() const {
  if (generation_->StepReady()) return true;
  std::lock_guard<std::mutex> lock(mu_);
  return !pending_music_.empty();
}

bool StreamSession::Runnable() const {
  if (flushed_) return false;
  if (generation_->StepReady() || (end_of_music_sent_ && generation_->Finished())) return true;
  std::lock_guard<std::mutex> lock(mu_);
  return ended_ || !pending_music_.empty() || (input_ended_ && !end_of_music_sent_);
}

bool StreamSession::AwaitsStreamedInput() const {
  std::lock_guard<std::mutex> lock(mu_);
  return (config_.options.input == v1::INPUT_KIND_FEATURES || config_.options.live()) &&
         !input_ended_ && !ended_;
}

bool StreamSession::first_frames_sent() const {
  std::lock_guard<std::mutex> lock(mu_);
  return time_to_first_frame_.has_value();
}

void StreamSession::MarkActivated() {
  std::lock_guard<std::mutex> lock(mu_);
  queue_wait_seconds_ = SecondsSinceStart(Clock::now());
  if (metrics_ != nullptr) metrics_->queue_wait_seconds.Observe(queue_wait_seconds_);
}

void StreamSession::AddReadyWait(double seconds) {
  std::lock_guard<std::mutex> lock(mu_);
  ready_wait_seconds_ += seconds;
}

}  // namespace bailando::service
