// Batching scheduler + stream sessions against the facade TEST DOUBLE: results independent of
// batching, limits, fairness, backpressure, cancellation, deadlines, failure isolation.
#include "service/scheduling/scheduler.h"

#include <gtest/gtest.h>
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <thread>

#include "absl/time/clock.h"
#include "service/rpc/stream_messages.h"
#include "tests/service/fake_dance_model.h"
#include "tests/service/stream_collector.h"

namespace bailando::service {
namespace {

using bailando::testing::FakeDanceModel;
using bailando::testing::MakeMusic;
using bailando::testing::StreamCollector;
using namespace std::chrono_literals;

struct Harness {
  explicit Harness(SchedulerConfig config = {}, Admission::Limits limits = {},
                   FakeDanceModel::Options model_options = {})
      : model(std::make_shared<FakeDanceModel>(model_options)),
        admission(limits),
        scheduler(config, &admission, nullptr) {}

  std::shared_ptr<StreamSession> NewStream(StreamOptions options = {}, int outbox = 8,
                                           absl::Time deadline = absl::InfiniteFuture(),
                                           int64_t codes_per_chunk = 1) {
    options.session.start_up = options.session.start_up.value_or(model->info().default_start_up);
    options.session.start_down =
        options.session.start_down.value_or(model->info().default_start_down);
    StreamSession::Config config;
    config.id = next_id++;
    config.options = options;
    config.model = model;
    config.header = MakeStreamHeader(model->info(), options, 0);
    config.decode_context_codes = model->decode_context_codes();
    config.min_codes_per_chunk = codes_per_chunk;
    config.outbox_capacity = outbox;
    config.max_music_frames = 1000;
    config.deadline = deadline;
    auto generation = model->NewSession(options.session);
    auto decoder =
        std::make_unique<bailando::testing::FakeStreamingDecoder>(model, options.low_latency);
    return std::make_shared<StreamSession>(config, *std::move(generation), std::move(decoder),
                                           nullptr);
  }
  void Feed(StreamSession& session, const std::vector<float>& music) {
    ASSERT_TRUE(session.AppendFeatures(music).ok());
    scheduler.Notify(session.id());
  }
  void End(StreamSession& session) {
    session.EndOfInput();
    scheduler.Notify(session.id());
  }
  DanceCodes Offline(const std::vector<float>& music) {
    SessionOptions options;
    return *model->Generate(music, static_cast<int64_t>(music.size() / kMusicFeatureDim), options);
  }

  std::shared_ptr<FakeDanceModel> model;
  Admission admission;
  Scheduler scheduler;
  uint64_t next_id = 1;
};

bool WaitFor(const std::function<bool()>& condition, std::chrono::milliseconds timeout = 10000ms) {
  const auto until = std::chrono::steady_clock::now() + timeout;
  while (!condition()) {
    if (std::chrono::steady_clock::now() > until) return false;
    std::this_thread::sleep_for(1ms);
  }
  return true;
}

TEST(SchedulerTest, SingleStreamMatchesOfflineGenerationAndDecode) {
  Harness h;
  auto stream = h.NewStream();
  StreamCollector out(stream, &h.scheduler);
  ASSERT_TRUE(h.scheduler.Submit(stream).ok());
  const std::vector<float> music = MakeMusic(40, 1);
  h.Feed(*stream, music);
  h.End(*stream);
  ASSERT_TRUE(out.WaitDone());
  ASSERT_TRUE(out.status().ok()) << out.status();

  const auto messages = out.messages();
  ASSERT_GE(messages.size(), 3u);
  EXPECT_TRUE(messages.front().has_header());
  EXPECT_TRUE(messages.back().has_summary());
  int64_t next_frame = 0;
  for (size_t i = 1; i + 1 < messages.size(); ++i) {
    ASSERT_TRUE(messages[i].has_motion()) << i;
    EXPECT_EQ(messages[i].motion().first_frame(), next_frame);
    EXPECT_EQ(messages[i].motion().first_code() * 8, next_frame);
    next_frame += messages[i].motion().num_frames();
  }
  const DanceCodes offline = h.Offline(music);
  EXPECT_EQ(out.codes().up, offline.up);
  EXPECT_EQ(out.codes().down, offline.down);
  EXPECT_EQ(out.joints(), *h.model->DecodeJoints(offline));  // exact mode: bit-identical

  const v1::GenerationSummary& summary = messages.back().summary();
  EXPECT_EQ(summary.frames(), 320);
  EXPECT_EQ(summary.codes(), 40);
  EXPECT_EQ(summary.music_frames(), 40);
  EXPECT_EQ(summary.timings().steps(), 39);
  ASSERT_EQ(summary.beat_times_seconds_size(), 10);  // MakeMusic: a beat every 4th frame
  EXPECT_DOUBLE_EQ(summary.beat_times_seconds(1), 4 / 7.5);
}

TEST(SchedulerTest, FeatureFramesAreConsumedAsTheyArrive) {
  Harness h;
  auto stream = h.NewStream();
  StreamCollector out(stream, &h.scheduler);
  ASSERT_TRUE(h.scheduler.Submit(stream).ok());
  const std::vector<float> music = MakeMusic(12, 2);
  const auto frames = [&](int from, int to) {
    return std::vector<float>(music.begin() + from * kMusicFeatureDim,
                              music.begin() + to * kMusicFeatureDim);
  };
  h.Feed(*stream, frames(0, 1));
  std::this_thread::sleep_for(30ms);
  EXPECT_EQ(h.model->steps_run(), 0);  // step 0 needs music frame 1
  h.Feed(*stream, frames(1, 6));
  EXPECT_TRUE(WaitFor([&] { return h.model->steps_run() == 5; }));
  std::this_thread::sleep_for(30ms);
  EXPECT_EQ(h.model->steps_run(), 5);  // no step without its frame
  EXPECT_FALSE(out.done());
  h.Feed(*stream, frames(6, 12));
  h.End(*stream);
  ASSERT_TRUE(out.WaitDone());
  ASSERT_TRUE(out.status().ok()) << out.status();
  EXPECT_EQ(out.codes().up, h.Offline(music).up);
}

TEST(SchedulerTest, ConcurrentStreamsAreBatchedAndEachMatchesItsOfflineResult) {
  SchedulerConfig config;
  config.max_batch = 4;
  FakeDanceModel::Options model_options;
  model_options.step_delay = 500us;
  Harness h(config, {}, model_options);
  std::vector<std::shared_ptr<StreamSession>> streams;
  std::vector<std::unique_ptr<StreamCollector>> outs;
  std::vector<std::vector<float>> musics;
  for (int i = 0; i < 8; ++i) {
    streams.push_back(h.NewStream());
    outs.push_back(std::make_unique<StreamCollector>(streams.back(), &h.scheduler));
    musics.push_back(MakeMusic(20 + 5 * i, 100 + i));
  }
  for (int i = 0; i < 8; ++i) ASSERT_TRUE(h.scheduler.Submit(streams[i]).ok());
  for (int i = 0; i < 8; ++i) {
    h.Feed(*streams[i], musics[i]);
    h.End(*streams[i]);
  }
  for (int i = 0; i < 8; ++i) {
    ASSERT_TRUE(outs[i]->WaitDone()) << i;
    ASSERT_TRUE(outs[i]->status().ok()) << outs[i]->status();
    const DanceCodes offline = h.Offline(musics[i]);
    EXPECT_EQ(outs[i]->codes().up, offline.up) << i;
    EXPECT_EQ(outs[i]->codes().down, offline.down) << i;
    EXPECT_EQ(outs[i]->joints(), *h.model->DecodeJoints(offline)) << i;
  }
  EXPECT_EQ(h.model->max_batch_size(), 4);  // batched, and never beyond max_batch
  EXPECT_EQ(h.scheduler.streams(), 0);
  EXPECT_EQ(h.admission.active(), 0);
}

TEST(SchedulerTest, StreamsTakeTurnsWhenMoreAreReadyThanFitInABatch) {
  SchedulerConfig config;
  config.max_batch = 2;
  FakeDanceModel::Options model_options;
  model_options.step_delay = 300us;
  Harness h(config, {}, model_options);
  constexpr int kStreams = 4;
  constexpr int kFrames = 30;
  std::vector<std::shared_ptr<StreamSession>> streams;
  std::vector<std::unique_ptr<StreamCollector>> outs;
  for (int i = 0; i < kStreams; ++i) {
    streams.push_back(h.NewStream());
    outs.push_back(std::make_unique<StreamCollector>(streams.back(), &h.scheduler));
    ASSERT_TRUE(h.scheduler.Submit(streams[i]).ok());
  }
  for (int i = 0; i < kStreams; ++i) {
    h.Feed(*streams[i], MakeMusic(kFrames, 7 + i));
    h.End(*streams[i]);
  }
  // When the first stream is done, nobody may be more than a couple of steps behind it.
  ASSERT_TRUE(WaitFor([&] {
    for (auto& o : outs) {
      if (o->done()) return true;
    }
    return false;
  }));
  std::vector<size_t> chunks;
  for (auto& o : outs) chunks.push_back(o->chunks());
  const size_t most = *std::max_element(chunks.begin(), chunks.end());
  for (int i = 0; i < kStreams; ++i) EXPECT_GE(chunks[i] + 3, most) << "stream " << i << " starved";
  for (auto& o : outs) {
    ASSERT_TRUE(o->WaitDone());
    EXPECT_TRUE(o->status().ok());
  }
  for (int b : h.model->batch_sizes()) EXPECT_LE(b, 2);
}

// Records the model's stream-steps so far (FakeDanceModel::steps_run) when the first motion
// chunk arrives. With one worker the sink runs on it between steps, so the count is exact.
class FirstChunkProbe : public StreamCollector {
 public:
  FirstChunkProbe(std::shared_ptr<StreamSession> session, Scheduler* scheduler,
                  const FakeDanceModel* model)
      : StreamCollector(std::move(session), scheduler), model_(model) {}
  void OnOutputReady() override {
    StreamCollector::OnOutputReady();
    if (steps_at_first_chunk_ < 0 && chunks() > 0) steps_at_first_chunk_ = model_->steps_run();
  }
  int64_t steps_at_first_chunk() const { return steps_at_first_chunk_.load(); }

 private:
  const FakeDanceModel* const model_;
  std::atomic<int64_t> steps_at_first_chunk_{-1};
};

// A stream that arrives while 7 others are generating: the model work done before its first
// frames, in stream-steps, with first_frame_batch = `first_frame_batch` and no express worker
// (which would step the newcomer while the others' batches go on).
int64_t WorkBeforeANewcomersFirstFrames(int first_frame_batch, DanceCodes* newcomer_codes,
                                        DanceCodes* newcomer_offline) {
  SchedulerConfig config;
  config.max_batch = 8;
  config.first_frame_batch = first_frame_batch;
  config.first_frame_workers = 0;
  FakeDanceModel::Options model_options;
  model_options.step_delay = 300us;
  model_options.decode_context_codes = 6;  // exact mode: first frames after 6 steps
  Harness h(config, {}, model_options);
  std::vector<std::shared_ptr<StreamSession>> steady;
  std::vector<std::unique_ptr<StreamCollector>> outs;
  for (int i = 0; i < 7; ++i) {
    steady.push_back(h.NewStream());
    outs.push_back(std::make_unique<StreamCollector>(steady.back(), &h.scheduler));
    EXPECT_TRUE(h.scheduler.Submit(steady.back()).ok());
    h.Feed(*steady.back(), MakeMusic(900, 40 + i));
    h.End(*steady.back());
  }
  for (auto& o : outs) EXPECT_TRUE(o->WaitForChunks(2));
  auto newcomer = h.NewStream();
  FirstChunkProbe probe(newcomer, &h.scheduler, h.model.get());
  const std::vector<float> music = MakeMusic(40, 99);
  EXPECT_TRUE(h.scheduler.Submit(newcomer).ok());
  const int64_t steps_at_submit = h.model->steps_run();
  h.Feed(*newcomer, music);
  h.End(*newcomer);
  EXPECT_TRUE(probe.WaitDone());
  EXPECT_TRUE(probe.status().ok()) << probe.status();
  for (auto& o : outs) EXPECT_FALSE(o->done()) << "the steady streams ended too early";
  *newcomer_codes = probe.codes();
  *newcomer_offline = h.Offline(music);
  h.scheduler.Stop();
  return probe.steps_at_first_chunk() - steps_at_submit;
}

TEST(SchedulerTest, ANewStreamsFirstFramesDoNotWaitForFullBatches) {
  // The newcomer needs 6 steps. With first-frame priority (the default 1) they run by themselves,
  // after at most the one full batch that was running when it arrived.
  DanceCodes codes, offline;
  const int64_t alone_work = WorkBeforeANewcomersFirstFrames(1, &codes, &offline);
  EXPECT_GT(alone_work, 0);
  EXPECT_LE(alone_work, 6 * 1 + 8);
  EXPECT_EQ(codes.up, offline.up);
  // With first_frame_batch 2 they run in batches of 2 (itself and
  // one of the others), after at most the one full batch that was running when it arrived.
  const int64_t work = WorkBeforeANewcomersFirstFrames(2, &codes, &offline);
  EXPECT_GT(work, 0);
  EXPECT_LE(work, 6 * 2 + 8);
  EXPECT_EQ(codes.up, offline.up);  // its batch mates changed; its codes did not
  EXPECT_EQ(codes.down, offline.down);
  // Without the priority every one of its steps is a full batch of 8.
  const int64_t old_work = WorkBeforeANewcomersFirstFrames(0, &codes, &offline);
  EXPECT_GE(old_work, 6 * 8);
  EXPECT_EQ(codes.up, offline.up);
}

int ThreadNice() { return getpriority(PRIO_PROCESS, static_cast<id_t>(gettid())); }

struct HeldBatchResult {
  bool first_frames_while_held = false;  // the newcomer's first frames came before the release
  int steady_nice = 0;                   // nice of the thread that ran the held steady batch
  int newcomer_nice = 0;                 // nice of the thread that ran the newcomer's first step
};

// Holds the only regular worker inside a batched step of the steady streams (released after
// the newcomer's first frames, or after 1 s) and watches the newcomer.
HeldBatchResult FirstFramesArriveWhileTheRunningBatchIsHeld(int first_frame_workers) {
  std::mutex mutex;
  std::condition_variable released_cv;
  bool released = false, holding = false, newcomer_stepped = false;
  HeldBatchResult result;
  std::atomic<GenerationSession*> newcomer_generation{nullptr};
  FakeDanceModel::Options model_options;
  model_options.before_step = [&](absl::Span<GenerationSession* const> batch) {
    if (std::find(batch.begin(), batch.end(), newcomer_generation.load()) != batch.end()) {
      std::lock_guard<std::mutex> lock(mutex);
      if (!newcomer_stepped) result.newcomer_nice = ThreadNice();
      newcomer_stepped = true;
      return;
    }
    std::unique_lock<std::mutex> lock(mutex);
    if (released || newcomer_generation.load() == nullptr) return;
    holding = true;
    result.steady_nice = ThreadNice();
    released_cv.notify_all();
    released_cv.wait_for(lock, 1s, [&] { return released; });
  };
  SchedulerConfig config;
  config.first_frame_workers = first_frame_workers;
  Harness h(config, {}, model_options);
  std::vector<std::shared_ptr<StreamSession>> steady;
  std::vector<std::unique_ptr<StreamCollector>> outs;
  // The steady streams get their music in two parts, so that they cannot finish (or run out of
  // steps) before the hold is armed: their first frames come from the first part.
  for (int i = 0; i < 3; ++i) {
    steady.push_back(h.NewStream());
    outs.push_back(std::make_unique<StreamCollector>(steady.back(), &h.scheduler));
    EXPECT_TRUE(h.scheduler.Submit(steady.back()).ok());
    h.Feed(*steady.back(), MakeMusic(20, 60 + i));
  }
  for (auto& o : outs) EXPECT_TRUE(o->WaitForChunks(2));
  auto newcomer = h.NewStream();
  FirstChunkProbe probe(newcomer, &h.scheduler, h.model.get());
  const std::vector<float> music = MakeMusic(20, 98);
  newcomer_generation = newcomer->generation();
  for (int i = 0; i < 3; ++i) {
    h.Feed(*steady[i], MakeMusic(20, 70 + i));
    h.End(*steady[i]);
  }
  {
    // The regular worker's next steady step is held from here on.
    std::unique_lock<std::mutex> lock(mutex);
    EXPECT_TRUE(released_cv.wait_for(lock, 10s, [&] { return holding; }));
  }
  EXPECT_TRUE(h.scheduler.Submit(newcomer).ok());
  h.Feed(*newcomer, music);
  h.End(*newcomer);
  result.first_frames_while_held = probe.WaitForChunks(1, 1s) && [&] {
    std::lock_guard<std::mutex> lock(mutex);
    return !released;
  }();
  {
    std::lock_guard<std::mutex> lock(mutex);
    released = true;
  }
  released_cv.notify_all();
  EXPECT_TRUE(probe.WaitDone());
  EXPECT_TRUE(probe.status().ok()) << probe.status();
  EXPECT_EQ(probe.codes().up, h.Offline(music).up);
  h.scheduler.Stop();
  return result;
}

TEST(SchedulerTest, ExpressWorkerStepsANewcomerWhileTheBatchRuns) {
  // The default express worker takes the newcomer at once: its first frames do not wait for the
  // steady streams' step already running. Without it they can only come after that step.
  const HeldBatchResult express = FirstFramesArriveWhileTheRunningBatchIsHeld(1);
  EXPECT_TRUE(express.first_frames_while_held);
  EXPECT_FALSE(FirstFramesArriveWhileTheRunningBatchIsHeld(0).first_frames_while_held);
  // The regular worker runs at the lower priority (worker_nice, default 10), the express one at
  // the process's own.
  const int base = ThreadNice();
  EXPECT_EQ(express.steady_nice, std::min(base + SchedulerConfig{}.worker_nice, 19));
  EXPECT_EQ(express.newcomer_nice, base);
}

TEST(SchedulerTest, SlowReaderPausesOnlyItsOwnStream) {
  Harness h;
  constexpr int kOutbox = 4;
  auto slow = h.NewStream({}, kOutbox);
  auto fast = h.NewStream({}, kOutbox);
  StreamCollector slow_out(slow, &h.scheduler, /*reading=*/false);
  StreamCollector fast_out(fast, &h.scheduler);
  ASSERT_TRUE(h.scheduler.Submit(slow).ok());
  ASSERT_TRUE(h.scheduler.Submit(fast).ok());
  const std::vector<float> slow_music = MakeMusic(60, 11);
  const std::vector<float> fast_music = MakeMusic(60, 12);
  h.Feed(*slow, slow_music);
  h.End(*slow);
  h.Feed(*fast, fast_music);
  h.End(*fast);
  ASSERT_TRUE(fast_out.WaitDone());
  EXPECT_TRUE(fast_out.status().ok());
  std::this_thread::sleep_for(50ms);
  // The slow stream stopped once its outbox was full: header + a few chunks, not 59 steps.
  const int64_t slow_steps = h.model->steps_run() - 59;
  EXPECT_LE(slow_steps, kOutbox + h.model->decode_context_codes() + 1);
  EXPECT_FALSE(slow_out.done());
  EXPECT_EQ(h.scheduler.stats().paused, 1);
  slow_out.SetReading(true);  // the reader catches up: generation resumes and completes
  ASSERT_TRUE(slow_out.WaitDone());
  ASSERT_TRUE(slow_out.status().ok()) << slow_out.status();
  EXPECT_EQ(slow_out.codes().up, h.Offline(slow_music).up);
}

TEST(SchedulerTest, CancellingAStreamHandsItsSlotToTheQueue) {
  Harness h({}, Admission::Limits{/*max_active=*/1, /*max_queued=*/1});
  auto first = h.NewStream();
  auto second = h.NewStream();
  auto third = h.NewStream();
  StreamCollector first_out(first, &h.scheduler);
  StreamCollector second_out(second, &h.scheduler);
  ASSERT_TRUE(h.scheduler.Submit(first).ok());
  ASSERT_TRUE(h.scheduler.Submit(second).ok());
  EXPECT_EQ(h.admission.active(), 1);
  EXPECT_EQ(h.admission.queued(), 1);
  EXPECT_EQ(h.scheduler.Submit(third).code(), absl::StatusCode::kResourceExhausted);

  h.Feed(*first, MakeMusic(5, 1));
  const std::vector<float> music = MakeMusic(9, 2);
  h.Feed(*second, music);  // buffered while queued
  h.End(*second);
  std::this_thread::sleep_for(20ms);
  EXPECT_FALSE(second_out.done());

  first->Fail(absl::CancelledError("client cancelled"));
  h.scheduler.Notify(first->id());
  ASSERT_TRUE(first_out.WaitDone());
  EXPECT_EQ(first_out.status().code(), absl::StatusCode::kCancelled);
  ASSERT_TRUE(second_out.WaitDone());
  ASSERT_TRUE(second_out.status().ok()) << second_out.status();
  EXPECT_EQ(second_out.codes().up, h.Offline(music).up);
  EXPECT_TRUE(WaitFor([&] { return h.admission.active() == 0 && h.admission.queued() == 0; }));
}

TEST(SchedulerTest, CancelledWhileQueuedLeavesTheQueue) {
  Harness h({}, Admission::Limits{1, 2});
  auto first = h.NewStream();
  auto queued = h.NewStream();
  StreamCollector first_out(first, &h.scheduler);
  ASSERT_TRUE(h.scheduler.Submit(first).ok());
  ASSERT_TRUE(h.scheduler.Submit(queued).ok());
  ASSERT_EQ(h.admission.queued(), 1);
  queued->Fail(absl::DeadlineExceededError("deadline"));
  h.scheduler.Notify(queued->id());
  EXPECT_EQ(h.admission.queued(), 0);
  EXPECT_EQ(h.scheduler.streams(), 1);
}

TEST(SchedulerTest, DeadlineIsCheckedBetweenSteps) {
  Harness h;
  const absl::Time deadline = absl::Now() + absl::Milliseconds(300);
  auto stream = h.NewStream({}, 8, deadline);
  StreamCollector out(stream, &h.scheduler);
  ASSERT_TRUE(h.scheduler.Submit(stream).ok());
  const std::vector<float> music = MakeMusic(6, 3);
  h.Feed(*stream, std::vector<float>(music.begin(), music.begin() + 3 * kMusicFeatureDim));
  EXPECT_TRUE(WaitFor([&] { return h.model->steps_run() == 2; }));
  absl::SleepFor(deadline - absl::Now() + absl::Milliseconds(20));
  h.Feed(*stream, std::vector<float>(music.begin() + 3 * kMusicFeatureDim, music.end()));
  ASSERT_TRUE(out.WaitDone());
  EXPECT_EQ(out.status().code(), absl::StatusCode::kDeadlineExceeded);
  EXPECT_EQ(h.model->steps_run(), 2);
  EXPECT_EQ(h.admission.active(), 0);
}

TEST(SchedulerTest, AFailingStreamDoesNotFailItsBatchMates) {
  FakeDanceModel::Options model_options;
  model_options.step_delay = 200us;
  Harness h({}, {}, model_options);
  std::vector<std::shared_ptr<StreamSession>> streams;
  std::vector<std::unique_ptr<StreamCollector>> outs;
  std::vector<std::vector<float>> musics;
  for (int i = 0; i < 3; ++i) {
    streams.push_back(h.NewStream());
    outs.push_back(std::make_unique<StreamCollector>(streams.back(), &h.scheduler));
    musics.push_back(MakeMusic(30, 40 + i));
    ASSERT_TRUE(h.scheduler.Submit(streams[i]).ok());
  }
  musics[1][10 * kMusicFeatureDim + 1] = bailando::testing::kPoisonValue;
  for (int i = 0; i < 3; ++i) {
    h.Feed(*streams[i], musics[i]);
    h.End(*streams[i]);
  }
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(outs[i]->WaitDone());
  EXPECT_EQ(outs[1]->status().code(), absl::StatusCode::kInternal);
  EXPECT_NE(outs[1]->status().message().find("model step failed"), std::string::npos);
  for (int i : {0, 2}) {
    ASSERT_TRUE(outs[i]->status().ok()) << outs[i]->status();
    EXPECT_EQ(outs[i]->codes().up, h.Offline(musics[i]).up);
  }
}

TEST(SchedulerTest, TooLittleMusicIsInvalidArgument) {
  Harness h;
  auto stream = h.NewStream();
  StreamCollector out(stream, &h.scheduler);
  ASSERT_TRUE(h.scheduler.Submit(stream).ok());
  h.Feed(*stream, MakeMusic(1, 5));
  h.End(*stream);
  ASSERT_TRUE(out.WaitDone());
  EXPECT_EQ(out.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(out.status().message().find("at least 2"), std::string::npos) << out.status();
}

TEST(SchedulerTest, DeclaredFrameCountIsEnforced) {
  Harness h;
  StreamOptions options;
  options.declared_music_frames = 10;
  auto short_stream = h.NewStream(options);
  StreamCollector out(short_stream, &h.scheduler);
  ASSERT_TRUE(h.scheduler.Submit(short_stream).ok());
  h.Feed(*short_stream, MakeMusic(5, 5));
  h.End(*short_stream);
  ASSERT_TRUE(out.WaitDone());
  EXPECT_EQ(out.status().code(), absl::StatusCode::kInvalidArgument);

  auto long_stream = h.NewStream(options);
  EXPECT_EQ(long_stream->AppendFeatures(MakeMusic(11, 5)).code(),
            absl::StatusCode::kInvalidArgument);
}

TEST(SchedulerTest, LowLatencyEmitsFramesBeforeExactModeAndKeepsTheCodes) {
  Harness h;
  StreamOptions low;
  low.low_latency = true;
  auto exact_stream = h.NewStream();
  auto low_stream = h.NewStream(low);
  StreamCollector exact_out(exact_stream, &h.scheduler);
  StreamCollector low_out(low_stream, &h.scheduler);
  ASSERT_TRUE(h.scheduler.Submit(exact_stream).ok());
  ASSERT_TRUE(h.scheduler.Submit(low_stream).ok());
  const std::vector<float> music = MakeMusic(20, 9);
  const std::vector<float> head(music.begin(), music.begin() + 3 * kMusicFeatureDim);
  h.Feed(*exact_stream, head);
  h.Feed(*low_stream, head);
  // 3 codes exist; exact mode holds back the decode context (2 codes), low latency does not.
  EXPECT_TRUE(WaitFor([&] {
    return exact_out.joints().size() == 1u * 8 * 72 && low_out.joints().size() == 3u * 8 * 72;
  }));
  std::this_thread::sleep_for(20ms);
  EXPECT_EQ(h.model->steps_run(), 4);
  EXPECT_EQ(exact_out.joints().size(), 1u * 8 * 72);

  const std::vector<float> tail(music.begin() + 3 * kMusicFeatureDim, music.end());
  for (auto* s : {exact_stream.get(), low_stream.get()}) {
    h.Feed(*s, tail);
    h.End(*s);
  }
  ASSERT_TRUE(exact_out.WaitDone());
  ASSERT_TRUE(low_out.WaitDone());
  EXPECT_EQ(exact_out.codes().up, low_out.codes().up);
  const std::vector<float> offline = *h.model->DecodeJoints(h.Offline(music));
  EXPECT_EQ(exact_out.joints(), offline);
  ASSERT_EQ(low_out.joints().size(), offline.size());
  EXPECT_NE(low_out.joints(), offline);  // decoded without right-hand context at chunk edges
}

TEST(SchedulerTest, FirstChunkComesAsSoonAsPossibleThenChunksOfMinCodesPerChunk) {
  Harness h;
  for (bool low_latency : {false, true}) {
    SCOPED_TRACE(low_latency ? "low latency" : "exact");
    StreamOptions options;
    options.low_latency = low_latency;
    auto stream = h.NewStream(options, 64, absl::InfiniteFuture(), /*codes_per_chunk=*/5);
    StreamCollector out(stream, &h.scheduler);
    ASSERT_TRUE(h.scheduler.Submit(stream).ok());
    const std::vector<float> music = MakeMusic(23, 4);
    h.Feed(*stream, music);
    h.End(*stream);
    ASSERT_TRUE(out.WaitDone());
    ASSERT_TRUE(out.status().ok()) << out.status();
    std::vector<int> codes_per_chunk;
    for (const auto& m : out.messages()) {
      if (m.has_motion()) codes_per_chunk.push_back(m.motion().num_frames() / 8);
    }
    // Exact (lookahead 2): code 0 is decodable after 2 steps, then 5 at a time, the rest at the
    // end. Low latency: 2 codes after the first step, then 5 at a time.
    const std::vector<int> expected =
        low_latency ? std::vector<int>{2, 5, 5, 5, 5, 1} : std::vector<int>{1, 5, 5, 5, 5, 2};
    EXPECT_EQ(codes_per_chunk, expected);
    const DanceCodes offline = h.Offline(music);
    EXPECT_EQ(out.codes().up, offline.up);
    if (!low_latency) {
      EXPECT_EQ(out.joints(), *h.model->DecodeJoints(offline));
    }
  }
}

TEST(SchedulerTest, QueueDelayLetsAStreamWaitForAnotherStreamsFrame) {
  SchedulerConfig config;
  config.max_batch = 2;
  config.max_queue_delay = absl::Milliseconds(300);
  config.first_frame_workers = 0;  // both are newcomers: an express worker would not wait
  Harness h(config);
  auto a = h.NewStream();
  auto b = h.NewStream();
  StreamCollector a_out(a, &h.scheduler);
  StreamCollector b_out(b, &h.scheduler);
  ASSERT_TRUE(h.scheduler.Submit(a).ok());
  ASSERT_TRUE(h.scheduler.Submit(b).ok());
  h.Feed(*b, MakeMusic(1, 1));
  // Both have been looked at: idle, b awaiting its next frame.
  ASSERT_TRUE(WaitFor([&] { return h.scheduler.stats().idle == 2; }));
  h.Feed(*a, MakeMusic(2, 2));  // a is ready; b waits for its second frame
  std::this_thread::sleep_for(50ms);
  EXPECT_EQ(h.model->steps_run(), 0);  // a waits for a fuller batch
  h.Feed(*b, MakeMusic(1, 3));
  EXPECT_TRUE(WaitFor([&] { return h.model->steps_run() == 2; }));
  EXPECT_EQ(h.model->batch_sizes(), std::vector<int>{2});
}

TEST(SchedulerTest, WorkersShareTheStreamsEvenly) {
  // Two workers, four streams past their first frames: each batch is at most half of them, so
  // that both workers (both cores) are busy instead of one taking every stream.
  SchedulerConfig config;
  config.model_threads = 2;
  FakeDanceModel::Options model_options;
  model_options.step_delay = 2ms;
  Harness h(config, {}, model_options);
  std::vector<std::shared_ptr<StreamSession>> streams;
  std::vector<std::unique_ptr<StreamCollector>> outs;
  for (int i = 0; i < 4; ++i) {
    streams.push_back(h.NewStream());
    outs.push_back(std::make_unique<StreamCollector>(streams.back(), &h.scheduler));
    ASSERT_TRUE(h.scheduler.Submit(streams.back()).ok());
    h.Feed(*streams.back(), MakeMusic(10, 80 + i));
  }
  for (auto& o : outs) ASSERT_TRUE(o->WaitForChunks(1));
  ASSERT_TRUE(WaitFor([&] { return h.scheduler.stats().idle == 4; }));  // all out of music
  const size_t mark = h.model->batch_sizes().size();
  for (int i = 0; i < 4; ++i) {
    h.Feed(*streams[i], MakeMusic(30, 90 + i));
    h.End(*streams[i]);
  }
  for (auto& o : outs) ASSERT_TRUE(o->WaitDone());
  const std::vector<int> sizes = h.model->batch_sizes();
  ASSERT_GT(sizes.size(), mark);
  int largest = 0;
  for (size_t i = mark; i < sizes.size(); ++i) largest = std::max(largest, sizes[i]);
  EXPECT_EQ(largest, 2) << "batches after the first frames should hold 2 of the 4 streams";
}

TEST(SchedulerTest, QueueDelayDoesNotSlowDownALoneStream) {
  SchedulerConfig config;
  config.max_queue_delay = absl::Seconds(5);
  Harness h(config);
  auto stream = h.NewStream();
  StreamCollector out(stream, &h.scheduler);
  ASSERT_TRUE(h.scheduler.Submit(stream).ok());
  const auto start = std::chrono::steady_clock::now();
  h.Feed(*stream, MakeMusic(10, 1));
  h.End(*stream);
  ASSERT_TRUE(out.WaitDone());
  EXPECT_LT(std::chrono::steady_clock::now() - start, 2s);
}

TEST(SchedulerTest, StopEndsRemainingStreamsWithUnavailable) {
  Harness h;
  auto stream = h.NewStream();
  StreamCollector out(stream, &h.scheduler);
  ASSERT_TRUE(h.scheduler.Submit(stream).ok());
  h.Feed(*stream, MakeMusic(3, 1));
  h.scheduler.Stop();
  ASSERT_TRUE(out.WaitDone());
  EXPECT_EQ(out.status().code(), absl::StatusCode::kUnavailable);
  EXPECT_EQ(h.scheduler.Submit(h.NewStream()).code(), absl::StatusCode::kUnavailable);
}

}  // namespace
}  // namespace bailando::service
