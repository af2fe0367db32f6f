// Rotation pops of the inverse kinematics on generated dances (docs/motion.md, "Continuity"): for
// the demo model's dances to real songs and to synthesised music, in every mode a client can ask
// for, converts the joints to local rotations the way the service streams them and reports per
// joint the largest turn of its local rotation between consecutive frames, how far the bones it
// is read from turned there, the frames that turn further than the joints allow (continuity.h),
// and the forward kinematics error (mean, p99, max).
//
// Modes: exact (the default sliding window, exact decode; the offline file), shift15 (the cyclic
// window), sampled (temperature 1, seeds 1..--seeds), low-latency (StreamingDecoder in low-latency
// mode pushed as the service pushes a non-live stream: after the first step, then every
// --chunk-codes codes) and live (low latency, one code per chunk, as a live stream that keeps up).
// The rotations are converted chunk by chunk as service/scheduling/session.cc does
// (InverseKinematics on each decoder chunk in turn).
//
//   ik_continuity --model models/demo [--seconds 60] [--synth 8] [--modes exact,live] FILE...
#include <algorithm>
#include <cstdio>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "CLI/CLI.hpp"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"
#include "core/audio/music_features.h"
#include "core/common/npy.h"
#include "core/common/smpl_skeleton.h"
#include "core/common/status_macros.h"
#include "core/corpus/music_synth.h"
#include "core/corpus/song_plan.h"
#include "core/generation/dance_model.h"
#include "core/motion/continuity.h"
#include "core/motion/kinematics.h"

namespace bailando {
namespace {

struct Song {
  std::string name;
  std::vector<float> features;  // (frames, 438)
  int64_t frames = 0;
};

// One dance as the service would send it: the joints and the frame count of each chunk.
struct Dance {
  std::vector<float> joints;
  std::vector<int64_t> chunks;
};

absl::StatusOr<Song> SongFromFile(const std::string& path, double seconds) {
  AudioLimits limits;
  ASSIGN_OR_RETURN(DecodedAudio audio, DecodeAudioFile(path, limits));
  const int64_t keep = seconds > 0 ? static_cast<int64_t>(seconds * audio.sample_rate) : -1;
  if (keep > 0 && static_cast<int64_t>(audio.samples.size()) > keep) audio.samples.resize(keep);
  ASSIGN_OR_RETURN(std::vector<float> signal,
                   ResampleLikeEssentia(audio.samples, audio.sample_rate,
                                        ProfileSampleRate(FeatureProfile::k7_5Fps)));
  ASSIGN_OR_RETURN(MusicFeatures music, ExtractFeatures(signal, FeatureProfile::k7_5Fps));
  Song song;
  song.name = path.substr(path.find_last_of('/') + 1);
  song.features.assign(music.features.begin(), music.features.end());
  song.frames = music.num_frames;
  return song;
}

absl::StatusOr<Song> SynthesisedSong(uint64_t seed, double seconds) {
  corpus::PlanOptions options;
  options.min_seconds = options.max_seconds = seconds > 0 ? seconds : 30;
  ASSIGN_OR_RETURN(corpus::SongPlan plan, corpus::PlanSong(seed, options));
  constexpr int kRate = 22050;
  ASSIGN_OR_RETURN(corpus::RenderedMusic music, corpus::RenderMusic(plan, kRate));
  std::vector<float> mono(music.frames());
  for (int64_t i = 0; i < music.frames(); ++i)
    mono[i] = 0.5f * (music.interleaved[2 * i] + music.interleaved[2 * i + 1]);
  ASSIGN_OR_RETURN(std::vector<float> signal,
                   ResampleLikeEssentia(mono, kRate, ProfileSampleRate(FeatureProfile::k7_5Fps)));
  ASSIGN_OR_RETURN(MusicFeatures features, ExtractFeatures(signal, FeatureProfile::k7_5Fps));
  Song song;
  song.name = absl::StrFormat("synth-seed%d", seed);
  song.features.assign(features.features.begin(), features.features.end());
  song.frames = features.num_frames;
  return song;
}

// The low-latency decode of `codes` pushed as the service pushes: the first chunk after the
// first step (codes 0..1), then every `chunk_codes` codes, then the rest at the end.
absl::StatusOr<Dance> StreamLowLatency(const std::shared_ptr<DanceModel>& model,
                                       const DanceCodes& codes, int64_t chunk_codes) {
  ASSIGN_OR_RETURN(std::unique_ptr<StreamingDecoder> decoder,
                   StreamingDecoder::Create(model, /*low_latency=*/true));
  Dance dance;
  const int64_t n = static_cast<int64_t>(codes.up.size());
  auto push = [&](int64_t known, bool final) -> absl::Status {
    DanceCodes prefix{{codes.up.begin(), codes.up.begin() + known},
                      {codes.down.begin(), codes.down.begin() + known}};
    ASSIGN_OR_RETURN(StreamingDecoder::Chunk chunk, decoder->Push(prefix, final));
    if (chunk.num_frames > 0) {
      dance.joints.insert(dance.joints.end(), chunk.joints.begin(), chunk.joints.end());
      dance.chunks.push_back(chunk.num_frames);
    }
    return absl::OkStatus();
  };
  for (int64_t known = std::min<int64_t>(2, n); known < n; known += chunk_codes) {
    RETURN_IF_ERROR(push(known, false));
  }
  RETURN_IF_ERROR(push(n, true));
  return dance;
}

struct Result {
  std::array<motion::JointContinuity, kNumJoints> joints{};
  motion::PositionError error;
};

absl::StatusOr<Result> Measure(const motion::RestSkeleton& skeleton, const Dance& dance) {
  motion::InverseKinematics ik(skeleton);
  motion::MotionFrames all;
  int64_t done = 0;
  for (int64_t n : dance.chunks) {
    ASSIGN_OR_RETURN(
        motion::MotionFrames part,
        ik.Convert(
            absl::MakeConstSpan(dance.joints).subspan(done * kPoseChannels, n * kPoseChannels), n));
    all.local_rotations.insert(all.local_rotations.end(), part.local_rotations.begin(),
                               part.local_rotations.end());
    all.root_positions.insert(all.root_positions.end(), part.root_positions.begin(),
                              part.root_positions.end());
    all.num_frames += n;
    done += n;
  }
  Result r;
  r.joints = motion::MeasureContinuity(all, dance.joints);
  r.error = motion::MeasurePositionError(motion::ForwardKinematics(skeleton, all), dance.joints);
  return r;
}

int Run(const std::string& model_dir, const std::vector<std::string>& files, int synth,
        double seconds, const std::vector<std::string>& modes, int seeds, int chunk_codes,
        const std::string& dump_dir) {
  absl::StatusOr<std::shared_ptr<DanceModel>> loaded = DanceModel::Load(model_dir);
  if (!loaded.ok()) {
    std::fprintf(stderr, "%s\n", loaded.status().ToString().c_str());
    return 1;
  }
  const std::shared_ptr<DanceModel> model = *loaded;
  const motion::RestSkeleton& skeleton = model->info().rest_skeleton;
  std::vector<Song> songs;
  for (const std::string& file : files) {
    absl::StatusOr<Song> song = SongFromFile(file, seconds);
    if (!song.ok()) {
      std::fprintf(stderr, "%s: %s\n", file.c_str(), song.status().ToString().c_str());
      return 1;
    }
    songs.push_back(*std::move(song));
  }
  for (int s = 1; s <= synth; ++s) {
    absl::StatusOr<Song> song = SynthesisedSong(static_cast<uint64_t>(s), seconds);
    if (!song.ok()) {
      std::fprintf(stderr, "synth %d: %s\n", s, song.status().ToString().c_str());
      return 1;
    }
    songs.push_back(*std::move(song));
  }

  // Per mode: the largest turn per joint over every dance, and whether its bones jumped there.
  std::map<std::string, std::array<motion::JointContinuity, kNumJoints>> worst;
  std::map<std::string, std::vector<double>> p99s;
  for (const Song& song : songs) {
    for (const std::string& mode : modes) {
      std::vector<std::pair<std::string, SessionOptions>> runs;
      if (mode == "sampled") {
        for (int seed = 1; seed <= seeds; ++seed) {
          SessionOptions options;
          options.sampling.temperature = 1.0;
          options.sampling.seed = static_cast<uint64_t>(seed);
          runs.emplace_back(absl::StrFormat("sampled-seed%d", seed), options);
        }
      } else {
        SessionOptions options;
        if (mode == "shift15") options.shift = 15;
        runs.emplace_back(mode, options);
      }
      for (const auto& [label, options] : runs) {
        absl::StatusOr<DanceCodes> codes = model->Generate(song.features, song.frames, options);
        if (!codes.ok()) {
          std::fprintf(stderr, "%s\n", codes.status().ToString().c_str());
          return 1;
        }
        absl::StatusOr<Dance> dance;
        if (mode == "low-latency" || mode == "live") {
          dance = StreamLowLatency(model, *codes, mode == "live" ? 1 : chunk_codes);
        } else {
          absl::StatusOr<std::vector<float>> joints = model->DecodeJoints(*codes);
          if (joints.ok()) {
            dance = Dance{*std::move(joints), {}};
            dance->chunks.push_back(static_cast<int64_t>(dance->joints.size()) / kPoseChannels);
          } else {
            dance = joints.status();
          }
        }
        if (!dance.ok()) {
          std::fprintf(stderr, "%s\n", dance.status().ToString().c_str());
          return 1;
        }
        absl::StatusOr<Result> result = Measure(skeleton, *dance);
        if (!result.ok()) {
          std::fprintf(stderr, "%s %s: %s\n", song.name.c_str(), label.c_str(),
                       result.status().ToString().c_str());
          return 1;
        }
        int top = 0;
        double without_jump = 0, excess = 0;
        int64_t beyond = 0;
        for (int j = 0; j < kNumJoints; ++j) {
          const motion::JointContinuity& c = result->joints[j];
          if (c.max_turn_degrees > result->joints[top].max_turn_degrees) top = j;
          without_jump = std::max(without_jump, c.max_turn_without_jump);
          excess = std::max(excess, c.max_excess_degrees);
          beyond += c.frames_beyond_allowance;
        }
        const motion::JointContinuity& t = result->joints[top];
        std::printf(
            "%-26s %-14s frames %5zu  FK mean %5.2f p99 %6.2f max %6.2f mm  largest turn %5.1f deg "
            "(%s, frame %lld, bones turned %5.1f)  without a jump %5.1f  beyond allowance %lld "
            "(by up to %5.1f)\n",
            song.name.c_str(), label.c_str(), dance->joints.size() / kPoseChannels,
            result->error.mean_mm, result->error.p99_mm, result->error.max_mm, t.max_turn_degrees,
            kSmplJointNames[top], static_cast<long long>(t.max_turn_frame), t.bone_turn_at_max,
            without_jump, static_cast<long long>(beyond), excess);
        std::fflush(stdout);
        if (!dump_dir.empty() && beyond > 0) {
          const std::string path =
              absl::StrFormat("%s/%s.%s.joints.npy", dump_dir, song.name, label);
          const int64_t frames = static_cast<int64_t>(dance->joints.size()) / kPoseChannels;
          absl::Status written = WriteNpy(path, MakeNpy(dance->joints, {frames, kNumJoints, 3}));
          if (!written.ok()) std::fprintf(stderr, "%s\n", written.ToString().c_str());
        }
        auto& w = worst[mode];
        for (int j = 0; j < kNumJoints; ++j) {
          const motion::JointContinuity& c = result->joints[j];
          if (c.max_turn_degrees > w[j].max_turn_degrees) {
            w[j].max_turn_degrees = c.max_turn_degrees;
            w[j].bone_turn_at_max = c.bone_turn_at_max;
          }
          w[j].max_turn_without_jump =
              std::max(w[j].max_turn_without_jump, c.max_turn_without_jump);
          w[j].max_excess_degrees = std::max(w[j].max_excess_degrees, c.max_excess_degrees);
          w[j].frames_beyond_allowance += c.frames_beyond_allowance;
        }
        p99s[mode].push_back(result->error.p99_mm);
      }
    }
  }

  // The table docs/motion.md quotes: per joint and mode, over every dance, the largest turn
  // (degrees per frame) and the largest in frames whose bones did not jump; then the frames that
  // break the rule (continuity.h) and the worst dance's FK error.
  std::printf(
      "\nlargest turn per joint (deg/frame) over %zu songs: any frame / frames whose "
      "bones turned <= %.0f deg\n| joint |",
      songs.size(), motion::kJumpDegrees);
  for (const std::string& mode : modes) std::printf(" %s |", mode.c_str());
  std::printf("\n|---|");
  for (size_t m = 0; m < modes.size(); ++m) std::printf("---|");
  std::printf("\n");
  for (int j = 0; j < kNumJoints; ++j) {
    std::printf("| %s |", kSmplJointNames[j]);
    for (const std::string& mode : modes) {
      const motion::JointContinuity& c = worst[mode][j];
      std::printf(" %.1f / %.1f |", c.max_turn_degrees, c.max_turn_without_jump);
    }
    std::printf("\n");
  }
  std::printf("| frames beyond the allowance |");
  for (const std::string& mode : modes) {
    int64_t beyond = 0;
    for (const auto& c : worst[mode]) beyond += c.frames_beyond_allowance;
    std::printf(" %lld |", static_cast<long long>(beyond));
  }
  std::printf("\n| FK p99, worst dance (mm) |");
  for (const std::string& mode : modes) {
    std::printf(" %.1f |", *std::max_element(p99s[mode].begin(), p99s[mode].end()));
  }
  std::printf("\n");
  return 0;
}

}  // namespace
}  // namespace bailando

int main(int argc, char** argv) {
  CLI::App app{"Rotation pops of the inverse kinematics on generated dances (docs/motion.md)"};
  std::vector<std::string> files;
  std::string model_dir = "models/demo", modes = "exact,shift15,low-latency,live,sampled", dump;
  int synth = 0, seeds = 3, chunk_codes = 16;
  double seconds = 0;
  app.add_option("files", files, "audio files (any format the front end decodes)");
  app.add_option("--model", model_dir, "model directory");
  app.add_option("--synth", synth, "also this many synthesised songs (seeds 1..N)");
  app.add_option("--seconds", seconds, "use the first this many seconds of each song (0: all)");
  app.add_option("--modes", modes, "comma-separated: exact, shift15, low-latency, live, sampled");
  app.add_option("--seeds", seeds, "sampled mode: seeds 1..N at temperature 1");
  app.add_option("--chunk-codes", chunk_codes,
                 "low-latency mode: codes per chunk after the first (the server's "
                 "min_codes_per_chunk)");
  app.add_option("--dump", dump, "write the joints of every dance that breaks the rule here");
  CLI11_PARSE(app, argc, argv);
  if (files.empty() && synth == 0) {
    std::fprintf(stderr, "give audio files or --synth N\n");
    return 2;
  }
  return bailando::Run(model_dir, files, synth, seconds, absl::StrSplit(modes, ','), seeds,
                       std::max(1, chunk_codes), dump);
}
