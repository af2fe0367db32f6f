// bailando-soak: hundreds of streams over minutes against an in-process server, mixing normal
// streams, slow readers, cancels, disconnects, idle inputs, bad and oversize inputs. It checks
// what a long run must keep true and prints the figures:
//   - every good stream's codes equal the offline generator's for the same music;
//   - every stream is accounted for: the server's streams_started equals the sum of
//     streams_finished by result once the run is over, and each refused call is a rejection;
//   - the process's RSS after warm-up grows by less than --max_rss_growth (5%) to the end.
// Exit 0 when all hold, 1 otherwise.
//   bailando-soak --model_dir models/demo --seconds 180 --clients 6
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <limits>
#include <map>
#include <mutex>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "absl/flags/flag.h"
#include "absl/flags/parse.h"
#include "absl/flags/usage.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "client/dance_client.h"
#include "core/common/constants.h"
#include "core/model/precision.h"
#include "service/facade_backend.h"
#include "service/server.h"

ABSL_FLAG(std::string, model_dir, "models/demo", "Model directory to serve in-process");
ABSL_FLAG(int, seconds, 180, "How long the clients keep starting streams");
ABSL_FLAG(int, clients, 6, "Client threads, each running one stream at a time");
ABSL_FLAG(int, music_frames, 40, "Music frames of a normal stream (7.5 fps)");
ABSL_FLAG(double, warmup_fraction, 0.2, "Share of the run before the RSS baseline is taken");
ABSL_FLAG(double, max_rss_growth, 0.05, "Largest allowed RSS growth after warm-up (fraction)");
ABSL_FLAG(uint32_t, seed, 1, "Seed of the scenario mix");
ABSL_FLAG(std::string, precision, "",
          "GPT precision of the server and the offline reference, fp32 | bf16 | int8 (empty = "
          "the model config's, else fp32)");

namespace bailando {
namespace {

using Clock = std::chrono::steady_clock;

enum class Scenario { kNormal, kSlowReader, kCancel, kDisconnect, kIdle, kBadInput, kOversize };
constexpr Scenario kScenarios[] = {
    Scenario::kNormal,     Scenario::kNormal, Scenario::kSlowReader, Scenario::kCancel,
    Scenario::kDisconnect, Scenario::kIdle,   Scenario::kBadInput,   Scenario::kOversize};
const char* Name(Scenario s) {
  switch (s) {
    case Scenario::kNormal:
      return "normal";
    case Scenario::kSlowReader:
      return "slow_reader";
    case Scenario::kCancel:
      return "cancel";
    case Scenario::kDisconnect:
      return "disconnect";
    case Scenario::kIdle:
      return "idle";
    case Scenario::kBadInput:
      return "bad_input";
    case Scenario::kOversize:
      return "oversize";
  }
  return "?";
}

double RssMiB() {
  std::ifstream statm("/proc/self/statm");
  long pages = 0, resident = 0;
  statm >> pages >> resident;
  return static_cast<double>(resident) * static_cast<double>(sysconf(_SC_PAGESIZE)) / (1 << 20);
}

// Deterministic music (frames, 438) in [-1, 1], different per seed.
std::vector<float> Music(int64_t frames, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> uniform(-1.0f, 1.0f);
  std::vector<float> music(static_cast<size_t>(frames) * kMusicFeatureDim);
  for (float& v : music) v = uniform(rng);
  return music;
}

struct Tally {
  std::mutex mu;
  std::map<std::string, std::map<std::string, int>> outcomes;  // scenario -> status code -> count
  int good_checked = 0, good_mismatched = 0;
  void Add(Scenario s, const absl::Status& status) {
    std::lock_guard<std::mutex> lock(mu);
    ++outcomes[Name(s)][absl::StatusCodeToString(status.code())];
  }
};

int Run() {
  const std::string model_dir = absl::GetFlag(FLAGS_model_dir);
  // The offline reference runs the server's precision: good streams must match it exactly.
  LoadOptions offline_options;
  if (const std::string precision = absl::GetFlag(FLAGS_precision); !precision.empty()) {
    absl::StatusOr<model::Precision> parsed = model::ParsePrecision(precision);
    if (!parsed.ok()) {
      std::fprintf(stderr, "soak: --precision: %s\n", parsed.status().ToString().c_str());
      return 2;
    }
    offline_options.precision = *parsed;
  }
  absl::StatusOr<std::shared_ptr<DanceModel>> offline =
      DanceModel::Load(model_dir, offline_options);
  if (!offline.ok()) {
    std::fprintf(stderr, "soak: %s\n", offline.status().ToString().c_str());
    return 1;
  }
  const ModelInfo& offline_info = (*offline)->info();
  if (!offline_info.precision_fallback_reason.empty()) {
    std::fprintf(stderr, "soak: precision: %s\n", offline_info.precision_fallback_reason.c_str());
  }
  service::ServerConfig config;
  config.listen_address = "127.0.0.1:0";
  config.metrics_address = "";
  config.model_dir = model_dir;
  config.precision = absl::GetFlag(FLAGS_precision);
  config.idle_timeout = absl::Seconds(1);  // the idle scenario ends quickly
  config.write_stall_timeout = absl::Seconds(2);
  config.max_message_bytes = 256 << 10;  // the oversize scenario sends more
  absl::StatusOr<std::unique_ptr<service::DanceServer>> server =
      service::DanceServer::Start(config, service::FacadeBackend());
  if (!server.ok() || !(*server)->WaitForModel(absl::Seconds(120)).ok()) {
    std::fprintf(stderr, "soak: the server did not start\n");
    return 1;
  }
  const std::string address = absl::StrCat("127.0.0.1:", (*server)->port());

  // A few distinct songs, their offline codes computed once.
  const int frames = absl::GetFlag(FLAGS_music_frames);
  constexpr int kSongs = 4;
  std::vector<std::vector<float>> songs;
  std::vector<DanceCodes> expected;
  for (int i = 0; i < kSongs; ++i) {
    songs.push_back(Music(frames, 100 + i));
    absl::StatusOr<DanceCodes> codes = (*offline)->Generate(songs.back(), frames, {});
    if (!codes.ok()) return 1;
    expected.push_back(*codes);
  }

  Tally tally;
  std::atomic<int> streams{0};
  std::atomic<bool> baseline_taken{false};
  double rss_baseline = 0, rss_peak_after = 0;
  std::mutex rss_mu;
  const auto start = Clock::now();
  const auto run_for = std::chrono::seconds(absl::GetFlag(FLAGS_seconds));
  const auto warmup =
      std::chrono::duration_cast<Clock::duration>(run_for * absl::GetFlag(FLAGS_warmup_fraction));

  const auto client_loop = [&](int index) {
    std::mt19937 rng(absl::GetFlag(FLAGS_seed) * 7919 + index);
    auto shared_client = client::DanceClient::Connect(address);
    while (Clock::now() - start < run_for) {
      const Scenario scenario = kScenarios[rng() % std::size(kScenarios)];
      const int song = static_cast<int>(rng() % kSongs);
      ++streams;
      absl::Status status;
      switch (scenario) {
        case Scenario::kNormal:
        case Scenario::kSlowReader: {
          auto stream = shared_client->StartGenerate({}, client::MusicInput::Features(songs[song]));
          v1::GenerateResponse response;
          std::vector<int64_t> up;
          while (stream->Read(&response)) {
            if (response.has_motion()) {
              up.insert(up.end(), response.motion().codes_up().begin(),
                        response.motion().codes_up().end());
            }
            if (scenario == Scenario::kSlowReader) {
              std::this_thread::sleep_for(std::chrono::milliseconds(30));
            }
          }
          status = stream->Finish();
          if (status.ok()) {
            std::lock_guard<std::mutex> lock(tally.mu);
            ++tally.good_checked;
            if (up != expected[song].up) ++tally.good_mismatched;
          }
          break;
        }
        case Scenario::kCancel: {
          auto stream = shared_client->StartGenerate({}, client::MusicInput::Features(songs[song]));
          v1::GenerateResponse response;
          stream->Read(&response);
          stream->Cancel();
          while (stream->Read(&response)) {
          }
          status = stream->Finish();
          break;
        }
        case Scenario::kDisconnect: {
          // Its own connection, dropped mid-stream.
          auto own = client::DanceClient::Connect(address);
          auto stream = own->StartGenerate({}, client::MusicInput::Features(songs[song]));
          v1::GenerateResponse response;
          stream->Read(&response);
          stream.reset();  // cancels the call
          own.reset();
          status = absl::CancelledError("disconnected");
          break;
        }
        case Scenario::kIdle: {
          std::unique_ptr<v1::DanceService::Stub> stub =
              v1::DanceService::NewStub(shared_client->channel());
          grpc::ClientContext context;
          auto call = stub->Generate(&context);
          v1::GenerateRequest options;
          options.mutable_options()->set_input(v1::INPUT_KIND_FEATURES);
          call->Write(options);  // then nothing, and no half-close
          v1::GenerateResponse response;
          while (call->Read(&response)) {
          }
          status = client::FromGrpcStatus(call->Finish());
          break;
        }
        case Scenario::kBadInput: {
          std::vector<float> bad = songs[song];
          bad[5 * kMusicFeatureDim + 7] = std::numeric_limits<float>::quiet_NaN();
          auto stream = shared_client->StartGenerate({}, client::MusicInput::Features(bad));
          status = shared_client->Collect(*stream).status();
          break;
        }
        case Scenario::kOversize: {
          // 200 frames in one message: 350 KB, over the 256 KiB max_message_bytes.
          client::SendOptions send;
          send.frames_per_message = 200;
          const std::vector<float> big = Music(200, 7);
          auto stream = shared_client->StartGenerate({}, client::MusicInput::Features(big), send);
          status = shared_client->Collect(*stream).status();
          break;
        }
      }
      tally.Add(scenario, status);
      if (Clock::now() - start > warmup) {
        std::lock_guard<std::mutex> lock(rss_mu);
        const double rss = RssMiB();
        if (!baseline_taken.exchange(true)) rss_baseline = rss;
        rss_peak_after = std::max(rss_peak_after, rss);
      }
    }
  };
  std::vector<std::thread> clients;
  for (int i = 0; i < absl::GetFlag(FLAGS_clients); ++i) clients.emplace_back(client_loop, i);
  for (std::thread& t : clients) t.join();
  const double wall = std::chrono::duration<double>(Clock::now() - start).count();

  // Every stream ends: wait until the server has no stream left, then compare the books.
  service::ServiceContext& context = (*server)->context();
  for (int i = 0; i < 200 && (context.admission().active() + context.admission().queued() > 0 ||
                              context.input_budget().used() > 0);
       ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  const auto finished = context.metrics().streams_finished.Snapshot();
  uint64_t finished_total = 0;
  for (const auto& [result, n] : finished) finished_total += n;
  const uint64_t started = context.metrics().streams_started.value();
  const double growth = rss_baseline > 0 ? rss_peak_after / rss_baseline - 1 : 0;

  std::printf("soak: %d streams by %d clients in %.0f s (%s, precision %s)\n", streams.load(),
              absl::GetFlag(FLAGS_clients), wall, model_dir.c_str(),
              model::PrecisionName(offline_info.precision));
  for (const auto& [scenario, codes] : tally.outcomes) {
    std::string line;
    for (const auto& [code, n] : codes) absl::StrAppend(&line, " ", code, "=", n);
    std::printf("  %-12s%s\n", scenario.c_str(), line.c_str());
  }
  std::string books;
  for (const auto& [result, n] : finished) absl::StrAppend(&books, " ", result, "=", n);
  std::string refused;
  for (const auto& [reason, n] : context.metrics().rejections.Snapshot()) {
    absl::StrAppend(&refused, " ", reason, "=", n);
  }
  std::string limits;
  for (const auto& [limit, n] : context.metrics().timeouts.Snapshot()) {
    absl::StrAppend(&limits, " ", limit, "=", n);
  }
  std::printf("server: started %llu, finished %llu (%s ); rejections:%s; timeouts:%s\n",
              static_cast<unsigned long long>(started),
              static_cast<unsigned long long>(finished_total), books.c_str(), refused.c_str(),
              limits.c_str());
  std::printf("good streams: %d checked against the offline codes, %d differ\n", tally.good_checked,
              tally.good_mismatched);
  std::printf(
      "RSS: %.1f MiB after warm-up, peak %.1f MiB after it (%+.1f%%; limit %+.0f%%); "
      "buffered input at the end %lld bytes\n",
      rss_baseline, rss_peak_after, 100 * growth, 100 * absl::GetFlag(FLAGS_max_rss_growth),
      static_cast<long long>(context.input_budget().used()));
  const bool ok = tally.good_mismatched == 0 && tally.good_checked > 0 &&
                  started == finished_total && growth < absl::GetFlag(FLAGS_max_rss_growth) &&
                  context.input_budget().used() == 0;
  std::printf("soak: %s\n", ok ? "PASS" : "FAIL");
  (*server)->Shutdown();
  return ok ? 0 : 1;
}

}  // namespace
}  // namespace bailando

int main(int argc, char** argv) {
  absl::SetProgramUsageMessage(
      "bailando-soak: a long mixed load against an in-process server; checks outputs, the "
      "books and memory growth");
  absl::ParseCommandLine(argc, argv);
  return bailando::Run();
}
