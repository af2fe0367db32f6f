// A live (PCM) StreamSession driven by hand on the facade TEST DOUBLE, as a worker drives it: the
// header at once, each motion chunk's latency counted from the arrival of the chunk that brought
// the sample at its first frame's music time, beats in the next motion chunk, the arrival record
// bounded and emptied as frames go out, the live gauge.
#include <gtest/gtest.h>

#include <chrono>
#include <memory>
#include <vector>

#include "absl/time/clock.h"
#include "service/observability/service_metrics.h"
#include "service/rpc/stream_messages.h"
#include "service/scheduling/session.h"
#include "tests/service/fake_dance_model.h"

namespace bailando::service {
namespace {

using bailando::testing::FakeDanceModel;
using bailando::testing::MakeMusic;
using Clock = StreamSession::Clock;

constexpr int kRate = 8000;  // Hz: a music frame is 1066.7 samples, a dance frame 133.3

// The stream's sample count after music frame k's chunk (one music frame per chunk).
int64_t EndOfChunk(int k) { return (static_cast<int64_t>(k) + 1) * kRate * 2 / 15; }

struct LiveSession {
  explicit LiveSession(bool low_latency, int64_t min_codes_per_chunk = 1) {
    StreamOptions options;
    options.input = v1::INPUT_KIND_PCM;
    options.pcm.sample_rate_hz = kRate;
    options.pcm.channels = 1;
    options.low_latency = low_latency;
    options.session.start_up = model->info().default_start_up;
    options.session.start_down = model->info().default_start_down;
    StreamSession::Config config;
    config.id = 1;
    config.options = options;
    config.model = model;
    config.header = MakeStreamHeader(model->info(), options, 0);
    config.header.set_feature_delay_seconds(0.25);
    config.decode_context_codes = model->decode_context_codes();
    config.min_codes_per_chunk = min_codes_per_chunk;
    config.outbox_capacity = 100000;
    config.max_music_frames = 100000;
    session = std::make_unique<StreamSession>(
        config, *model->NewSession(options.session),
        std::make_unique<bailando::testing::FakeStreamingDecoder>(model, low_latency), &metrics);
  }
  // What a worker does with the music that has arrived: every step, then the end's flush.
  void Run() {
    while (true) {
      const StreamSession::Action action = session->Prepare(absl::Now());
      if (action == StreamSession::Action::kStep) {
        GenerationSession* generation = session->generation();
        ASSERT_TRUE(model->Step(absl::MakeConstSpan(&generation, 1)).ok());
        session->AfterStep(1, 0.001);
      } else if (action == StreamSession::Action::kFinish) {
        session->Finish();
      } else {
        return;
      }
    }
  }
  std::vector<v1::GenerateResponse> Take() {
    std::vector<v1::GenerateResponse> out;
    v1::GenerateResponse message;
    absl::Status status;
    bool resume = false;
    while (session->TakeOutput(&message, &status, &resume) == StreamSession::Output::kMessage) {
      out.push_back(message);
    }
    return out;
  }
  absl::Status Push(int k, Clock::time_point arrived, std::vector<double> beats = {}) {
    const std::vector<float> frame = MakeMusic(1, static_cast<uint32_t>(k));
    StreamSession::LiveInput input;
    input.frames = frame;
    input.beats = std::move(beats);
    input.bpm = 120;
    input.samples_received = EndOfChunk(k);
    input.arrived = arrived;
    input.featurize_seconds = 0.001;
    return session->AppendLiveInput(input);
  }

  std::shared_ptr<FakeDanceModel> model = std::make_shared<FakeDanceModel>();
  ServiceMetrics metrics;
  std::unique_ptr<StreamSession> session;
};

// Chunk k arrived (100 - k) s ago, so a motion chunk's latency says which chunk it was counted
// from: the one holding sample floor(first_frame * rate / 60).
TEST(LiveSessionTest, LatencyCountsFromTheChunkThatBroughtTheFirstFramesSample) {
  for (const bool low_latency : {true, false}) {
    SCOPED_TRACE(low_latency ? "low latency" : "exact");
    LiveSession live(low_latency);
    const std::vector<v1::GenerateResponse> header = live.Take();
    ASSERT_EQ(header.size(), 1u) << "a live stream's header goes out at once";
    EXPECT_TRUE(header[0].header().live());
    EXPECT_EQ(live.metrics.live_streams.load(), 1);
    const Clock::time_point now = Clock::now();
    auto arrival = [&](int k) { return now - std::chrono::seconds(100 - k); };
    constexpr int kChunks = 30;
    std::vector<v1::MotionChunk> motion;
    double expected_sum = 0;
    for (int k = 0; k < kChunks; ++k) {
      ASSERT_TRUE(
          live.Push(k, arrival(k), k == 3 ? std::vector<double>{0.4} : std::vector<double>{}).ok());
      if (k == kChunks - 1) live.session->EndOfInput();
      live.Run();
      for (const v1::GenerateResponse& r : live.Take()) {
        if (!r.has_motion()) continue;
        motion.push_back(r.motion());
        const int64_t sample = r.motion().first_frame() * kRate / 60;
        int holder = 0;
        while (holder < kChunks - 1 && EndOfChunk(holder) <= sample) ++holder;
        expected_sum += 100 - holder;
      }
      // The record spans only what unsent frames can need: a few chunks in low-latency mode,
      // the decoder's lookahead (2 codes for the fake) plus one step's music in exact mode.
      EXPECT_LE(live.session->sample_arrivals_kept(), 5u) << "after chunk " << k;
    }
    ASSERT_GE(motion.size(), 10u);
    const Histogram::Snapshot latency = live.metrics.live_frame_latency_seconds.snapshot();
    EXPECT_EQ(latency.count, motion.size());
    // Each observation is (100 - k) s plus the few milliseconds this test took.
    EXPECT_NEAR(latency.sum, expected_sum, 0.5) << motion.size() << " chunks";
    // The beat committed with chunk 3 is in exactly one motion chunk, the first after it.
    int with_beat = 0;
    for (const v1::MotionChunk& chunk : motion) {
      if (chunk.beat_times_seconds_size() == 0) continue;
      ++with_beat;
      EXPECT_EQ(chunk.beat_times_seconds(0), 0.4);
    }
    EXPECT_EQ(with_beat, 1);
    EXPECT_EQ(live.metrics.live_streams.load(), 0) << "the stream ended";
    EXPECT_EQ(live.metrics.featurize_seconds.snapshot().count, 1u) << "once, with the total";
    EXPECT_EQ(live.metrics.live_feature_delay_seconds.snapshot().sum, 0.25);
  }
}

// A live stream that keeps up with the music sends each code's frames at once, whatever
// min_codes_per_chunk says; one that is behind (more music waiting than it has stepped) gathers up
// to min_codes_per_chunk codes per decoder run, as other inputs always do, and so catches up.
TEST(LiveSessionTest, CodesAreGatheredOnlyWhileTheStreamIsBehind) {
  constexpr int64_t kGather = 6;
  LiveSession live(/*low_latency=*/true, kGather);
  live.Take();
  const Clock::time_point now = Clock::now();
  // Caught up: one music frame arrives, the worker steps it, the next arrives.
  std::vector<int32_t> sizes;
  for (int k = 0; k < 8; ++k) {
    ASSERT_TRUE(live.Push(k, now).ok());
    live.Run();
    for (const v1::GenerateResponse& r : live.Take()) {
      if (r.has_motion()) sizes.push_back(r.motion().num_frames());
    }
  }
  ASSERT_FALSE(sizes.empty());
  for (size_t i = 1; i < sizes.size(); ++i) EXPECT_EQ(sizes[i], 8) << "chunk " << i;
  // Behind: 20 music frames arrive before the worker runs; it steps them one by one with music
  // waiting, so the codes go out in runs of kGather (the last run once it has caught up).
  for (int k = 8; k < 28; ++k) ASSERT_TRUE(live.Push(k, now).ok());
  live.Run();
  std::vector<int32_t> behind;
  for (const v1::GenerateResponse& r : live.Take()) {
    if (r.has_motion()) behind.push_back(r.motion().num_frames());
  }
  ASSERT_GE(behind.size(), 3u);
  for (size_t i = 0; i + 1 < behind.size(); ++i) EXPECT_EQ(behind[i], 8 * kGather) << i;
  EXPECT_LE(behind.back(), 8 * kGather);
  int64_t frames = 0;
  for (int32_t n : behind) frames += n;
  EXPECT_EQ(frames, 8 * 20) << "every code of the backlog, once caught up";
  live.session->Fail(absl::CancelledError("the test is done"));
}

// A reader that takes nothing pauses nothing here (the outbox is large), but a stream whose
// frames cannot be generated yet (no music frames, only samples) keeps its arrivals: the record
// stops growing at 4096 entries.
TEST(LiveSessionTest, TheArrivalRecordIsBounded) {
  LiveSession live(/*low_latency=*/true);
  const Clock::time_point now = Clock::now();
  for (int i = 0; i < 5000; ++i) {
    StreamSession::LiveInput input;
    input.samples_received = 10 * (i + 1);
    input.arrived = now;
    ASSERT_TRUE(live.session->AppendLiveInput(input).ok());
  }
  EXPECT_EQ(live.session->sample_arrivals_kept(), 4096u);
  // A chunk that brings no new samples (the half-close's frames) adds no entry.
  StreamSession::LiveInput same;
  same.samples_received = 50000;
  same.arrived = now;
  ASSERT_TRUE(live.session->AppendLiveInput(same).ok());
  EXPECT_EQ(live.session->sample_arrivals_kept(), 4096u);
  live.session->Fail(absl::CancelledError("the test is done"));
  EXPECT_EQ(live.session->sample_arrivals_kept(), 0u);
  EXPECT_EQ(live.metrics.live_streams.load(), 0);
}

}  // namespace
}  // namespace bailando::service
