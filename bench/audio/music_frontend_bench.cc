// Benchmarks the music front end end to end on realistic input: a 48 kHz stereo 16-bit FLAC
// (the reference data's "Media Threat" excerpt, tiled to 30 s and 3 min), for both profiles.
//   audio_frontend_bench                  timings (decode, resample, DSP and their sum)
//   audio_frontend_bench --memory         peak RSS of one extraction per case, each in a fresh
//                                         process (--memory-case FPS PATH SECONDS is that child)
#include <sndfile.h>
#include <time.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "absl/strings/str_format.h"
#include "benchmark/benchmark.h"
#include "core/audio/music_features.h"
#include "core/common/file_io.h"

namespace {

using bailando::FeatureProfile;

// A real track from the reference data (tests/data/README.md), tiled to the benchmark lengths.
constexpr char kSource[] = BAILANDO_TEST_DATA_DIR "/audio/media_threat_80s_8s.flac";

// Writes `seconds` of the excerpt (tiled) as a 48 kHz stereo PCM16 FLAC; returns its path.
std::string MakeClip(double seconds) {
  const std::string path = absl::StrFormat("/tmp/bailando_bench_%d_%.0fs.flac", getpid(), seconds);
  SF_INFO in_info{};
  SNDFILE* in = sf_open(kSource, SFM_READ, &in_info);
  if (!in) {
    std::fprintf(stderr, "cannot open %s: %s\n", kSource, sf_strerror(nullptr));
    std::exit(1);
  }
  std::vector<float> source(static_cast<size_t>(in_info.frames) * in_info.channels);
  sf_readf_float(in, source.data(), in_info.frames);
  sf_close(in);
  SF_INFO out_info{};
  out_info.samplerate = in_info.samplerate;
  out_info.channels = in_info.channels;
  out_info.format = SF_FORMAT_FLAC | SF_FORMAT_PCM_16;
  SNDFILE* out = sf_open(path.c_str(), SFM_WRITE, &out_info);
  const sf_count_t frames = static_cast<sf_count_t>(seconds * in_info.samplerate);
  for (sf_count_t done = 0; done < frames;) {
    const sf_count_t n = std::min<sf_count_t>(frames - done, in_info.frames);
    sf_writef_float(out, source.data(), n);
    done += n;
  }
  sf_close(out);
  return path;
}

const std::string& Clip(double seconds) {
  static const std::string clip30 = MakeClip(30), clip180 = MakeClip(180);
  return seconds < 60 ? clip30 : clip180;
}

double Now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// CPU seconds of all threads of this process: on a loaded machine this, not wall time, says what a
// stage costs (the DSP's worker threads included).
double ProcessCpu() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return ts.tv_sec + ts.tv_nsec * 1e-9;
}

// One iteration = decode, resample and DSP run one after the other and timed separately (the
// facade overlaps the first two, see BM_ExtractFeaturesFromBytes).
void BM_FrontEnd(benchmark::State& state, FeatureProfile profile, double seconds) {
  const std::string& path = Clip(seconds);
  double decode = 0, resample = 0, dsp = 0, decode_cpu = 0, resample_cpu = 0, dsp_cpu = 0;
  for (auto _ : state) {
    const double t0 = Now(), c0 = ProcessCpu();
    auto decoded = bailando::DecodeAudioFile(path);
    const double t1 = Now(), c1 = ProcessCpu();
    auto signal = bailando::ResampleLikeEssentia(decoded->samples, decoded->sample_rate,
                                                 bailando::ProfileSampleRate(profile));
    const double t2 = Now(), c2 = ProcessCpu();
    auto features = bailando::ExtractFeatures(*signal, profile);
    const double t3 = Now(), c3 = ProcessCpu();
    if (!features.ok()) state.SkipWithError(std::string(features.status().message()).c_str());
    benchmark::DoNotOptimize(features->features.data());
    decode += t1 - t0;
    resample += t2 - t1;
    dsp += t3 - t2;
    decode_cpu += c1 - c0;
    resample_cpu += c2 - c1;
    dsp_cpu += c3 - c2;
  }
  const double n = static_cast<double>(state.iterations());
  state.counters["decode_s"] = decode / n;
  state.counters["resample_s"] = resample / n;
  state.counters["dsp_s"] = dsp / n;
  state.counters["decode_cpu_s"] = decode_cpu / n;
  state.counters["resample_cpu_s"] = resample_cpu / n;
  state.counters["dsp_cpu_s"] = dsp_cpu / n;
  state.counters["audio_s"] = seconds;
}

// The facade in one call, as the service uses it: decoding from memory overlapped with resampling,
// then the DSP.
void BM_ExtractFeaturesFromBytes(benchmark::State& state, FeatureProfile profile, double seconds,
                                 bool music_beats = false) {
  const std::string file = bailando::ReadFile(Clip(seconds)).value_or("");
  const std::vector<uint8_t> bytes(file.begin(), file.end());
  bailando::ExtractOptions options;
  options.music_beats = music_beats;
  for (auto _ : state) {
    auto features = bailando::ExtractFeaturesFromBytes(bytes, profile, {}, options);
    if (!features.ok()) state.SkipWithError(std::string(features.status().message()).c_str());
    benchmark::DoNotOptimize(features->features.data());
  }
  state.counters["audio_s"] = seconds;
}

// VmRSS / VmHWM (peak) of this process from /proc/self/status, in kB.
long StatusKb(const char* field) {
  const std::string status = bailando::ReadFile("/proc/self/status").value_or("");
  const size_t at = status.find(field);
  return at == std::string::npos ? -1 : std::atol(status.c_str() + at + std::strlen(field));
}

// Child process mode: one ExtractFeaturesFromFile, then the peak RSS above the start-up RSS.
int MemoryCase(const std::string& fps, const std::string& path, double seconds) {
  const FeatureProfile profile = fps == "60" ? FeatureProfile::k60Fps : FeatureProfile::k7_5Fps;
  const long base = StatusKb("VmRSS:");
  auto features = bailando::ExtractFeaturesFromFile(path, profile);
  if (!features.ok()) {
    std::fprintf(stderr, "%s\n", std::string(features.status().message()).c_str());
    return 1;
  }
  const long peak = StatusKb("VmHWM:");
  // The decoded signal as the decoder first holds it: 48 kHz stereo float32, interleaved.
  const double decoded_mb = seconds * 48000 * 2 * sizeof(float) / 1e6;
  const double extra_mb = (peak - base) / 1024.0;
  std::printf("%-8s %5.0fs %10.1f %10.1f %12.1f %12.1f %8.2f\n", fps == "60" ? "60fps" : "7.5fps",
              seconds, base / 1024.0, peak / 1024.0, extra_mb, decoded_mb, extra_mb / decoded_mb);
  return 0;
}

// Runs MemoryCase in fresh processes (a forked child would inherit the parent's heap).
int MemoryReport(const char* self) {
  std::printf("%-8s %-6s %10s %10s %12s %12s %8s\n", "profile", "audio", "base_MB", "peak_MB",
              "extra_MB", "decoded_MB", "ratio");
  std::fflush(stdout);
  for (const char* fps : {"7.5", "60"}) {
    for (double seconds : {30.0, 180.0}) {
      const std::string cmd =
          absl::StrFormat("'%s' --memory-case %s '%s' %.0f", self, fps, Clip(seconds), seconds);
      if (std::system(cmd.c_str()) != 0) return 1;
    }
  }
  return 0;
}

}  // namespace

BENCHMARK_CAPTURE(BM_FrontEnd, fps7_5_30s, FeatureProfile::k7_5Fps, 30.0)
    ->Unit(benchmark::kMillisecond)
    ->MeasureProcessCPUTime()
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_FrontEnd, fps7_5_3min, FeatureProfile::k7_5Fps, 180.0)
    ->Unit(benchmark::kMillisecond)
    ->MeasureProcessCPUTime()
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_FrontEnd, fps60_30s, FeatureProfile::k60Fps, 30.0)
    ->Unit(benchmark::kMillisecond)
    ->MeasureProcessCPUTime()
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_FrontEnd, fps60_3min, FeatureProfile::k60Fps, 180.0)
    ->Unit(benchmark::kMillisecond)
    ->MeasureProcessCPUTime()
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_ExtractFeaturesFromBytes, fps7_5_30s, FeatureProfile::k7_5Fps, 30.0)
    ->Unit(benchmark::kMillisecond)
    ->MeasureProcessCPUTime()
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_ExtractFeaturesFromBytes, fps7_5_3min, FeatureProfile::k7_5Fps, 180.0)
    ->Unit(benchmark::kMillisecond)
    ->MeasureProcessCPUTime()
    ->UseRealTime();
// The service's audio input: 7.5 fps features plus the music beats (a second resampling to
// 30720 Hz and the beat part of the 60 fps pipeline).
BENCHMARK_CAPTURE(BM_ExtractFeaturesFromBytes, fps7_5_30s_music_beats, FeatureProfile::k7_5Fps,
                  30.0, true)
    ->Unit(benchmark::kMillisecond)
    ->MeasureProcessCPUTime()
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_ExtractFeaturesFromBytes, fps60_30s, FeatureProfile::k60Fps, 30.0)
    ->Unit(benchmark::kMillisecond)
    ->MeasureProcessCPUTime()
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_ExtractFeaturesFromBytes, fps60_3min, FeatureProfile::k60Fps, 180.0)
    ->Unit(benchmark::kMillisecond)
    ->MeasureProcessCPUTime()
    ->UseRealTime();

int main(int argc, char** argv) {
  if (argc == 5 && std::strcmp(argv[1], "--memory-case") == 0)
    return MemoryCase(argv[2], argv[3], std::atof(argv[4]));
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--memory") == 0) {
      const int rc = MemoryReport(argv[0]);
      std::remove(Clip(30).c_str());
      std::remove(Clip(180).c_str());
      return rc;
    }
  }
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  std::remove(Clip(30).c_str());
  std::remove(Clip(180).c_str());
  return 0;
}
