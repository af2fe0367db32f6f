// The live front end against the offline one, on any audio files (docs/music-frontend.md, "Live
// input"): per feature group the error and correlation of the online features against the offline
// ones; the F-measure (+-70 ms) of the online music beats against librosa's offline beats; with
// --model, the dance of the live features against the dance of the offline features (greedy,
// exact decode): Beat Align Score against the song's offline beats, mean joint speed, frozen
// 2-second windows. Also --hours H: H hours of synthetic audio through one extractor in real-time
// sized pushes, printing the process's RSS every 10 minutes of audio (it must stay flat) and the
// CPU cost per second of audio.
//
//   live_fidelity [--model DIR] [--shift S] [--warmup SECONDS] FILE...
//   live_fidelity --hours 1
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <random>
#include <string>
#include <vector>

#include "CLI/CLI.hpp"
#include "absl/strings/str_format.h"
#include "core/audio/live_features.h"
#include "core/audio/music_features.h"
#include "core/common/constants.h"
#include "core/generation/dance_model.h"
#include "core/metrics/beat_align_score.h"
#include "core/metrics/collapse_metrics.h"

namespace bailando {
namespace {

struct Group {
  const char* name;
  int first, end;  // columns [first, end)
};
constexpr Group kGroups[] = {
    {"mfcc", kMfccColumn, kMfccDeltaColumn}, {"delta", kMfccDeltaColumn, kChromaColumn},
    {"chroma", kChromaColumn, kOnsetColumn}, {"onset", kOnsetColumn, kBeatColumn},
    {"beat", kBeatColumn, kTempogramColumn}, {"tempogram", kTempogramColumn, kMusicFeatureDim},
};

struct Agreement {
  double max_error = 0, rmse = 0, correlation = NAN;
};

// Over frames [first, frames) of both (T, 438) matrices.
Agreement Compare(const std::vector<double>& a, const std::vector<double>& b, int64_t first,
                  int64_t frames, const Group& g) {
  Agreement r;
  double sa = 0, sb = 0, saa = 0, sbb = 0, sab = 0, se = 0;
  int64_t n = 0;
  for (int64_t t = first; t < frames; ++t) {
    for (int c = g.first; c < g.end; ++c) {
      const double x = a[t * kMusicFeatureDim + c], y = b[t * kMusicFeatureDim + c];
      r.max_error = std::max(r.max_error, std::fabs(x - y));
      se += (x - y) * (x - y);
      sa += x, sb += y, saa += x * x, sbb += y * y, sab += x * y;
      ++n;
    }
  }
  if (n == 0) return r;
  r.rmse = std::sqrt(se / n);
  const double va = saa / n - (sa / n) * (sa / n), vb = sbb / n - (sb / n) * (sb / n);
  if (va > 1e-12 && vb > 1e-12)
    r.correlation = (sab / n - (sa / n) * (sb / n)) / std::sqrt(va * vb);
  return r;
}

// One-to-one matches within +-tolerance (greedy in time order), as mir_eval's F-measure.
double BeatFMeasure(const std::vector<double>& reference, const std::vector<double>& estimate,
                    double tolerance) {
  if (reference.empty() && estimate.empty()) return 1.0;
  if (reference.empty() || estimate.empty()) return 0.0;
  std::vector<bool> used(estimate.size(), false);
  int64_t hits = 0;
  for (double r : reference) {
    int64_t best = -1;
    double best_d = tolerance;
    for (size_t i = 0; i < estimate.size(); ++i) {
      const double d = std::fabs(estimate[i] - r);
      if (!used[i] && d <= best_d) best = static_cast<int64_t>(i), best_d = d;
    }
    if (best >= 0) used[best] = true, ++hits;
  }
  const double precision = static_cast<double>(hits) / estimate.size();
  const double recall = static_cast<double>(hits) / reference.size();
  return precision + recall > 0 ? 2 * precision * recall / (precision + recall) : 0.0;
}

struct DanceStats {
  double bas = 0, speed = 0, frozen = 0;
};

absl::StatusOr<DanceStats> Dance(const DanceModel& model, const std::vector<double>& features,
                                 int64_t frames, const std::vector<double>& beat_seconds,
                                 int shift) {
  const std::vector<float> music(features.begin(), features.end());
  SessionOptions options;
  options.shift = shift;
  absl::StatusOr<DanceCodes> codes = model.Generate(music, frames, options);
  if (!codes.ok()) return codes.status();
  absl::StatusOr<std::vector<float>> joints = model.DecodeJoints(*codes);
  if (!joints.ok()) return joints.status();
  const int64_t n = static_cast<int64_t>(joints->size() / (kNumJoints * 3));
  std::vector<float> beat60(n, 0.0f);
  for (double s : beat_seconds) {
    const int64_t f = static_cast<int64_t>(std::lround(s * kDanceFps));
    if (f >= 0 && f < n) beat60[f] = 1.0f;
  }
  DanceStats d;
  d.bas = metrics::DanceBeatAlignScore(joints->data(), n, beat60).score;
  const metrics::SpeedSum speed = metrics::JointSpeedSum(*joints, n);
  d.speed = speed.steps > 0 ? speed.sum / speed.steps : 0;
  const metrics::FrozenWindows frozen = metrics::CountFrozenWindows(*joints, n);
  d.frozen = frozen.windows > 0 ? static_cast<double>(frozen.frozen) / frozen.windows : 0;
  return d;
}

int RunFiles(const std::vector<std::string>& files, const std::string& model_dir, int shift,
             double warmup_seconds) {
  std::shared_ptr<DanceModel> model;
  if (!model_dir.empty()) {
    absl::StatusOr<std::shared_ptr<DanceModel>> loaded = DanceModel::Load(model_dir);
    if (!loaded.ok()) {
      std::cerr << loaded.status() << "\n";
      return 1;
    }
    model = *loaded;
  }
  AudioLimits limits;
  limits.max_duration_seconds = 3600;
  limits.max_decoded_samples = int64_t{3600} * 48000 * 2;
  std::printf("%-28s %6s | %-9s %9s %9s %7s | %7s | %s\n", "file", "frames", "group", "max err",
              "rmse", "corr", "beat F",
              model ? "BAS off/live, speed off/live m/s, frozen off/live" : "");
  for (const std::string& file : files) {
    ExtractOptions offline_options;
    offline_options.music_beats = true;
    absl::StatusOr<MusicFeatures> offline =
        ExtractFeaturesFromFile(file, FeatureProfile::k7_5Fps, limits, offline_options);
    absl::StatusOr<MusicFeatures> online = ExtractLiveFeaturesFromFile(file, limits);
    if (!offline.ok() || !online.ok()) {
      std::cerr << file << ": " << (offline.ok() ? online.status() : offline.status()) << "\n";
      return 1;
    }
    const int64_t frames = std::min(offline->num_frames, online->num_frames);
    const int64_t first =
        std::min<int64_t>(frames, static_cast<int64_t>(warmup_seconds * kMusicFps));
    const double f = BeatFMeasure(offline->music_beats.seconds, online->music_beats.seconds, 0.07);
    std::string dance;
    if (model) {
      absl::StatusOr<DanceStats> off =
          Dance(*model, offline->features, frames, offline->music_beats.seconds, shift);
      absl::StatusOr<DanceStats> live =
          Dance(*model, online->features, frames, offline->music_beats.seconds, shift);
      if (!off.ok() || !live.ok()) {
        std::cerr << file << ": " << (off.ok() ? live.status() : off.status()) << "\n";
        return 1;
      }
      dance =
          absl::StrFormat("%.4f / %.4f (%+.4f), %.3f / %.3f, %.2f / %.2f", off->bas, live->bas,
                          live->bas - off->bas, off->speed, live->speed, off->frozen, live->frozen);
    }
    std::string name = file.substr(file.find_last_of('/') + 1);
    if (name.size() > 28) name = name.substr(0, 28);
    for (const Group& g : kGroups) {
      const Agreement a = Compare(offline->features, online->features, first, frames, g);
      const bool first_row = &g == &kGroups[0];
      std::printf("%-28s %6s | %-9s %9.4g %9.4g %7.4f | %7s | %s\n", first_row ? name.c_str() : "",
                  first_row ? std::to_string(frames).c_str() : "", g.name, a.max_error, a.rmse,
                  a.correlation, first_row ? absl::StrFormat("%.3f", f).c_str() : "",
                  first_row ? dance.c_str() : "");
    }
    std::fflush(stdout);
  }
  return 0;
}

double RssMb() {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("VmRSS:", 0) == 0) return std::atof(line.c_str() + 6) / 1024.0;
  }
  return -1;
}

double CpuSeconds() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return usage.ru_utime.tv_sec + usage.ru_stime.tv_sec +
         1e-6 * (usage.ru_utime.tv_usec + usage.ru_stime.tv_usec);
}

// Synthetic music: a drum-like click at 120 bpm over a chord that changes every 2 s, noise.
int RunHours(double hours) {
  PcmFormat format;
  format.sample_rate_hz = 48000;
  format.channels = 2;
  format.encoding = PcmEncoding::kS16Le;
  absl::StatusOr<std::unique_ptr<LiveFeatureExtractor>> extractor =
      LiveFeatureExtractor::Create(format);
  if (!extractor.ok()) {
    std::cerr << extractor.status() << "\n";
    return 1;
  }
  const int rate = format.sample_rate_hz;
  const int chunk = rate / 50;  // 20 ms
  std::vector<uint8_t> bytes(static_cast<size_t>(chunk) * format.bytes_per_frame());
  std::vector<float> frames;
  std::mt19937 rng(1);
  std::normal_distribution<float> noise(0.0f, 0.02f);
  const double roots[] = {220.0, 261.63, 196.0, 246.94};
  const int64_t total = static_cast<int64_t>(hours * 3600 * rate);
  const int64_t report_every = int64_t{600} * rate;
  const double start_rss = RssMb();
  const double start_cpu = CpuSeconds();
  std::printf("audio (min) | RSS (MB) | feature frames | CPU s per audio s\n");
  for (int64_t n = 0; n < total; n += chunk) {
    for (int i = 0; i < chunk; ++i) {
      const double t = static_cast<double>(n + i) / rate;
      const double root = roots[static_cast<int64_t>(t / 2.0) % 4];
      const double beat_phase = std::fmod(t, 0.5);
      double v = 0.2 * std::sin(2 * kPi * root * t) + 0.1 * std::sin(2 * kPi * root * 1.5 * t);
      v += beat_phase < 0.03 ? 0.5 * std::exp(-beat_phase * 100.0) * noise(rng) * 20 : 0.0;
      v += noise(rng);
      const int16_t s = static_cast<int16_t>(std::clamp(v, -1.0, 1.0) * 32767.0);
      for (int c = 0; c < 2; ++c) {
        bytes[(static_cast<size_t>(i) * 2 + c) * 2] = static_cast<uint8_t>(s & 0xff);
        bytes[(static_cast<size_t>(i) * 2 + c) * 2 + 1] = static_cast<uint8_t>((s >> 8) & 0xff);
      }
    }
    frames.clear();
    absl::Status pushed = (*extractor)->PushBytes(bytes, &frames);
    if (!pushed.ok()) {
      std::cerr << pushed << "\n";
      return 1;
    }
    if ((n + chunk) % report_every < chunk || n + chunk >= total) {
      const double audio_s = static_cast<double>(n + chunk) / rate;
      std::printf("%11.0f | %8.1f | %14lld | %.4f\n", audio_s / 60, RssMb(),
                  static_cast<long long>((*extractor)->frames_emitted()),
                  (CpuSeconds() - start_cpu) / audio_s);
      std::fflush(stdout);
    }
  }
  std::printf("RSS at start %.1f MB; beats %zu, bpm %.1f\n", start_rss,
              (*extractor)->beats().size(), (*extractor)->bpm());
  return 0;
}

}  // namespace
}  // namespace bailando

int main(int argc, char** argv) {
  CLI::App app{"The live front end against the offline one (docs/music-frontend.md)"};
  std::vector<std::string> files;
  std::string model_dir;
  int shift = 0;
  double warmup = 0;
  double hours = 0;
  app.add_option("files", files, "audio files");
  app.add_option("--model", model_dir, "also compare the dances of this model");
  app.add_option("--shift", shift, "the dances' window shift (0: sliding window)");
  app.add_option("--warmup", warmup, "skip this many seconds at the start of each comparison");
  app.add_option("--hours", hours, "push this many hours of synthetic audio, print RSS");
  CLI11_PARSE(app, argc, argv);
  if (hours > 0) return bailando::RunHours(hours);
  if (files.empty()) {
    std::cerr << "give audio files, or --hours\n";
    return 2;
  }
  return bailando::RunFiles(files, model_dir, shift, warmup);
}
