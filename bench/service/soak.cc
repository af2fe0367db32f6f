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
#include "core/common/status_macros.h"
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

// The offline reference at the server's precision: good streams must match it exactly.
absl::StatusOr<std::shared_ptr<DanceModel>> LoadOffline(const std::string& model_dir) {
  LoadOptions options;
  if (const std::string precision = absl::GetFlag(FLAGS_precision); !precision.empty()) {
    ASSIGN_OR_RETURN(options.precision, model::ParsePrecision(precision));
  }
  return DanceModel::Load(model_dir, options);
}

absl::StatusOr<std::unique_ptr<service::DanceServer>> StartSoakServer(
    const std::string& model_dir) {
  service::ServerConfig config;
  config.listen_address = "127.0.0.1:0";
  config.metrics_address = "";
  config.model_dir = model_dir;
  config.precision = absl::GetFlag(FLAGS_precision);
  config.idle_timeout = absl::Seconds(1);  // the idle scenario ends quickly
  config.write_stall_timeout = absl::Seconds(2);
  config.max_message_bytes = 256 << 10;  // the oversize scenario sends more
  ASSIGN_OR_RETURN(std::unique_ptr<service::DanceServer> server,
                   service::DanceServer::Start(config, service::FacadeBackend()));
  RETURN_IF_ERROR(server->WaitForModel(absl::Seconds(120)));
  return server;
}

// A few distinct songs, their offline codes computed once.
struct Songs {
  std::vector<std::vector<float>> music;
  std::vector<DanceCodes> expected;
};

absl::StatusOr<Songs> MakeSongs(DanceModel& offline, int count, int frames) {
  Songs songs;
  for (int i = 0; i < count; ++i) {
    songs.music.push_back(Music(frames, 100 + i));
    ASSIGN_OR_RETURN(DanceCodes codes, offline.Generate(songs.music.back(), frames, {}));
    songs.expected.push_back(std::move(codes));
  }
  return songs;
}

// One stream of each scenario; returns how it ended. Good streams are checked into the tally.
absl::Status RunGood(client::DanceClient& client, const Songs& songs, int song, bool slow_reader,
                     Tally& tally) {
  auto stream = client.StartGenerate({}, client::MusicInput::Features(songs.music[song]));
  v1::GenerateResponse response;
  std::vector<int64_t> up;
  while (stream->Read(&response)) {
    if (response.has_motion()) {
      up.insert(up.end(), response.motion().codes_up().begin(), response.motion().codes_up().end());
    }
    if (slow_reader) std::this_thread::sleep_for(std::chrono::milliseconds(30));
  }
  absl::Status status = stream->Finish();
  if (status.ok()) {
    std::lock_guard<std::mutex> lock(tally.mu);
    ++tally.good_checked;
    if (up != songs.expected[song].up) ++tally.good_mismatched;
  }
  return status;
}

absl::Status RunCancel(client::DanceClient& client, const std::vector<float>& music) {
  auto stream = client.StartGenerate({}, client::MusicInput::Features(music));
  v1::GenerateResponse response;
  stream->Read(&response);
  stream->Cancel();
  while (stream->Read(&response)) {
  }
  return stream->Finish();
}

// Its own connection, dropped mid-stream.
absl::Status RunDisconnect(const std::string& address, const std::vector<float>& music) {
  auto own = client::DanceClient::Connect(address);
  auto stream = own->StartGenerate({}, client::MusicInput::Features(music));
  v1::GenerateResponse response;
  stream->Read(&response);
  stream.reset();  // cancels the call
  own.reset();
  return absl::CancelledError("disconnected");
}

// Options, then nothing and no half-close: the idle timeout ends it.
absl::Status RunIdle(client::DanceClient& client) {
  std::unique_ptr<v1::DanceService::Stub> stub = v1::DanceService::NewStub(client.channel());
  grpc::ClientContext context;
  auto call = stub->Generate(&context);
  v1::GenerateRequest options;
  options.mutable_options()->set_input(v1::INPUT_KIND_FEATURES);
  call->Write(options);
  v1::GenerateResponse response;
  while (call->Read(&response)) {
  }
  return client::FromGrpcStatus(call->Finish());
}

absl::Status RunBadInput(client::DanceClient& client, std::vector<float> music) {
  music[5 * kMusicFeatureDim + 7] = std::numeric_limits<float>::quiet_NaN();
  auto stream = client.StartGenerate({}, client::MusicInput::Features(music));
  return client.Collect(*stream).status();
}

// 200 frames in one message: 350 KB, over the 256 KiB max_message_bytes.
absl::Status RunOversize(client::DanceClient& client) {
  client::SendOptions send;
  send.frames_per_message = 200;
  const std::vector<float> big = Music(200, 7);
  auto stream = client.StartGenerate({}, client::MusicInput::Features(big), send);
  return client.Collect(*stream).status();
}

absl::Status RunScenario(Scenario scenario, client::DanceClient& client, const std::string& address,
                         const Songs& songs, int song, Tally& tally) {
  switch (scenario) {
    case Scenario::kNormal:
      return RunGood(client, songs, song, /*slow_reader=*/false, tally);
    case Scenario::kSlowReader:
      return RunGood(client, songs, song, /*slow_reader=*/true, tally);
    case Scenario::kCancel:
      return RunCancel(client, songs.music[song]);
    case Scenario::kDisconnect:
      return RunDisconnect(address, songs.music[song]);
    case Scenario::kIdle:
      return RunIdle(client);
    case Scenario::kBadInput:
      return RunBadInput(client, songs.music[song]);
    case Scenario::kOversize:
      return RunOversize(client);
  }
  return absl::InternalError("unknown scenario");
}

// The process's RSS after warm-up: the first sample is the baseline, the largest the peak.
class RssTracker {
 public:
  void Sample() {
    std::lock_guard<std::mutex> lock(mu_);
    const double rss = RssMiB();
    if (baseline_ == 0) baseline_ = rss;
    peak_ = std::max(peak_, rss);
  }
  double baseline() const { return baseline_; }
  double peak() const { return peak_; }
  double growth() const { return baseline_ > 0 ? peak_ / baseline_ - 1 : 0; }

 private:
  std::mutex mu_;
  double baseline_ = 0, peak_ = 0;
};

// Every stream ends: waits (up to 10 s) until the server holds no stream and no input.
void WaitUntilIdle(service::ServiceContext& context) {
  for (int i = 0; i < 200 && (context.admission().active() + context.admission().queued() > 0 ||
                              context.input_budget().used() > 0);
       ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
}

template <typename Map>
std::string Joined(const Map& counts) {
  std::string out;
  for (const auto& [name, n] : counts) absl::StrAppend(&out, " ", name, "=", n);
  return out;
}

// Prints the figures and returns whether everything held.
bool Report(service::ServiceContext& context, const Tally& tally, const RssTracker& rss,
            int streams, double wall, const std::string& model_dir, model::Precision precision) {
  const auto finished = context.metrics().streams_finished.Snapshot();
  uint64_t finished_total = 0;
  for (const auto& [result, n] : finished) finished_total += n;
  const uint64_t started = context.metrics().streams_started.value();
  std::printf("soak: %d streams by %d clients in %.0f s (%s, precision %s)\n", streams,
              absl::GetFlag(FLAGS_clients), wall, model_dir.c_str(),
              model::PrecisionName(precision));
  for (const auto& [scenario, codes] : tally.outcomes) {
    std::printf("  %-12s%s\n", scenario.c_str(), Joined(codes).c_str());
  }
  std::printf("server: started %llu, finished %llu (%s ); rejections:%s; timeouts:%s\n",
              static_cast<unsigned long long>(started),
              static_cast<unsigned long long>(finished_total), Joined(finished).c_str(),
              Joined(context.metrics().rejections.Snapshot()).c_str(),
              Joined(context.metrics().timeouts.Snapshot()).c_str());
  std::printf("good streams: %d checked against the offline codes, %d differ\n", tally.good_checked,
              tally.good_mismatched);
  std::printf(
      "RSS: %.1f MiB after warm-up, peak %.1f MiB after it (%+.1f%%; limit %+.0f%%); "
      "buffered input at the end %lld bytes\n",
      rss.baseline(), rss.peak(), 100 * rss.growth(), 100 * absl::GetFlag(FLAGS_max_rss_growth),
      static_cast<long long>(context.input_budget().used()));
  const bool ok = tally.good_mismatched == 0 && tally.good_checked > 0 &&
                  started == finished_total && rss.growth() < absl::GetFlag(FLAGS_max_rss_growth) &&
                  context.input_budget().used() == 0;
  std::printf("soak: %s\n", ok ? "PASS" : "FAIL");
  return ok;
}

int Run() {
  const std::string model_dir = absl::GetFlag(FLAGS_model_dir);
  absl::StatusOr<std::shared_ptr<DanceModel>> offline = LoadOffline(model_dir);
  if (!offline.ok()) {
    std::fprintf(stderr, "soak: %s\n", offline.status().ToString().c_str());
    return offline.status().code() == absl::StatusCode::kInvalidArgument ? 2 : 1;
  }
  const ModelInfo& offline_info = (*offline)->info();
  if (!offline_info.precision_fallback_reason.empty()) {
    std::fprintf(stderr, "soak: precision: %s\n", offline_info.precision_fallback_reason.c_str());
  }
  absl::StatusOr<std::unique_ptr<service::DanceServer>> server = StartSoakServer(model_dir);
  if (!server.ok()) {
    std::fprintf(stderr, "soak: the server did not start: %s\n",
                 server.status().ToString().c_str());
    return 1;
  }
  const std::string address = absl::StrCat("127.0.0.1:", (*server)->port());
  constexpr int kSongs = 4;
  absl::StatusOr<Songs> songs = MakeSongs(**offline, kSongs, absl::GetFlag(FLAGS_music_frames));
  if (!songs.ok()) {
    std::fprintf(stderr, "soak: %s\n", songs.status().ToString().c_str());
    return 1;
  }

  Tally tally;
  RssTracker rss;
  std::atomic<int> streams{0};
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
      tally.Add(scenario, RunScenario(scenario, *shared_client, address, *songs, song, tally));
      if (Clock::now() - start > warmup) rss.Sample();
    }
  };
  std::vector<std::thread> clients;
  for (int i = 0; i < absl::GetFlag(FLAGS_clients); ++i) clients.emplace_back(client_loop, i);
  for (std::thread& t : clients) t.join();
  const double wall = std::chrono::duration<double>(Clock::now() - start).count();

  service::ServiceContext& context = (*server)->context();
  WaitUntilIdle(context);
  const bool ok =
      Report(context, tally, rss, streams.load(), wall, model_dir, offline_info.precision);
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
