// Clip and corpus generation: plan -> audio file + dance.npy + clip.json, features, index.json.
#include "core/corpus/corpus_writer.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <mutex>

#include <nlohmann/json.hpp>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/common/file_io.h"
#include "core/common/npy.h"
#include "core/common/parallel_for.h"
#include "core/common/status_macros.h"
#include "core/corpus/choreography.h"
#include "core/corpus/corpus_features.h"
#include "core/corpus/music_synth.h"
#include "core/corpus/random.h"
#include "core/corpus/skeleton.h"

namespace bailando::corpus {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// Split tags mixed into the clip seeds (in kCorpusSplits order), so no two splits share a seed.
constexpr uint64_t kSplitSeedTags[] = {1, 3, 2};  // train, validation, heldout

struct EncodingChoice {
  AudioEncoding encoding;
  int sample_rate;
};

// Mostly FLAC 16-bit at 44.1 kHz; some 48 kHz WAV, 24-bit FLAC and float WAV.
EncodingChoice ChooseEncoding(uint64_t clip_seed, const std::optional<AudioEncoding>& forced) {
  auto rate_of = [](AudioEncoding e) {
    return e == AudioEncoding::kWavPcm16 || e == AudioEncoding::kFlac24 ? 48000 : 44100;
  };
  if (forced) return {*forced, rate_of(*forced)};
  Random rng(DeriveSeed(clip_seed, {0xA0D10}));
  static const AudioEncoding kChoices[] = {AudioEncoding::kFlac16, AudioEncoding::kWavPcm16,
                                           AudioEncoding::kFlac24, AudioEncoding::kWavFloat};
  const AudioEncoding e = kChoices[rng.WeightedIndex({0.55, 0.2, 0.1, 0.15})];
  return {e, rate_of(e)};
}

json ClipMetadataJson(const ClipSpec& spec, const SongPlan& plan, const RenderedMusic& music,
                      const Dance& dance) {
  static const char* kKeyNames[12] = {"C",  "C#", "D",  "Eb", "E",  "F",
                                      "F#", "G",  "Ab", "A",  "Bb", "B"};
  json beats_seconds = json::array(), beats_frames = json::array(), downbeats = json::array(),
       bars = json::array(), energy = json::array();
  for (int b = 0; b < plan.num_beats(); ++b) {
    beats_seconds.push_back(plan.BeatTime(b));
    beats_frames.push_back(std::llround(plan.BeatTime(b) * kDanceFps));
    downbeats.push_back(plan.IsDownbeat(b));
    bars.push_back(plan.BarOfBeat(b));
    energy.push_back(std::round(plan.EnergyAtBeat(b) * 1000) / 1000);
  }
  json sections = json::array();
  for (const Section& s : plan.sections) {
    sections.push_back({{"kind", SectionKindName(s.kind)},
                        {"first_bar", s.first_bar},
                        {"num_bars", s.num_bars},
                        {"start_seconds", plan.BeatTime(s.first_bar * plan.beats_per_bar)},
                        {"energy", std::round(s.energy * 1000) / 1000}});
  }
  json chords = json::array();
  for (const Chord& c : plan.chord_per_bar) chords.push_back(c.Name());
  json phrases = json::array();
  for (const PhrasePlan& p : dance.phrases) {
    phrases.push_back({{"first_beat", p.first_beat},
                       {"num_beats", p.num_beats},
                       {"lower", LowerMoveName(p.lower)},
                       {"upper", UpperMoveName(p.upper)},
                       {"mirror", p.mirror},
                       {"variant", p.variant}});
  }
  return json{
      {"id", spec.id},
      {"split", spec.split},
      {"seed", spec.seed},
      {"generator_version", kGeneratorVersion},
      {"bpm", plan.bpm},
      {"meter", plan.meter()},
      {"beats_per_bar", plan.beats_per_bar},
      {"key", absl::StrCat(kKeyNames[plan.key_root], plan.minor ? " minor" : " major")},
      {"duration_seconds", plan.duration_seconds()},
      {"num_dance_frames", plan.num_dance_frames()},
      {"num_music_frames", plan.num_music_frames},
      {"first_beat_seconds", plan.first_beat_seconds},
      {"beats",
       {{"seconds", beats_seconds},
        {"frames60", beats_frames},
        {"downbeat", downbeats},
        {"bar", bars},
        {"energy", energy}}},
      {"sections", sections},
      {"chords_per_bar", chords},
      {"music_style", music.style.Describe()},
      {"dance",
       {{"amplitude_scale", dance.style.amplitude_scale},
        {"ease_sharpness", dance.style.ease_sharpness},
        {"phrases", phrases}}},
  };
}

// Deletes an existing corpus before it is replaced: its index first (so a failed run never leaves
// an index describing half-rewritten clips), then the clip folders that index listed. Nothing
// else in the directory is touched.
absl::Status RemoveCorpus(const std::string& corpus_dir) {
  absl::StatusOr<CorpusIndex> old = ReadCorpusIndex(corpus_dir);
  std::error_code error;
  fs::remove(absl::StrCat(corpus_dir, "/", kIndexFile), error);
  if (error) {
    return absl::UnavailableError(absl::StrCat("cannot remove the old ", kIndexFile, " in ",
                                               corpus_dir, ": ", error.message()));
  }
  if (!old.ok()) return absl::OkStatus();  // unreadable: its clips cannot be told from other files
  for (const ClipRecord& clip : old->clips) {
    fs::remove_all(ClipDir(corpus_dir, clip), error);
    if (error) {
      return absl::UnavailableError(
          absl::StrCat("cannot remove ", ClipDir(corpus_dir, clip), ": ", error.message()));
    }
  }
  return absl::OkStatus();
}

}  // namespace

std::vector<std::pair<double, double>> TrainTempoBands() {
  return {{80, 96}, {100, 124}, {128, 148}, {152, 160}};
}
std::vector<std::pair<double, double>> HeldoutTempoBands() {
  return {{96, 100}, {124, 128}, {148, 152}};
}

absl::StatusOr<ClipRecord> GenerateClip(const ClipSpec& spec, const std::string& clip_dir) {
  ASSIGN_OR_RETURN(SongPlan plan, PlanSong(spec.seed, spec.plan));
  const EncodingChoice encoding = ChooseEncoding(spec.seed, spec.encoding);
  ASSIGN_OR_RETURN(RenderedMusic music, RenderMusic(plan, encoding.sample_rate));
  ASSIGN_OR_RETURN(Dance dance, Choreograph(plan));

  std::error_code error;
  fs::create_directories(clip_dir, error);
  if (error)
    return absl::UnavailableError(absl::StrCat("cannot create ", clip_dir, ": ", error.message()));

  ClipRecord record;
  record.id = spec.id;
  record.split = spec.split;
  record.seed = spec.seed;
  record.bpm = plan.bpm;
  record.beats_per_bar = plan.beats_per_bar;
  record.duration_seconds = plan.duration_seconds();
  record.num_dance_frames = plan.num_dance_frames();
  record.num_music_frames = plan.num_music_frames;
  record.num_beats = plan.num_beats();
  record.audio_file = absl::StrCat("music.", AudioEncodingExtension(encoding.encoding));
  record.audio_encoding = AudioEncodingName(encoding.encoding);
  record.sample_rate = encoding.sample_rate;
  record.channels = 2;

  RETURN_IF_ERROR(WriteAudioFile(absl::StrCat(clip_dir, "/", record.audio_file), music.interleaved,
                                 2, music.sample_rate, encoding.encoding));
  RETURN_IF_ERROR(
      WriteNpy(absl::StrCat(clip_dir, "/", kDanceFile),
               MakeNpy(absl::MakeConstSpan(dance.positions), {dance.num_frames, kNumJoints, 3})));
  RETURN_IF_ERROR(WriteFileAtomically(absl::StrCat(clip_dir, "/", kClipMetadataFile),
                                      ClipMetadataJson(spec, plan, music, dance).dump(1) + "\n"));
  return record;
}

absl::Status ValidateCorpusOptions(const CorpusOptions& options) {
  if (options.out_dir.empty()) return absl::InvalidArgumentError("no output directory given");
  const int counts[] = {options.num_train_clips, options.num_validation_clips,
                        options.num_heldout_clips};
  if (*std::min_element(std::begin(counts), std::end(counts)) < 0 ||
      *std::max_element(std::begin(counts), std::end(counts)) > 100000 ||
      counts[0] + counts[1] + counts[2] < 1) {
    return absl::InvalidArgumentError(
        absl::StrCat("clip counts (", counts[0], " train, ", counts[1], " validation, ", counts[2],
                     " held out) must be >= 0, <= 100000 and not all 0"));
  }
  if (options.threads < 1 || options.threads > 256) {
    return absl::InvalidArgumentError(
        absl::StrCat("threads must be within 1..256, got ", options.threads));
  }
  PlanOptions plan;
  plan.min_seconds = options.min_seconds;
  plan.max_seconds = options.max_seconds;
  plan.three_four_probability = options.three_four_probability;
  return ValidatePlanOptions(plan);
}

std::vector<ClipSpec> CorpusClipSpecs(const CorpusOptions& options) {
  std::vector<ClipSpec> specs;
  const int counts[] = {options.num_train_clips, options.num_validation_clips,
                        options.num_heldout_clips};
  for (int split = 0; split < 3; ++split) {
    const bool train = split == 0;
    for (int i = 0; i < counts[split]; ++i) {
      ClipSpec spec;
      spec.split = kCorpusSplits[split];
      spec.id = absl::StrFormat("%s_%04d", spec.split, i);
      // 53 bits, so that every JSON reader (many parse numbers as doubles) gets the seed exactly.
      spec.seed = DeriveSeed(options.seed, {kSplitSeedTags[split], static_cast<uint64_t>(i)}) >> 11;
      spec.plan.min_seconds = options.min_seconds;
      spec.plan.max_seconds = options.max_seconds;
      spec.plan.three_four_probability = options.three_four_probability;
      spec.plan.bpm_bands = train ? TrainTempoBands() : HeldoutTempoBands();
      spec.encoding = options.encoding;
      specs.push_back(spec);
    }
  }
  return specs;
}

absl::StatusOr<CorpusIndex> GenerateCorpus(const CorpusOptions& options,
                                           const CorpusProgress& progress) {
  RETURN_IF_ERROR(ValidateCorpusOptions(options));
  const std::string index_path = absl::StrCat(options.out_dir, "/", kIndexFile);
  if (fs::exists(index_path)) {
    if (!options.overwrite) {
      return absl::AlreadyExistsError(absl::StrCat(options.out_dir, " already holds a corpus (",
                                                   kIndexFile,
                                                   "); choose another directory or overwrite it"));
    }
    RETURN_IF_ERROR(RemoveCorpus(options.out_dir));
  }
  std::error_code error;
  fs::create_directories(options.out_dir, error);
  if (error)
    return absl::UnavailableError(
        absl::StrCat("cannot create ", options.out_dir, ": ", error.message()));

  const std::vector<ClipSpec> specs = CorpusClipSpecs(options);
  std::vector<ClipRecord> records(specs.size());
  std::mutex mutex;
  absl::Status first_error;
  int done = 0;
  const auto job = [&](int i) {
    {
      std::lock_guard<std::mutex> lock(mutex);
      if (!first_error.ok()) return;  // stop early after a failure
    }
    ClipTiming timing;
    const auto start = std::chrono::steady_clock::now();
    const std::string clip_dir = absl::StrCat(options.out_dir, "/", specs[i].id);
    absl::StatusOr<ClipRecord> record = GenerateClip(specs[i], clip_dir);
    const auto generated = std::chrono::steady_clock::now();
    timing.synth_seconds = std::chrono::duration<double>(generated - start).count();
    absl::Status status = record.status();
    if (status.ok() && options.compute_features) {
      status = ComputeClipFeatures(clip_dir, &*record);
      timing.features_seconds =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - generated).count();
    }
    std::lock_guard<std::mutex> lock(mutex);
    if (!status.ok()) {
      if (first_error.ok()) first_error = status;
      return;
    }
    records[i] = *record;
    ++done;
    if (progress) progress(records[i], timing, done, static_cast<int>(specs.size()));
  };
  ParallelFor(0, static_cast<int>(specs.size()), options.threads, 1,
              [&](int64_t begin, int64_t end) {
                for (int64_t i = begin; i < end; ++i) job(static_cast<int>(i));
              });
  RETURN_IF_ERROR(first_error);

  CorpusIndex index;
  index.corpus_seed = options.seed;
  index.min_seconds = options.min_seconds;
  index.max_seconds = options.max_seconds;
  for (const char* name : kSmplJointNames) index.joint_names.emplace_back(name);
  index.joint_parents.assign(kSmplParents.begin(), kSmplParents.end());
  index.features_front_end = options.compute_features ? kFeatureFrontEndName : "";
  index.clips = std::move(records);
  RETURN_IF_ERROR(WriteCorpusIndex(options.out_dir, index));
  return index;
}

}  // namespace bailando::corpus
