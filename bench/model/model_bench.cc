// Model core benchmarks on the full-size AIST++ configuration (configs/cc_motion_gpt.json) with
// seeded random weights: GPT step latency (default window at 28 steps of context, shift 15 over
// whole cycles, the cached first 28 steps), batched steps of B sessions, VQ-VAE decode per code,
// and dance-seconds generated per wall-second, each with 1 and 2 intra-op threads. First, loading:
// time and peak memory of model::LoadModel and DanceModel::Load against reading the file's bytes.
//
// The model directory is $BAILANDO_BENCH_MODEL, or <build>/bench-data/cc_motion_gpt-seed1,
// created on first use (init-model, seed 1; about 600 MB).
//
// --precision fp32 | bf16 | int8 (besides Google Benchmark's own flags): the GPT arithmetic of
// every benchmark that loads the model through DanceModel (all but BM_QkvProjection, a float32
// kernel benchmark); default: the model config's, else fp32. The header's context lists the
// precision that runs (and why, when bf16 falls back to fp32 on this CPU).
#include <benchmark/benchmark.h>
#include <fcntl.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <mutex>
#include <optional>
#include <random>

#include "core/generation/dance_model.h"
#include "core/model/gpt_step_engine.h"
#include "core/model/model_config.h"
#include "core/model/model_io.h"
#include "core/model/precision.h"

namespace {

using bailando::DanceModel;
using bailando::GenerationSession;
using bailando::kMusicFeatureDim;

// --precision, and the precision the header reports (main() sets both before any benchmark
// runs); every DanceModel load checks that it runs the reported one.
std::optional<bailando::model::Precision> g_precision;
bailando::model::Precision g_reported_precision = bailando::model::Precision::kFp32;

void CheckReportedPrecision(const DanceModel& model) {
  if (model.info().precision != g_reported_precision) {
    std::cerr << "the model runs " << bailando::model::PrecisionName(model.info().precision)
              << ", the header says " << bailando::model::PrecisionName(g_reported_precision)
              << "\n";
    std::exit(1);
  }
}

bailando::LoadOptions BenchLoadOptions(int threads) {
  bailando::LoadOptions options;
  options.intra_op_threads = threads;
  options.precision = g_precision;
  return options;
}

std::string ModelDir() {
  if (const char* env = std::getenv("BAILANDO_BENCH_MODEL")) return env;
  return std::string(BAILANDO_BINARY_DIR) + "/bench-data/cc_motion_gpt-seed1";
}

// The benchmark model directory, created on first use.
std::string EnsureModelDir() {
  const std::string dir = ModelDir();
  if (!std::filesystem::exists(dir + "/weights.safetensors")) {
    std::cerr << "creating " << dir << " (full-size random model, seed 1)\n";
    auto config = bailando::model::ModelConfig::ReadFile(std::string(BAILANDO_SOURCE_DIR) +
                                                         "/configs/cc_motion_gpt.json");
    auto model = config.ok() ? bailando::model::InitModel(*config, 1) : config.status();
    if (!model.ok() || !bailando::model::SaveModel(*model, dir).ok()) {
      std::cerr << "cannot create the benchmark model in " << dir << "\n";
      std::exit(1);
    }
  }
  return dir;
}

std::shared_ptr<DanceModel> Model(int threads) {
  static std::mutex mutex;
  static std::map<int, std::shared_ptr<DanceModel>> models;
  std::lock_guard<std::mutex> lock(mutex);
  if (auto it = models.find(threads); it != models.end()) return it->second;
  const std::string dir = EnsureModelDir();
  auto model = DanceModel::Load(dir, BenchLoadOptions(threads));
  if (!model.ok()) {
    std::cerr << model.status() << "\n";
    std::exit(1);
  }
  CheckReportedPrecision(**model);
  return models[threads] = *model;
}

std::vector<float> Music(int seed, int64_t frames) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> normal;
  std::vector<float> music(static_cast<size_t>(frames * kMusicFeatureDim));
  for (float& v : music) v = normal(rng);
  return music;
}

// A session with `frames` music frames that has already run `steps` steps.
std::unique_ptr<GenerationSession> SessionAt(const DanceModel& model, int shift, int64_t steps,
                                             int64_t frames, int seed) {
  bailando::SessionOptions options;
  options.shift = shift;
  auto session = model.NewSession(options);
  std::vector<float> music = Music(seed, frames);
  if (!session.ok() || !(*session)->AppendMusic(music).ok()) std::exit(1);
  GenerationSession* one[] = {session->get()};
  for (int64_t k = 0; k < steps; ++k) {
    if (!model.Step(one).ok()) std::exit(1);
  }
  return std::move(*session);
}

void StepOrDie(const DanceModel& model, absl::Span<GenerationSession* const> sessions) {
  if (absl::Status s = model.Step(sessions); !s.ok()) {
    std::cerr << s << "\n";
    std::exit(1);
  }
}

// A /proc/self/status field in MB (VmRSS, VmHWM), or -1.
double ProcStatusMb(const std::string& field) {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind(field + ":", 0) == 0) return std::atof(line.c_str() + field.size() + 1) / 1024.0;
  }
  return -1;
}

// Resets the peak RSS (VmHWM) to the current RSS (Linux's clear_refs "5"); false if refused.
bool ResetPeakRss() {
  std::ofstream out("/proc/self/clear_refs");
  out << "5";
  out.flush();
  return static_cast<bool>(out);
}

// Seconds to read the whole file with read() into a small reused buffer (the page cache's copy
// out, the floor for anything that reads every byte), best of 3 after a warm-up read.
double ReadFileSeconds(const std::string& path) {
  std::vector<char> buffer(8 << 20);
  double best = 1e9;
  for (int round = 0; round < 4; ++round) {
    const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) std::exit(1);
    auto t0 = std::chrono::steady_clock::now();
    while (::read(fd, buffer.data(), buffer.size()) > 0) {
    }
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    ::close(fd);
    if (round > 0) best = std::min(best, seconds);
  }
  return best;
}

// Loading the full-size model: mode 0 = model::LoadModel (config, modules, validated weights),
// mode 1 = DanceModel::Load (that plus the step engine and the rest skeleton: what the server and
// the CLI do). Counters: load_s (mean wall seconds per load), read_s (reading the weights file's
// bytes, same run), load_vs_read, weights_mb (file size), base_rss_mb (process RSS before the
// first load), load_rss_mb (the largest rise of the RSS peak during one load above the RSS just
// before it: the load's own memory), load_rss_vs_weights = load_rss_mb / weights_mb, peak_rss_mb
// (process peak during the first load, as /usr/bin/time would report for a process that only
// loads, LibTorch's own ~150 MB included; later loads start above it, as the allocator keeps
// some freed memory) and peak_vs_weights. The peak is reset before each load through
// /proc/self/clear_refs; run these first (they are registered first): models other benchmarks
// cached would stay resident.
void BM_ModelLoad(benchmark::State& state) {
  const bool facade = state.range(0) == 1;
  const std::string dir = EnsureModelDir();
  const std::string weights = dir + "/weights.safetensors";
  const double weights_mb = static_cast<double>(std::filesystem::file_size(weights)) / (1 << 20);
  const double read_s = ReadFileSeconds(weights);
  const double base_rss_mb = ProcStatusMb("VmRSS");
  bool reset = true;
  double seconds = 0, load_rss_mb = 0, peak_rss_mb = 0;
  int64_t loads = 0;
  for (auto _ : state) {
    const double before_mb = ProcStatusMb("VmRSS");
    reset = reset && ResetPeakRss();
    auto t0 = std::chrono::steady_clock::now();
    if (facade) {
      auto model = DanceModel::Load(dir, BenchLoadOptions(0));
      if (!model.ok()) std::exit(1);
      CheckReportedPrecision(**model);
      benchmark::DoNotOptimize(model->get());
    } else {
      auto model = bailando::model::LoadModel(dir);
      if (!model.ok()) std::exit(1);
      benchmark::DoNotOptimize(model->gpt.get());
    }
    seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const double peak_mb = ProcStatusMb("VmHWM");  // the peak outlives the freed model
    load_rss_mb = std::max(load_rss_mb, peak_mb - before_mb);
    if (loads++ == 0) peak_rss_mb = peak_mb;
  }
  const double load_s = seconds / static_cast<double>(loads);
  state.counters["load_s"] = load_s;
  state.counters["read_s"] = read_s;
  state.counters["load_vs_read"] = load_s / read_s;
  state.counters["weights_mb"] = weights_mb;
  state.counters["base_rss_mb"] = base_rss_mb;
  if (reset) {
    state.counters["load_rss_mb"] = load_rss_mb;
    state.counters["load_rss_vs_weights"] = load_rss_mb / weights_mb;
    state.counters["peak_rss_mb"] = peak_rss_mb;
    state.counters["peak_vs_weights"] = peak_rss_mb / weights_mb;
  }
}

// Wall milliseconds per step over the benchmark, as a counter.
void ReportPerStep(benchmark::State& state, double seconds, int64_t steps) {
  state.counters["ms_per_step"] = 1e3 * seconds / static_cast<double>(steps);
}

// Default window, k >= 28: every step recomputes a 28-step window.
void BM_GptStepDefaultWindow(benchmark::State& state) {
  auto model = Model(static_cast<int>(state.range(0)));
  const int64_t frames = 400;
  auto session = SessionAt(*model, 0, 28, frames, 1);
  double seconds = 0;
  int64_t steps = 0;
  for (auto _ : state) {
    if (!session->StepReady()) {
      state.PauseTiming();
      session = SessionAt(*model, 0, 28, frames, 1);
      state.ResumeTiming();
    }
    GenerationSession* one[] = {session.get()};
    auto t0 = std::chrono::steady_clock::now();
    StepOrDie(*model, one);
    seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    ++steps;
  }
  ReportPerStep(state, seconds, steps);
}

// Shift 15: one iteration = one whole cycle (1 recomputed window of 15 steps + 13 cached steps).
void BM_GptStepShift15Cycle(benchmark::State& state) {
  auto model = Model(static_cast<int>(state.range(0)));
  const int64_t cycle = 28 - 15 + 1, frames = 29 + 40 * cycle;
  auto session = SessionAt(*model, 15, 29, frames, 2);  // step 29 starts a cycle
  double seconds = 0;
  int64_t steps = 0;
  for (auto _ : state) {
    if (session->music_frames() < session->steps_done() + 2 + cycle) {
      state.PauseTiming();
      session = SessionAt(*model, 15, 29, frames, 2);
      state.ResumeTiming();
    }
    GenerationSession* one[] = {session.get()};
    auto t0 = std::chrono::steady_clock::now();
    for (int64_t i = 0; i < cycle; ++i) StepOrDie(*model, one);
    seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    steps += cycle;
  }
  ReportPerStep(state, seconds, steps);
}

// Steps 0..27 (window start 0, one new time step each, keys/values cached).
void BM_GptStepFirst28Cached(benchmark::State& state) {
  auto model = Model(static_cast<int>(state.range(0)));
  double seconds = 0;
  int64_t steps = 0;
  for (auto _ : state) {
    state.PauseTiming();
    auto session = SessionAt(*model, 0, 0, 30, 3);
    state.ResumeTiming();
    GenerationSession* one[] = {session.get()};
    auto t0 = std::chrono::steady_clock::now();
    for (int64_t i = 0; i < 28; ++i) StepOrDie(*model, one);
    seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    steps += 28;
  }
  ReportPerStep(state, seconds, steps);
}

// B sessions stepped together. Mode 0: default window past step 28 (every session recomputes a
// 28-step window); mode 1: shift 15 with the sessions spread over the cycle phases (mostly cached
// single-step tokens, one or two recomputed windows per batch).
void BM_BatchedStep(benchmark::State& state) {
  auto model = Model(static_cast<int>(state.range(0)));
  const int64_t batch = state.range(1);
  const int shift = state.range(2) == 0 ? 0 : 15;
  const int64_t frames = 600;
  std::vector<std::unique_ptr<GenerationSession>> sessions;
  auto reset = [&] {
    sessions.clear();
    for (int64_t b = 0; b < batch; ++b) {
      sessions.push_back(SessionAt(*model, shift, 29 + b * 14 / std::max<int64_t>(1, batch), frames,
                                   10 + static_cast<int>(b)));
    }
  };
  reset();
  double seconds = 0;
  int64_t steps = 0;
  for (auto _ : state) {
    std::vector<GenerationSession*> ready;
    for (auto& s : sessions) {
      if (s->StepReady()) ready.push_back(s.get());
    }
    if (static_cast<int64_t>(ready.size()) < batch) {
      state.PauseTiming();
      reset();
      ready.clear();
      for (auto& s : sessions) ready.push_back(s.get());
      state.ResumeTiming();
    }
    auto t0 = std::chrono::steady_clock::now();
    StepOrDie(*model, ready);
    seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    ++steps;
  }
  state.counters["ms_per_batch_step"] = 1e3 * seconds / static_cast<double>(steps);
  state.counters["session_steps_per_s"] = static_cast<double>(steps * batch) / seconds;
}

// VQ-VAE decode of 16 s of dance (120 codes) to world joints.
void BM_VqvaeDecode(benchmark::State& state) {
  auto model = Model(static_cast<int>(state.range(0)));
  const int64_t codes = 120;
  std::mt19937 rng(4);
  bailando::DanceCodes dance;
  for (int64_t i = 0; i < codes; ++i) {
    dance.up.push_back(rng() % 512);
    dance.down.push_back(rng() % 512);
  }
  double seconds = 0;
  int64_t decoded = 0;
  for (auto _ : state) {
    auto t0 = std::chrono::steady_clock::now();
    auto joints = model->DecodeJoints(dance);
    seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (!joints.ok()) std::exit(1);
    benchmark::DoNotOptimize(joints->data());
    decoded += codes;
  }
  state.counters["ms_per_code"] = 1e3 * seconds / static_cast<double>(decoded);
}

// StreamingDecoder over 16 s of generated dance, pushing `chunk` new codes at a time: decode
// cost per code, and how far the concatenated frames are from DecodeJoints of the whole sequence
// (max |difference| / max |value|): float error in exact mode; the missing right context in
// low-latency mode, which also shifts later root positions (velocities are integrated).
void BM_StreamingDecode(benchmark::State& state) {
  auto model = Model(static_cast<int>(state.range(0)));
  const bool low_latency = state.range(1) == 1;
  const size_t chunk = static_cast<size_t>(state.range(2));
  static bailando::DanceCodes codes = [&] {
    auto generated = model->Generate(Music(6, 120), 120, {});
    if (!generated.ok()) std::exit(1);
    return *generated;
  }();
  auto offline = model->DecodeJoints(codes);
  if (!offline.ok()) std::exit(1);
  std::vector<float> streamed;
  double seconds = 0;
  int64_t decoded = 0;
  for (auto _ : state) {
    auto decoder = bailando::StreamingDecoder::Create(model, low_latency);
    if (!decoder.ok()) std::exit(1);
    streamed.clear();
    bailando::DanceCodes so_far;
    auto t0 = std::chrono::steady_clock::now();
    for (size_t n = 0; n < codes.up.size();) {
      n = std::min(codes.up.size(), n + chunk);
      so_far.up.assign(codes.up.begin(), codes.up.begin() + n);
      so_far.down.assign(codes.down.begin(), codes.down.begin() + n);
      auto piece = (*decoder)->Push(so_far, n == codes.up.size());
      if (!piece.ok()) std::exit(1);
      streamed.insert(streamed.end(), piece->joints.begin(), piece->joints.end());
    }
    seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    decoded += static_cast<int64_t>(codes.up.size());
  }
  // World joints, and joints relative to the root (the pose without the integrated translation).
  double diff = 0, scale = 0, pose_diff = 0, pose_scale = 0;
  for (size_t i = 0; i < offline->size(); ++i) {
    diff = std::max(diff, static_cast<double>(std::fabs(streamed[i] - (*offline)[i])));
    scale = std::max(scale, static_cast<double>(std::fabs((*offline)[i])));
    const size_t root = i / 72 * 72 + i % 3;
    const double a = streamed[i] - streamed[root], b = (*offline)[i] - (*offline)[root];
    pose_diff = std::max(pose_diff, std::fabs(a - b));
    pose_scale = std::max(pose_scale, std::fabs(b));
  }
  state.counters["ms_per_code"] = 1e3 * seconds / static_cast<double>(decoded);
  state.counters["rel_diff_vs_offline"] = diff / scale;
  state.counters["rel_diff_root_relative"] = pose_diff / pose_scale;
}

// Offline generation of 20 s of music (150 frames) plus the decode, end to end.
void BM_DanceSecondsPerWallSecond(benchmark::State& state) {
  auto model = Model(static_cast<int>(state.range(0)));
  bailando::SessionOptions options;
  options.shift = state.range(1) == 0 ? 0 : 15;
  const int64_t frames = 150;
  std::vector<float> music = Music(5, frames);
  double seconds = 0;
  double dance_seconds = 0;
  for (auto _ : state) {
    auto t0 = std::chrono::steady_clock::now();
    auto codes = model->Generate(music, frames, options);
    if (!codes.ok()) std::exit(1);
    auto joints = model->DecodeJoints(*codes);
    if (!joints.ok()) std::exit(1);
    seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    dance_seconds += static_cast<double>(codes->up.size() * 8) / bailando::kDanceFps;
  }
  state.counters["dance_s_per_wall_s"] = dance_seconds / seconds;
}

// Where a step's time goes: one (rows x 768) x (768 x 2304) product (the fused QKV projection)
// through the row-stable OpenBLAS path (kind 0) or the skinny kernel (kind 1).
void BM_QkvProjection(benchmark::State& state) {
  const int threads = static_cast<int>(state.range(0));
  const bool skinny = state.range(1) == 1;
  const int64_t rows = state.range(2);
  c10::InferenceMode guard;
  const int previous = at::get_num_threads();
  at::set_num_threads(threads);
  torch::Tensor w = torch::randn({2304, 768}) * 0.02, b = torch::randn({2304}) * 0.02;
  torch::Tensor x = torch::randn({rows, 768});
  for (auto _ : state) {
    torch::Tensor y = skinny ? bailando::model::SkinnyLinear(x, w, b, false)
                             : bailando::model::RowStableLinear(x, w, b, false);
    benchmark::DoNotOptimize(y.data_ptr());
  }
  state.counters["GFLOPS"] =
      benchmark::Counter(2.0 * rows * 2304 * 768, benchmark::Counter::kIsIterationInvariantRate);
  at::set_num_threads(previous);
}
BENCHMARK(BM_ModelLoad)
    ->ArgName("dance_model")
    ->Arg(0)
    ->Arg(1)
    ->Iterations(3)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_QkvProjection)
    ->ArgNames({"threads", "skinny", "rows"})
    ->ArgsProduct({{1, 2}, {0, 1}, {3, 12, 24, 48, 84}})
    ->Unit(benchmark::kMicrosecond)
    ->UseRealTime();

BENCHMARK(BM_GptStepDefaultWindow)
    ->ArgName("threads")
    ->Arg(1)
    ->Arg(2)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MinTime(3);
BENCHMARK(BM_GptStepShift15Cycle)
    ->ArgName("threads")
    ->Arg(1)
    ->Arg(2)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MinTime(3);
BENCHMARK(BM_GptStepFirst28Cached)
    ->ArgName("threads")
    ->Arg(1)
    ->Arg(2)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MinTime(3);
BENCHMARK(BM_BatchedStep)
    ->ArgNames({"threads", "B", "shift15"})
    ->ArgsProduct({{1, 2}, {1, 2, 4, 8}, {0, 1}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MinTime(2);
BENCHMARK(BM_VqvaeDecode)
    ->ArgName("threads")
    ->Arg(1)
    ->Arg(2)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MinTime(2);
BENCHMARK(BM_StreamingDecode)
    ->ArgNames({"threads", "low_latency", "chunk"})
    ->ArgsProduct({{1, 2}, {0, 1}, {1, 8}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MinTime(1);
BENCHMARK(BM_DanceSecondsPerWallSecond)
    ->ArgNames({"threads", "shift15"})
    ->ArgsProduct({{1, 2}, {0, 1}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MinTime(5);

// Takes --precision NAME / --precision=NAME out of argv (Google Benchmark refuses flags it does
// not know). False, with a message, for a bad or missing name.
bool TakePrecisionFlag(int* argc, char** argv) {
  int out = 1;
  for (int i = 1; i < *argc; ++i) {
    const std::string arg = argv[i];
    std::string value;
    if (arg == "--precision") {
      if (i + 1 == *argc) {
        std::cerr << "--precision needs a value (fp32, bf16 or int8)\n";
        return false;
      }
      value = argv[++i];
    } else if (arg.rfind("--precision=", 0) == 0) {
      value = arg.substr(std::string("--precision=").size());
    } else {
      argv[out++] = argv[i];
      continue;
    }
    auto parsed = bailando::model::ParsePrecision(value);
    if (!parsed.ok()) {
      std::cerr << "--precision: " << parsed.status().message() << "\n";
      return false;
    }
    g_precision = *parsed;
  }
  *argc = out;
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    // Google Benchmark's --help lists only its own flags: name ours first.
    if (std::string(argv[i]) == "--help") {
      std::cout << "model_bench [--precision=fp32|bf16|int8] (the GPT's precision; default: the "
                   "benchmark model's config)\n";
    }
  }
  if (!TakePrecisionFlag(&argc, argv)) return 2;
  // What DanceModel::Load will resolve: the flag, else the benchmark model's config default.
  std::optional<bailando::model::Precision> requested = g_precision;
  if (!requested) {
    auto config = bailando::model::ModelConfig::ReadFile(ModelDir() + "/config.json");
    if (config.ok()) requested = config->precision;
  }
  const bailando::model::PrecisionChoice choice =
      bailando::model::ResolvePrecision(requested.value_or(bailando::model::Precision::kFp32));
  g_reported_precision = choice.effective;
  benchmark::AddCustomContext("precision", bailando::model::PrecisionName(choice.effective));
  if (!choice.fallback_reason.empty()) {
    benchmark::AddCustomContext("precision_fallback", choice.fallback_reason);
  }
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
