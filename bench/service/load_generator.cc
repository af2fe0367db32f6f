// bailando-loadgen: the service's load generator. Runs 1, 2, 4, 8 (--concurrency) simultaneous
// Generate streams over real gRPC against an in-process bailando server (--model_dir) or a
// running one (--server + --metrics), and reports aggregate dance-seconds per wall-second, client
// time to first frame (p50/p95), model step latency and batch size from the server's metrics, and
// the gain of batching over running the same streams one after another (same run, same model).
// --join measures instead the time to first frame of a stream that starts while the others are
// already generating (what a newcomer sees on a busy server). --capacity prints the real-time
// capacity: the most concurrent streams that each get >= 1 dance-second per wall-second.
// --live sends raw PCM (INPUT_KIND_PCM) at real-time pace instead and reports, for every dance
// frame, latency = its arrival minus the sending of the sample at its music time (p50/p95/p99 per
// concurrency level); with --capacity, the most live streams that each keep p95 <= 0.5 s.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <functional>
#include <iostream>
#include <map>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <sys/resource.h>

#include "absl/flags/flag.h"
#include "absl/flags/parse.h"
#include "absl/flags/usage.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"
#include "client/dance_client.h"
#include "client/live_latency.h"
#include "core/audio/music_features.h"
#include "core/common/constants.h"
#include "core/corpus/music_synth.h"
#include "core/corpus/song_plan.h"
#include "service/config/scheduler_flags.h"
#include "service/facade_backend.h"
#include "service/observability/metrics.h"
#include "service/server.h"

// After the project's headers: httplib's <resolv.h> defines the macro _res, a parameter name in
// Eigen's headers (which the client's rest skeleton includes).
#include <httplib.h>  // NOLINT(build/include_order)

ABSL_FLAG(std::string, model_dir, "", "Model directory to serve in-process (or use --server)");
ABSL_FLAG(std::string, server, "",
          "host:port of a running bailando-server instead of an in-process one");
ABSL_FLAG(std::string, metrics, "",
          "host:port of that server's metrics endpoint (for step latency)");
ABSL_FLAG(std::string, concurrency, "",
          "Concurrent stream counts to measure (empty: 1,2,4,8; with --live 1,4,8,16)");
ABSL_FLAG(int, music_frames, 120, "Music frames per stream (7.5 fps; 120 = 16 s of dance)");
ABSL_FLAG(int, repeats, 1, "Rounds per concurrency level (more samples for the percentiles)");
ABSL_FLAG(bool, low_latency, false, "Request LATENCY_MODE_LOW");
ABSL_FLAG(int, shift, 0, "Request this window shift (0 = the reference's sliding window)");
ABSL_FLAG(bool, skip_serial, false, "Do not run the serial baseline");
// The in-process server's scheduler takes bailando-server's own flags (--max_batch,
// --max_queue_delay, --model_threads, --first_frame_batch, --first_frame_workers, --worker_nice:
// service/config/scheduler_flags.h).
ABSL_FLAG(int, intra_op_threads, 0, "In-process server: intra_op_threads");
ABSL_FLAG(std::string, precision, "",
          "In-process server: precision, fp32 | bf16 | int8 (empty = the model config's, else "
          "fp32)");
ABSL_FLAG(int, min_codes_per_chunk, 16, "In-process server: min_codes_per_chunk");
ABSL_FLAG(bool, join, false,
          "Per level N: N-1 streams generate back to back while --join_probes streams start one "
          "after another among them; reports the probes' time to first frame and the aggregate "
          "rate meanwhile");
ABSL_FLAG(int, join_probes, 4, "--join: probe streams per level");
ABSL_FLAG(bool, capacity, false,
          "Search the most concurrent streams that each get >= 1 dance-s per wall-s (doubling, "
          "then bisection) and print it");
ABSL_FLAG(double, capacity_seconds, 20, "--capacity: wall seconds per probe");
ABSL_FLAG(int, capacity_max, 32, "--capacity: largest concurrency tried");
ABSL_FLAG(bool, live, false,
          "Live streams: raw PCM (s16le stereo 48 kHz, or --audio's samples) sent at --live_pace; "
          "reports every dance frame's latency (arrival - sending of its music sample) per level "
          "(--concurrency, default 1,4,8,16 here); with --capacity the most streams that each keep "
          "p95 <= --live_p95_target");
ABSL_FLAG(
    std::string, audio, "",
    "--live: an audio file to stream (decoded here, sent as mono f32le at its rate); default: "
    "a clip of the project's synthesiser");
ABSL_FLAG(double, live_seconds, 20,
          "--live: seconds of music per stream (the synthesised clip's "
          "length, or the file cut to this)");
ABSL_FLAG(double, live_pace, 1.0,
          "--live: pace in multiples of real time (1 = as the music plays)");
ABSL_FLAG(double, live_p95_target, 0.5, "--live --capacity: a stream passes with p95 <= this (s)");

namespace {

using bailando::kBeatColumn;
using bailando::kDanceFps;
using bailando::kFramesPerCode;
using bailando::kMusicFeatureDim;
using bailando::client::DanceClient;
using bailando::client::MusicInput;
using bailando::client::Percentile;
using Clock = std::chrono::steady_clock;

double Seconds(Clock::duration d) { return std::chrono::duration<double>(d).count(); }

// CPU time (user + system) of this process, all threads: the in-process server's work. Unlike
// wall time it barely depends on what else the machine runs.
double ProcessCpuSeconds() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return static_cast<double>(usage.ru_utime.tv_sec + usage.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(usage.ru_utime.tv_usec + usage.ru_stime.tv_usec);
}

// Deterministic synthetic features (n, kMusicFeatureDim): a beat every 4th frame, smooth-ish
// values.
std::vector<float> SyntheticMusic(int frames, uint32_t seed) {
  std::vector<float> music(static_cast<size_t>(frames) * kMusicFeatureDim);
  uint32_t state = seed * 2654435761u + 1;
  for (int t = 0; t < frames; ++t) {
    for (int c = 0; c < kMusicFeatureDim; ++c) {
      state = state * 1664525u + 1013904223u;
      music[t * kMusicFeatureDim + c] =
          static_cast<float>(state >> 8) / static_cast<float>(1 << 24) - 0.5f;
    }
    music[t * kMusicFeatureDim + kBeatColumn] = t % 4 == 0 ? 1.0f : 0.0f;
  }
  return music;
}

struct StreamResult {
  bool ok = false;
  std::string error;
  double start = 0, first_frame = -1, end = 0;  // seconds since the round began
  int64_t frames = 0;
};

// `on_chunk` (optional) sees each motion chunk's frame count; returning false cancels the stream
// (which then counts as ok).
StreamResult RunStream(DanceClient& client, const std::vector<float>& music, bool low_latency,
                       Clock::time_point t0,
                       const std::function<bool(int64_t frames)>& on_chunk = nullptr) {
  StreamResult r;
  r.start = Seconds(Clock::now() - t0);
  bailando::v1::GenerateOptions options;
  if (low_latency) options.set_latency_mode(bailando::v1::LATENCY_MODE_LOW);
  options.set_shift(absl::GetFlag(FLAGS_shift));
  auto stream = client.StartGenerate(options, MusicInput::Features(music));
  bailando::v1::GenerateResponse response;
  bool cancelled = false;
  while (stream->Read(&response)) {
    if (!response.has_motion()) continue;
    if (r.first_frame < 0) r.first_frame = Seconds(Clock::now() - t0) - r.start;
    r.frames += response.motion().num_frames();
    if (on_chunk && !on_chunk(response.motion().num_frames())) {
      cancelled = true;
      stream->Cancel();
      break;
    }
  }
  absl::Status status = stream->Finish();
  r.end = Seconds(Clock::now() - t0);
  r.ok = status.ok() || cancelled;
  if (!r.ok) r.error = status.ToString();
  return r;
}

// The server's histograms, from its /metrics text.
struct ServerHistograms {
  std::map<std::string, bailando::service::Histogram::Snapshot> by_name;
};

ServerHistograms Scrape(const std::string& host, int port) {
  ServerHistograms out;
  httplib::Client http(host, port);
  auto response = http.Get("/metrics");
  if (!response || response->status != 200) return out;
  for (absl::string_view line : absl::StrSplit(response->body, '\n')) {
    if (line.empty() || line[0] == '#') continue;
    const size_t space = line.rfind(' ');
    if (space == absl::string_view::npos) continue;
    double value = 0;
    if (!absl::SimpleAtod(line.substr(space + 1), &value)) continue;
    const absl::string_view key = line.substr(0, space);
    if (const size_t b = key.find("_bucket{le=\""); b != absl::string_view::npos) {
      auto& s = out.by_name[std::string(key.substr(0, b))];
      const absl::string_view le = key.substr(b + 12, key.size() - b - 14);
      if (le != "+Inf") {
        double bound = 0;
        if (absl::SimpleAtod(le, &bound)) s.upper_bounds.push_back(bound);
      }
      s.cumulative_counts.push_back(static_cast<uint64_t>(value));
    } else if (absl::EndsWith(key, "_sum")) {
      out.by_name[std::string(key.substr(0, key.size() - 4))].sum = value;
    } else if (absl::EndsWith(key, "_count")) {
      out.by_name[std::string(key.substr(0, key.size() - 6))].count = static_cast<uint64_t>(value);
    }
  }
  return out;
}

bailando::service::Histogram::Snapshot Delta(const bailando::service::Histogram::Snapshot& after,
                                             const bailando::service::Histogram::Snapshot& before) {
  bailando::service::Histogram::Snapshot d = after;
  for (size_t i = 0; i < d.cumulative_counts.size() && i < before.cumulative_counts.size(); ++i) {
    d.cumulative_counts[i] -= before.cumulative_counts[i];
  }
  d.sum -= before.sum;
  d.count -= before.count;
  return d;
}

// Where the server's /metrics are (port 0: nowhere, every scrape is empty).
struct MetricsEndpoint {
  std::string host = "127.0.0.1";
  int port = 0;
  ServerHistograms Scrape() const { return port > 0 ? ::Scrape(host, port) : ServerHistograms{}; }
};

// What the server's histograms say of the steps between two scrapes (empty snapshots when the
// metrics are not there).
struct StepWindow {
  bailando::service::Histogram::Snapshot steps{}, batches{}, decodes{};
  static StepWindow Between(const ServerHistograms& before, const ServerHistograms& after) {
    StepWindow w;
    for (const char* name :
         {"bailando_step_seconds", "bailando_batch_size", "bailando_decode_seconds"}) {
      if (!after.by_name.count(name) || !before.by_name.count(name)) return w;
    }
    w.steps = Delta(after.by_name.at("bailando_step_seconds"),
                    before.by_name.at("bailando_step_seconds"));
    w.batches =
        Delta(after.by_name.at("bailando_batch_size"), before.by_name.at("bailando_batch_size"));
    w.decodes = Delta(after.by_name.at("bailando_decode_seconds"),
                      before.by_name.at("bailando_decode_seconds"));
    return w;
  }
  void Add(const StepWindow& other) {  // a later round of the same level
    if (steps.count == 0 && steps.cumulative_counts.empty()) {
      *this = other;
      return;
    }
    for (size_t i = 0;
         i < steps.cumulative_counts.size() && i < other.steps.cumulative_counts.size(); ++i) {
      steps.cumulative_counts[i] += other.steps.cumulative_counts[i];
    }
    steps.sum += other.steps.sum;
    steps.count += other.steps.count;
    batches.sum += other.batches.sum;
    batches.count += other.batches.count;
    decodes.sum += other.decodes.sum;
    decodes.count += other.decodes.count;
  }
  double step_ms(double q) const { return steps.count > 0 ? 1000 * steps.Quantile(q) : 0; }
  double mean_batch() const {
    return batches.count > 0 ? batches.sum / static_cast<double>(batches.count) : 0;
  }
  double mean_decode_ms() const {
    return decodes.count > 0 ? 1000 * decodes.sum / static_cast<double>(decodes.count) : 0;
  }
};

struct RoundStats {
  double wall = 0;
  double cpu = 0;  // process CPU seconds
  double dance_seconds = 0;
  std::vector<double> ttff;
  int failures = 0;
};

// `concurrent` streams at once (true) or one after another (false).
RoundStats RunRound(DanceClient& client, int streams, int frames, bool concurrent, bool low_latency,
                    uint32_t seed) {
  std::vector<std::vector<float>> musics;
  for (int i = 0; i < streams; ++i)
    musics.push_back(SyntheticMusic(frames, seed + static_cast<uint32_t>(i)));
  std::vector<StreamResult> results(static_cast<size_t>(streams));
  const double cpu0 = ProcessCpuSeconds();
  const Clock::time_point t0 = Clock::now();
  if (concurrent) {
    std::vector<std::thread> threads;
    for (int i = 0; i < streams; ++i) {
      threads.emplace_back([&, i] { results[i] = RunStream(client, musics[i], low_latency, t0); });
    }
    for (auto& t : threads) t.join();
  } else {
    for (int i = 0; i < streams; ++i) results[i] = RunStream(client, musics[i], low_latency, t0);
  }
  RoundStats stats;
  stats.wall = Seconds(Clock::now() - t0);
  stats.cpu = ProcessCpuSeconds() - cpu0;
  for (const auto& r : results) {
    if (!r.ok) {
      ++stats.failures;
      std::cerr << "stream failed: " << r.error << "\n";
      continue;
    }
    stats.dance_seconds += static_cast<double>(r.frames) / kDanceFps;
    stats.ttff.push_back(r.first_frame);
  }
  return stats;
}

// --join, one level: `level - 1` background streams run back to back; once each has sent frames,
// `probes` streams start one after another among them.
struct JoinStats {
  std::vector<double> ttff;  // the probes'
  double rate = 0;           // all streams' dance-s per wall-s while the probes ran
  int failures = 0;
};

JoinStats RunJoin(DanceClient& client, int level, int frames, int probes, bool low_latency,
                  uint32_t seed) {
  std::atomic<bool> stop{false};
  std::atomic<int64_t> frames_received{0};
  std::atomic<int> warm{0};
  std::atomic<int> failures{0};
  const Clock::time_point t0 = Clock::now();
  std::vector<std::thread> background;
  for (int i = 0; i < level - 1; ++i) {
    background.emplace_back([&, i] {
      bool first = true;
      for (uint32_t k = 0; !stop.load(); ++k) {
        const std::vector<float> music =
            SyntheticMusic(frames, seed + 7919u * static_cast<uint32_t>(i + 1) + k);
        StreamResult r = RunStream(client, music, low_latency, t0, [&](int64_t n) {
          frames_received += n;
          if (first) {
            first = false;
            ++warm;
          }
          return !stop.load();
        });
        if (!r.ok) {
          ++failures;
          std::cerr << "stream failed: " << r.error << "\n";
          if (first) ++warm;
          first = false;
        }
      }
    });
  }
  while (warm.load() < level - 1) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  JoinStats stats;
  const Clock::time_point start = Clock::now();
  const int64_t frames_at_start = frames_received.load();
  for (int p = 0; p < probes; ++p) {
    StreamResult r = RunStream(client, SyntheticMusic(frames, seed + static_cast<uint32_t>(p)),
                               low_latency, t0, [&](int64_t n) {
                                 frames_received += n;
                                 return true;
                               });
    if (!r.ok) {
      ++failures;
      std::cerr << "stream failed: " << r.error << "\n";
      continue;
    }
    stats.ttff.push_back(r.first_frame);
  }
  const double wall = Seconds(Clock::now() - start);
  stats.rate = static_cast<double>(frames_received.load() - frames_at_start) / kDanceFps / wall;
  stop = true;
  for (auto& t : background) t.join();
  stats.failures = failures.load();
  return stats;
}

// --capacity, one probe: `n` streams start together and are read for `seconds`. A stream's rate is
// the dance it delivered after its first chunk, per wall second between its first and last chunk
// (chunk to chunk, so the chunking does not bias it).
struct CapacityProbe {
  double min_rate = 0, mean_rate = 0, aggregate = 0;
  double cpu_per_dance_second = 0;  // this process's CPU (load-independent, unlike the rates)
  int failures = 0;
  bool pass() const { return failures == 0 && min_rate >= 1.0; }
};

CapacityProbe RunCapacityProbe(DanceClient& client, int n, double seconds, bool low_latency,
                               uint32_t seed) {
  // Enough music that no stream runs out within the probe even at 4x real time.
  const int frames = std::min(4500, static_cast<int>(seconds * 7.5 * 4) + 60);
  std::vector<double> rates(static_cast<size_t>(n), 0);
  std::vector<int64_t> delivered(static_cast<size_t>(n), 0);
  std::atomic<int> failures{0};
  const double cpu0 = ProcessCpuSeconds();
  const Clock::time_point t0 = Clock::now();
  const Clock::time_point until =
      t0 + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
  std::vector<std::thread> threads;
  for (int i = 0; i < n; ++i) {
    threads.emplace_back([&, i] {
      int64_t total = 0, first_chunk_frames = 0;
      Clock::time_point first_at{}, last_at{};
      int chunks = 0;
      StreamResult r = RunStream(client, SyntheticMusic(frames, seed + static_cast<uint32_t>(i)),
                                 low_latency, t0, [&](int64_t f) {
                                   const Clock::time_point now = Clock::now();
                                   if (now > until) return false;
                                   total += f;
                                   if (chunks++ == 0) {
                                     first_chunk_frames = f;
                                     first_at = now;
                                   }
                                   last_at = now;
                                   return true;
                                 });
      if (!r.ok) {
        ++failures;
        std::cerr << "stream failed: " << r.error << "\n";
        return;
      }
      delivered[i] = total;
      if (chunks >= 2) {
        rates[i] = static_cast<double>(total - first_chunk_frames) / kDanceFps /
                   Seconds(last_at - first_at);
      }
    });
  }
  for (auto& t : threads) t.join();
  CapacityProbe probe;
  probe.failures = failures.load();
  probe.min_rate = *std::min_element(rates.begin(), rates.end());
  double sum = 0;
  int64_t frames_total = 0;
  for (int i = 0; i < n; ++i) {
    sum += rates[i];
    frames_total += delivered[i];
  }
  probe.mean_rate = sum / n;
  probe.aggregate = static_cast<double>(frames_total) / kDanceFps / seconds;
  if (frames_total > 0) {
    probe.cpu_per_dance_second =
        (ProcessCpuSeconds() - cpu0) / (static_cast<double>(frames_total) / kDanceFps);
  }
  return probe;
}

// The largest stream count that passes `probe`: doubling from 1 until a failure (or past max_n),
// then bisection between the last pass and the first failure. smallest_fail < 0: none failed.
struct CapacitySearch {
  int largest_pass = 0;
  int smallest_fail = -1;
};
CapacitySearch SearchCapacity(int max_n, const std::function<bool(int)>& probe) {
  CapacitySearch r;
  for (int n = 1; n <= max_n; n *= 2) {
    if (probe(n)) {
      r.largest_pass = n;
    } else {
      r.smallest_fail = n;
      break;
    }
  }
  while (r.smallest_fail > 0 && r.smallest_fail - r.largest_pass > 1) {
    const int mid = (r.largest_pass + r.smallest_fail) / 2;
    (probe(mid) ? r.largest_pass : r.smallest_fail) = mid;
  }
  return r;
}

// Doubling from 1 until a probe fails, then bisection between the last pass and the first fail.
int RunCapacitySearch(DanceClient& client, bool low_latency) {
  const double seconds = absl::GetFlag(FLAGS_capacity_seconds);
  const int max_n = absl::GetFlag(FLAGS_capacity_max);
  std::cout << absl::StrFormat(
      "real-time capacity search: each probe runs N streams for %.0f s; a stream passes with >= 1 "
      "dance-s per wall-s\n(after its first chunk, chunk to chunk)\n\n",
      seconds);
  std::cout << absl::StrFormat("%-7s | %-22s | %-24s | %-13s | %s\n", "streams",
                               "per-stream min / mean", "aggregate dance-s/wall-s", "CPU-s/dance-s",
                               "result");
  std::map<int, bool> tried;
  const auto probe = [&](int n) {
    const CapacityProbe p =
        RunCapacityProbe(client, n, seconds, low_latency, 5000u + 31u * static_cast<uint32_t>(n));
    std::cout << absl::StrFormat("%-7d | %8.2f / %-11.2f | %-24.2f | %-13.3f | %s%s\n", n,
                                 p.min_rate, p.mean_rate, p.aggregate, p.cpu_per_dance_second,
                                 p.pass() ? "pass" : "FAIL",
                                 p.failures > 0 ? absl::StrCat(" (", p.failures, " failed)") : "");
    std::cout.flush();
    tried[n] = p.pass();
    return p.pass();
  };
  const CapacitySearch found = SearchCapacity(max_n, probe);
  const int lo = found.largest_pass, hi = found.smallest_fail;
  std::cout << absl::StrFormat("\nreal-time capacity: %d stream%s%s (shift %d, %s mode)\n", lo,
                               lo == 1 ? "" : "s", hi < 0 ? " or more (--capacity_max)" : "",
                               absl::GetFlag(FLAGS_shift), low_latency ? "low-latency" : "exact");
  return lo;
}

// ---- --live ----------------------------------------------------------------------------------

// The music every live stream sends: raw PCM bytes and their format.
struct LiveMusic {
  bailando::v1::PcmFormat format;
  std::string bytes;
  double seconds = 0;
};

void AppendS16Le(float v, std::string* out) {
  const float clamped = std::max(-1.0f, std::min(1.0f, v));
  const auto s = static_cast<int16_t>(std::lround(clamped * 32767.0f));
  out->push_back(static_cast<char>(s & 0xff));
  out->push_back(static_cast<char>((s >> 8) & 0xff));
}

void AppendF32Le(float v, std::string* out) {
  uint32_t bits = 0;
  std::memcpy(&bits, &v, 4);
  for (int b = 0; b < 4; ++b) out->push_back(static_cast<char>((bits >> (8 * b)) & 0xff));
}

// --audio's samples (mono f32le at the file's rate), or a clip of the corpus synthesiser rendered
// at 48 kHz stereo and sent as s16le (what `arecord -f S16_LE -r 48000 -c 2` gives); at most
// `seconds` long.
absl::StatusOr<LiveMusic> LoadLiveMusic(const std::string& audio_path, double seconds) {
  LiveMusic music;
  if (!audio_path.empty()) {
    bailando::AudioLimits limits;
    limits.max_duration_seconds = 3600;
    limits.max_decoded_samples = int64_t{3600} * 192000 * 2;
    absl::StatusOr<bailando::DecodedAudio> decoded = bailando::DecodeAudioFile(audio_path, limits);
    if (!decoded.ok()) return decoded.status();
    const int rate = static_cast<int>(std::lround(decoded->sample_rate));
    const size_t n = std::min(decoded->samples.size(), static_cast<size_t>(seconds * rate));
    music.format.set_sample_rate_hz(rate);
    music.format.set_channels(1);
    music.format.set_encoding(bailando::v1::PCM_ENCODING_F32LE);
    music.bytes.reserve(4 * n);
    for (size_t i = 0; i < n; ++i) AppendF32Le(decoded->samples[i], &music.bytes);
    music.seconds = static_cast<double>(n) / rate;
    return music;
  }
  bailando::corpus::PlanOptions options;
  options.min_seconds = options.max_seconds = seconds;
  absl::StatusOr<bailando::corpus::SongPlan> plan = bailando::corpus::PlanSong(2022, options);
  if (!plan.ok()) return plan.status();
  constexpr int kRate = 48000;
  absl::StatusOr<bailando::corpus::RenderedMusic> rendered =
      bailando::corpus::RenderMusic(*plan, kRate);
  if (!rendered.ok()) return rendered.status();
  music.format.set_sample_rate_hz(kRate);
  music.format.set_channels(2);
  music.format.set_encoding(bailando::v1::PCM_ENCODING_S16LE);
  music.bytes.reserve(2 * rendered->interleaved.size());
  for (float v : rendered->interleaved) AppendS16Le(v, &music.bytes);
  music.seconds = static_cast<double>(rendered->frames()) / kRate;
  return music;
}

struct LiveStreamResult {
  bool ok = false;
  std::string error;
  std::vector<double> latencies;  // seconds, one per dance frame
  int64_t ahead = 0;              // frames that arrived before their music was sent
  double feature_delay = 0;       // the header's
};

LiveStreamResult RunLiveStream(DanceClient& client, const LiveMusic& music, bool low_latency,
                               double pace) {
  LiveStreamResult r;
  bailando::v1::GenerateOptions options;
  if (low_latency) options.set_latency_mode(bailando::v1::LATENCY_MODE_LOW);
  options.set_shift(absl::GetFlag(FLAGS_shift));
  bailando::client::SendOptions send;
  send.pcm_pace = pace;
  bailando::client::CallOptions call;
  // Bounded: the music at the pace, plus a minute for the queue and the flush.
  call.deadline = absl::Seconds((pace > 0 ? music.seconds / pace : music.seconds) + 60);
  auto stream =
      client.StartGenerate(options, MusicInput::PcmBytes(music.bytes, music.format), send, call);
  bailando::v1::GenerateResponse response;
  while (stream->Read(&response)) {
    if (response.has_header()) r.feature_delay = response.header().feature_delay_seconds();
  }
  const absl::Status status = stream->Finish();
  r.ok = status.ok();
  if (!r.ok) r.error = status.ToString();
  r.latencies = stream->frame_latency_seconds();
  if (stream->pcm_send_log() != nullptr) r.ahead = stream->pcm_send_log()->frames_ahead_of_music();
  return r;
}

// One level: `n` live streams start together.
struct LiveLevel {
  std::vector<double> latencies;  // every frame of every stream
  std::vector<double> stream_p95;
  int failures = 0;
  int64_t ahead = 0;
  double feature_delay = 0;
  double wall = 0;
  double worst_p95() const {
    return stream_p95.empty() ? 0 : *std::max_element(stream_p95.begin(), stream_p95.end());
  }
};

LiveLevel RunLiveLevel(DanceClient& client, const LiveMusic& music, int n, bool low_latency,
                       double pace) {
  std::vector<LiveStreamResult> results(static_cast<size_t>(n));
  const Clock::time_point t0 = Clock::now();
  std::vector<std::thread> threads;
  for (int i = 0; i < n; ++i) {
    threads.emplace_back([&, i] { results[i] = RunLiveStream(client, music, low_latency, pace); });
  }
  for (auto& t : threads) t.join();
  LiveLevel level;
  level.wall = Seconds(Clock::now() - t0);
  for (const LiveStreamResult& r : results) {
    level.ahead += r.ahead;
    if (!r.ok) {
      ++level.failures;
      std::cerr << "live stream failed: " << r.error << "\n";
      continue;
    }
    level.feature_delay = r.feature_delay;
    level.stream_p95.push_back(Percentile(r.latencies, 0.95));
    level.latencies.insert(level.latencies.end(), r.latencies.begin(), r.latencies.end());
  }
  return level;
}

void PrintLiveHeader() {
  std::cout << absl::StrFormat("%-7s | %-8s | %-27s | %-17s | %-7s | %s\n", "streams", "frames",
                               "latency p50 / p95 / p99 s", "worst stream p95", "max s", "result");
}

bool PrintLiveLevel(int n, const LiveLevel& level, double target, bool judge) {
  const bailando::client::LatencyPercentiles p =
      bailando::client::SummarizeLatencies(level.latencies);
  const bool pass = level.failures == 0 && level.ahead == 0 && level.worst_p95() <= target;
  std::string result = judge ? (pass ? "pass" : "FAIL") : "";
  if (level.failures > 0) absl::StrAppend(&result, " (", level.failures, " failed)");
  if (level.ahead > 0) absl::StrAppend(&result, " (", level.ahead, " frames ahead of the music!)");
  std::cout << absl::StrFormat("%-7d | %-8lld | %7.3f / %7.3f / %7.3f | %-17.3f | %-7.3f | %s\n", n,
                               static_cast<long long>(p.count), p.p50, p.p95, p.p99,
                               level.worst_p95(), p.max, result);
  std::cout.flush();
  return pass;
}

int RunLive(DanceClient& client, const std::vector<int>& levels, bool low_latency) {
  const double pace = absl::GetFlag(FLAGS_live_pace);
  const double target = absl::GetFlag(FLAGS_live_p95_target);
  const bool capacity = absl::GetFlag(FLAGS_capacity);
  const double seconds =
      capacity ? absl::GetFlag(FLAGS_capacity_seconds) : absl::GetFlag(FLAGS_live_seconds);
  if (!(seconds >= 1 && seconds <= 600) || !(pace >= 0)) {
    std::cerr << "--live: the music must last 1-600 s (--live_seconds / --capacity_seconds) and "
                 "--live_pace must be >= 0\n";
    return 2;
  }
  absl::StatusOr<LiveMusic> music = LoadLiveMusic(absl::GetFlag(FLAGS_audio), seconds);
  if (!music.ok()) {
    std::cerr << "--live music: " << music.status() << "\n";
    return 2;
  }
  std::cout << absl::StrFormat(
      "live: %.1f s of %s PCM (%d Hz, %d channel%s) per stream at %.2fx real time, %s mode, "
      "shift %d\nlatency of a frame = its arrival - the sending of the sample at its music time "
      "(frame f: f / 60 s)\n\n",
      music->seconds, absl::GetFlag(FLAGS_audio).empty() ? "synthesised" : "file",
      music->format.sample_rate_hz(), music->format.channels(),
      music->format.channels() == 1 ? "" : "s", pace, low_latency ? "low-latency" : "exact",
      absl::GetFlag(FLAGS_shift));
  // Warm-up: the live front end's and the model's first-touch costs, as fast as possible.
  {
    LiveMusic warm = *music;
    const int64_t bytes_per_second =
        static_cast<int64_t>(warm.format.sample_rate_hz()) * warm.format.channels() *
        (warm.format.encoding() == bailando::v1::PCM_ENCODING_S16LE ? 2 : 4);
    warm.bytes.resize(std::min<size_t>(warm.bytes.size(), 3 * bytes_per_second));
    warm.seconds = std::min(warm.seconds, 3.0);
    RunLiveStream(client, warm, low_latency, 0);
  }
  double feature_delay = 0;
  if (!capacity) {
    PrintLiveHeader();
    bool failed = false;
    for (int n : levels) {
      const LiveLevel level = RunLiveLevel(client, *music, n, low_latency, pace);
      PrintLiveLevel(n, level, target, /*judge=*/false);
      failed = failed || level.failures > 0 || level.ahead > 0;
      if (level.feature_delay > 0) feature_delay = level.feature_delay;
    }
    std::cout << absl::StrFormat(
        "\nfront-end delay (header feature_delay_seconds): %.3f s. \"worst stream p95\": the "
        "largest "
        "of the streams' own p95.\n",
        feature_delay);
    return failed ? 1 : 0;
  }
  std::cout << absl::StrFormat(
      "live capacity search: each probe runs N live streams of %.0f s; it passes when every "
      "stream's p95 <= %.2f s\n\n",
      seconds, target);
  PrintLiveHeader();
  const int max_n = absl::GetFlag(FLAGS_capacity_max);
  const auto probe = [&](int n) {
    const LiveLevel level = RunLiveLevel(client, *music, n, low_latency, pace);
    if (level.feature_delay > 0) feature_delay = level.feature_delay;
    return PrintLiveLevel(n, level, target, /*judge=*/true);
  };
  const CapacitySearch found = SearchCapacity(max_n, probe);
  const int lo = found.largest_pass, hi = found.smallest_fail;
  std::cout << absl::StrFormat(
      "\nlive capacity: %d stream%s%s (every stream p95 <= %.2f s; shift %d, %s mode, %.2fx real "
      "time); front-end delay %.3f s\n",
      lo, lo == 1 ? "" : "s", hi < 0 ? " or more (--capacity_max)" : "", target,
      absl::GetFlag(FLAGS_shift), low_latency ? "low-latency" : "exact", pace, feature_delay);
  return 0;
}

// --concurrency as stream counts (its default depends on --live); empty on a bad value.
std::vector<int> ParseLevels() {
  std::vector<int> levels;
  std::string concurrency = absl::GetFlag(FLAGS_concurrency);
  if (concurrency.empty()) concurrency = absl::GetFlag(FLAGS_live) ? "1,4,8,16" : "1,2,4,8";
  for (absl::string_view part : absl::StrSplit(concurrency, ',')) {
    int n = 0;
    if (!absl::SimpleAtoi(part, &n) || n < 1) {
      std::cerr << "--concurrency: bad value '" << part << "'\n";
      return {};
    }
    levels.push_back(n);
  }
  return levels;
}

// The server under load: --server, or one started here on --model_dir with the flags' settings.
struct Target {
  std::unique_ptr<bailando::service::DanceServer> server;  // null for --server
  std::string address;
  MetricsEndpoint metrics;
  ~Target() {
    if (server != nullptr) server->Shutdown();
  }
};

absl::Status StartInProcessServer(Target* target) {
  bailando::service::ServerConfig config;
  config.listen_address = "127.0.0.1:0";
  config.metrics_address = "127.0.0.1:0";
  config.model_dir = absl::GetFlag(FLAGS_model_dir);
  config.scheduler = bailando::service::SchedulerConfigFromFlags();
  config.intra_op_threads = absl::GetFlag(FLAGS_intra_op_threads);
  config.precision = absl::GetFlag(FLAGS_precision);
  config.min_codes_per_chunk = absl::GetFlag(FLAGS_min_codes_per_chunk);
  auto started = bailando::service::DanceServer::Start(config, bailando::service::FacadeBackend());
  if (!started.ok()) return started.status();
  target->server = *std::move(started);
  if (absl::Status loaded = target->server->WaitForModel(absl::Minutes(10)); !loaded.ok()) {
    return loaded;
  }
  target->address = absl::StrCat("127.0.0.1:", target->server->port());
  target->metrics.port = target->server->metrics_port();
  std::cout << "in-process server:\n" << config.ToString();
  return absl::OkStatus();
}

absl::Status ConnectTarget(Target* target) {
  target->address = absl::GetFlag(FLAGS_server);
  if (target->address.empty()) {
    if (absl::GetFlag(FLAGS_model_dir).empty()) {
      return absl::InvalidArgumentError("give --model_dir (in-process server) or --server");
    }
    return StartInProcessServer(target);
  }
  if (!absl::GetFlag(FLAGS_metrics).empty()) {
    std::vector<std::string> hp = absl::StrSplit(absl::GetFlag(FLAGS_metrics), ':');
    if (hp.size() == 2) {
      target->metrics.host = hp[0];
      absl::SimpleAtoi(hp[1], &target->metrics.port);
    }
  }
  return absl::OkStatus();
}

void PrintModel(const bailando::v1::GetModelInfoResponse& info, int frames) {
  std::cout << absl::StrFormat(
      "model %s: %lld parameters, exact-mode lookahead %lld codes, precision %s%s; %d music "
      "frames (%.1f s of dance) per stream, %s mode, shift %d\n\n",
      info.name(), static_cast<long long>(info.num_parameters()),
      static_cast<long long>(info.decode_context_codes()),
      info.precision().empty() ? "not reported" : info.precision(),
      info.precision_fallback_reason().empty()
          ? ""
          : absl::StrCat(" (", info.precision_fallback_reason(), ")"),
      frames, frames * kFramesPerCode / kDanceFps,
      absl::GetFlag(FLAGS_low_latency) ? "low-latency" : "exact", absl::GetFlag(FLAGS_shift));
}

// --join: per level N, N-1 streams back to back while probe streams start among them.
int RunJoinLevels(DanceClient& client, const std::vector<int>& levels, int frames,
                  const MetricsEndpoint& metrics) {
  const int repeats = absl::GetFlag(FLAGS_repeats);
  std::cout << absl::StrFormat(
      "join: per level N, N-1 streams run back to back and %d probe streams start one after "
      "another among them\n\n",
      absl::GetFlag(FLAGS_join_probes));
  std::cout << absl::StrFormat("%-7s | %-19s | %-24s | %-15s | %s\n", "streams",
                               "probe TTFF p50/p95", "aggregate dance-s/wall-s", "step ms p50/p95",
                               "batch mean");
  bool failed = false;
  for (int level : levels) {
    const ServerHistograms before = metrics.Scrape();
    std::vector<double> ttff;
    double rate = 0;
    for (int round = 0; round < repeats; ++round) {
      JoinStats j = RunJoin(client, level, frames, absl::GetFlag(FLAGS_join_probes),
                            absl::GetFlag(FLAGS_low_latency),
                            1000u * static_cast<uint32_t>(level) + 17u * round);
      failed = failed || j.failures > 0;
      ttff.insert(ttff.end(), j.ttff.begin(), j.ttff.end());
      rate += j.rate / repeats;
    }
    const StepWindow window = StepWindow::Between(before, metrics.Scrape());
    std::cout << absl::StrFormat("%-7d | %7.3f / %-9.3f | %-24.2f | %6.0f / %-6.0f | %.2f\n", level,
                                 Percentile(ttff, 0.5), Percentile(ttff, 0.95), rate,
                                 window.step_ms(0.5), window.step_ms(0.95), window.mean_batch());
    std::cout.flush();
  }
  std::cout << "\nTTFF: client-side, call start to first motion chunk, of the probe streams "
               "only.\n";
  return failed ? 1 : 0;
}

void AddRound(const RoundStats& round, RoundStats* total) {
  total->wall += round.wall;
  total->cpu += round.cpu;
  total->dance_seconds += round.dance_seconds;
  total->failures += round.failures;
  total->ttff.insert(total->ttff.end(), round.ttff.begin(), round.ttff.end());
}

// The default table: per level, the streams batched (concurrent) against one after another.
int RunThroughputLevels(DanceClient& client, const std::vector<int>& levels, int frames,
                        const MetricsEndpoint& metrics) {
  const bool low_latency = absl::GetFlag(FLAGS_low_latency);
  std::cout << absl::StrFormat(
      "%-7s | %-22s | %-22s | %-6s | %-15s | %-6s | %-15s | %-15s | %-5s | %s\n", "streams",
      "batched dance-s/wall-s", "serial dance-s/wall-s", "gain", "CPU-s/dance-s", "gain",
      "TTFF p50/p95 s", "step ms p50/p95", "batch", "decode ms");
  std::cout << absl::StrFormat(
      "%-7s | %-22s | %-22s | %-6s | %-15s | %-6s | %-15s | %-15s | %-5s | %s\n", "", "(wall s)",
      "(wall s)", "wall", "batched/serial", "CPU", "(client)", "(server)", "mean", "mean");
  bool failed = false;
  for (int level : levels) {
    RoundStats batched, serial;
    StepWindow window;
    for (int round = 0; round < absl::GetFlag(FLAGS_repeats); ++round) {
      const uint32_t seed =
          1000u * static_cast<uint32_t>(level) + 17u * static_cast<uint32_t>(round);
      if (!absl::GetFlag(FLAGS_skip_serial)) {
        AddRound(RunRound(client, level, frames, false, low_latency, seed), &serial);
      }
      const ServerHistograms before = metrics.Scrape();
      AddRound(RunRound(client, level, frames, true, low_latency, seed), &batched);
      window.Add(StepWindow::Between(before, metrics.Scrape()));
    }
    failed = failed || batched.failures > 0 || serial.failures > 0;
    const double batched_rate = batched.dance_seconds / batched.wall;
    const double serial_rate = serial.wall > 0 ? serial.dance_seconds / serial.wall : 0;
    const double batched_cpu = batched.cpu / batched.dance_seconds;
    const double serial_cpu = serial.dance_seconds > 0 ? serial.cpu / serial.dance_seconds : 0;
    std::cout << absl::StrFormat(
        "%-7d | %7.2f (%6.1f)       | %7.2f (%6.1f)       | %-6s | %6.2f / %6.2f | %-6s | %6.2f / "
        "%6.2f | %6.0f / %6.0f | "
        "%5.2f | %.0f\n",
        level, batched_rate, batched.wall, serial_rate, serial.wall,
        serial_rate > 0 ? absl::StrFormat("%.2fx", batched_rate / serial_rate) : "-", batched_cpu,
        serial_cpu, serial_cpu > 0 ? absl::StrFormat("%.2fx", serial_cpu / batched_cpu) : "-",
        Percentile(batched.ttff, 0.5), Percentile(batched.ttff, 0.95), window.step_ms(0.5),
        window.step_ms(0.95), window.mean_batch(), window.mean_decode_ms());
  }
  std::cout << "\ndance-s/wall-s: seconds of 60 fps dance delivered per wall-clock second, all "
               "streams together.\n"
               "CPU-s/dance-s: CPU seconds of this process (server + client threads) per second of "
               "dance;\n"
               "it barely depends on other load on the machine, unlike wall time.\n"
               "TTFF: client-side, call start to first motion chunk. Step latency: server "
               "histogram (bucket\n"
               "interpolation), one batched DanceModel::Step.\n";
  return failed ? 1 : 0;
}

}  // namespace

int main(int argc, char** argv) {
  absl::SetProgramUsageMessage(
      "bailando-loadgen --model_dir DIR [--concurrency 1,2,4,8] [--music_frames 120] | --live "
      "[--capacity]");
  absl::ParseCommandLine(argc, argv);
  const std::vector<int> levels = ParseLevels();
  if (levels.empty()) return 2;
  const int frames = absl::GetFlag(FLAGS_music_frames);
  if (frames < 2) {
    std::cerr << "--music_frames must be >= 2\n";
    return 2;
  }
  Target target;
  if (absl::Status status = ConnectTarget(&target); !status.ok()) {
    std::cerr << status << "\n";
    return status.code() == absl::StatusCode::kInvalidArgument ? 2 : 1;
  }
  std::unique_ptr<DanceClient> client = DanceClient::Connect(target.address);
  auto info = client->GetModelInfo();
  if (!info.ok()) {
    std::cerr << "GetModelInfo: " << info.status() << "\n";
    return 1;
  }
  PrintModel(*info, frames);

  // Warm-up: first-touch allocations and LibTorch's lazy initialisation.
  RunRound(*client, 1, std::min(frames, 40), true, absl::GetFlag(FLAGS_low_latency), 999);
  if (absl::GetFlag(FLAGS_live)) return RunLive(*client, levels, absl::GetFlag(FLAGS_low_latency));
  if (absl::GetFlag(FLAGS_capacity)) {
    RunCapacitySearch(*client, absl::GetFlag(FLAGS_low_latency));
    return 0;
  }
  if (absl::GetFlag(FLAGS_join)) return RunJoinLevels(*client, levels, frames, target.metrics);
  return RunThroughputLevels(*client, levels, frames, target.metrics);
}
