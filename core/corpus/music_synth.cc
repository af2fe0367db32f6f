// The arranger: turns bars, beats and section energy into drum hits and notes for the voices.
#include "core/corpus/music_synth.h"

#include <algorithm>
#include <cmath>

#include "absl/strings/str_cat.h"
#include "core/corpus/random.h"

namespace bailando::corpus {
namespace {

constexpr int kStepsPerBeat = 4;  // the drum grid is in 16ths

// Kick patterns, one character per 16th ('x' = hit), for one bar of 4/4 and of 3/4.
const std::vector<std::string>& KickPatterns(int beats_per_bar) {
  static const std::vector<std::string> four = {
      "x...x...x...x...",  // four on the floor
      "x.......x.x.....",  // rock
      "x..x....x.x.....", "x.....x...x.....", "x...x...x...x.x.",
  };
  static const std::vector<std::string> three = {
      "x...........",  // waltz: kick on one
      "x.......x...",
      "x.....x.....",
  };
  return beats_per_bar == 3 ? three : four;
}

enum class Tier { kLow, kMid, kHigh };
Tier TierOf(double energy) {
  return energy < 0.4 ? Tier::kLow : (energy < 0.75 ? Tier::kMid : Tier::kHigh);
}

std::vector<int> ScalePitchClasses(const SongPlan& plan) {
  static const int kMajor[7] = {0, 2, 4, 5, 7, 9, 11};
  static const int kMinor[7] = {0, 2, 3, 5, 7, 8, 10};
  std::vector<int> pcs;
  for (int i = 0; i < 7; ++i)
    pcs.push_back((plan.key_root + (plan.minor ? kMinor[i] : kMajor[i])) % 12);
  return pcs;
}

// The MIDI note of pitch class pc closest to `near`.
int NearestNote(int pc, double near) {
  int best = pc;
  for (int n = pc; n < 128; n += 12) {
    if (std::abs(n - near) < std::abs(best - near)) best = n;
  }
  return best;
}

// Close voicing of the chord inside [low, low + 12), then shifted to stay near the previous
// voicing.
std::vector<int> VoiceChord(const Chord& chord, const std::vector<int>& previous) {
  double centre = 61;
  if (!previous.empty()) {
    centre = 0;
    for (int n : previous) centre += n;
    centre /= previous.size();
  }
  std::vector<int> notes;
  for (int pc : chord.PitchClasses())
    notes.push_back(NearestNote(pc, std::clamp(centre, 55.0, 67.0)));
  std::sort(notes.begin(), notes.end());
  return notes;
}

Patch DrawBassPatch(Random& rng) {
  Patch p;
  const int kind = rng.UniformInt(0, 2);
  p.waveform = kind == 0 ? Waveform::kSaw : (kind == 1 ? Waveform::kSquare : Waveform::kSine);
  p.attack_s = 0.004;
  p.decay_s = rng.Uniform(0.12, 0.3);
  p.sustain_level = rng.Uniform(0.5, 0.8);
  p.release_s = 0.05;
  p.cutoff_hz = rng.Uniform(250, 700);
  p.cutoff_envelope_octaves = rng.Uniform(0.5, 2.0);
  p.resonance_q = rng.Uniform(0.7, 2.0);
  p.gain = p.waveform == Waveform::kSine ? 0.7 : 0.5;
  return p;
}

Patch DrawChordPatch(Random& rng, bool stabs) {
  Patch p;
  if (stabs) {
    const int kind = rng.UniformInt(0, 2);
    p.waveform = kind == 0 ? Waveform::kPluck : (kind == 1 ? Waveform::kFmKeys : Waveform::kSaw);
    p.attack_s = 0.002;
    p.decay_s = rng.Uniform(0.25, 0.6);
    p.sustain_level = 0.2;
    p.release_s = 0.08;
    p.fm_ratio = 1.0;
    p.fm_index = rng.Uniform(1.0, 3.0);
    p.cutoff_hz = rng.Uniform(1500, 3500);
    p.gain = 0.22;
  } else {
    const int kind = rng.UniformInt(0, 2);
    p.waveform = kind == 0 ? Waveform::kSaw : (kind == 1 ? Waveform::kOrgan : Waveform::kTriangle);
    p.unison = p.waveform == Waveform::kSaw ? 2 : 1;
    p.detune_cents = rng.Uniform(6, 18);
    p.attack_s = rng.Uniform(0.05, 0.3);
    p.decay_s = 0.8;
    p.sustain_level = 0.8;
    p.release_s = rng.Uniform(0.2, 0.5);
    p.cutoff_hz = rng.Uniform(800, 2500);
    p.cutoff_envelope_octaves = 0.3;
    p.gain = 0.16;
  }
  return p;
}

Patch DrawLeadPatch(Random& rng) {
  Patch p;
  const int kind = rng.UniformInt(0, 3);
  p.waveform = kind == 0   ? Waveform::kSquare
               : kind == 1 ? Waveform::kFmKeys
               : kind == 2 ? Waveform::kTriangle
                           : Waveform::kPluck;
  p.attack_s = 0.006;
  p.decay_s = rng.Uniform(0.2, 0.5);
  p.sustain_level = 0.6;
  p.release_s = 0.08;
  p.cutoff_hz = rng.Uniform(1800, 4000);
  p.vibrato_cents = rng.Uniform(0, 15);
  p.vibrato_hz = rng.Uniform(4.5, 6.5);
  p.fm_ratio = rng.Bernoulli(0.5) ? 2.0 : 3.0;
  p.fm_index = rng.Uniform(0.8, 2.5);
  p.gain = 0.25;
  return p;
}

MusicStyle DrawStyle(Random& rng, const SongPlan& plan) {
  const int beats_per_bar = plan.beats_per_bar;
  MusicStyle style;
  style.kit = DrawDrumKit(rng, plan.key_root);
  style.bass = DrawBassPatch(rng);
  style.chord_stabs = rng.Bernoulli(0.5);
  style.chords = DrawChordPatch(rng, style.chord_stabs);
  style.lead = DrawLeadPatch(rng);
  style.swing = rng.Bernoulli(0.3) ? rng.Uniform(0.05, 0.25) : 0.0;
  const int patterns = static_cast<int>(KickPatterns(beats_per_bar).size());
  style.verse_kick_pattern = rng.UniformInt(0, patterns - 1);
  style.chorus_kick_pattern = rng.UniformInt(0, patterns - 1);
  return style;
}

// A melody motif of two bars: onsets on the 8th grid, each with a step on the scale relative to
// the chord's root (0 = root, 2 = third, 4 = fifth in scale steps) and a length in 8ths.
struct MotifNote {
  int eighth;
  int scale_step;
  int length_eighths;
};
std::vector<MotifNote> DrawMotif(Random& rng, int beats_per_bar, double density) {
  std::vector<MotifNote> motif;
  const int eighths = 2 * beats_per_bar * 2;
  int step = 2 * rng.UniformInt(0, 2);
  for (int e = 0; e < eighths;) {
    const bool strong = e % 2 == 0;
    if (rng.Bernoulli(strong ? density : density * 0.5)) {
      const int length = rng.Bernoulli(0.4) ? 2 : 1;
      // Strong 8ths land on chord tones (even scale steps), weak ones move by a step.
      if (strong) {
        step = 2 * std::clamp(step / 2 + rng.UniformInt(-1, 1), 0, 3);
      } else {
        step = std::clamp(step + (rng.Bernoulli(0.5) ? 1 : -1), -1, 7);
      }
      motif.push_back(MotifNote{e, step, length});
      e += length;
    } else {
      ++e;
    }
  }
  return motif;
}

// Everything the arranger needs while walking through the bars.
class Arranger {
 public:
  Arranger(const SongPlan& plan, const MusicStyle& style, StereoBuffer& bus, StereoBuffer& lead_bus,
           Random& rng)
      : plan_(plan),
        style_(style),
        bus_(bus),
        lead_bus_(lead_bus),
        rng_(rng),
        scale_(ScalePitchClasses(plan)) {
    verse_motif_ = DrawMotif(rng_, plan.beats_per_bar, 0.45);
    chorus_motif_ = DrawMotif(rng_, plan.beats_per_bar, 0.7);
  }

  void Run() {
    std::vector<int> voicing;
    for (int bar = 0; bar < plan_.num_bars(); ++bar) {
      const int section_index = plan_.SectionOfBar(bar);
      const Section& section = plan_.sections[section_index];
      voicing = VoiceChord(plan_.chord_per_bar[bar], voicing);
      Drums(bar, section, section_index);
      Bass(bar, section);
      Chords(bar, voicing);
      Melody(bar, section);
    }
  }

 private:
  double StepTime(int bar, int step) const {
    const int beat = bar * plan_.beats_per_bar + step / kStepsPerBeat;
    const double sixteenth = plan_.beat_seconds() / kStepsPerBeat;
    const double swing = (step % 2 == 1) ? style_.swing * sixteenth : 0.0;
    return plan_.BeatTime(beat) + (step % kStepsPerBeat) * sixteenth + swing;
  }
  double EnergyAt(int bar, int step) const {
    return plan_.EnergyAtBeat(bar * plan_.beats_per_bar + step / kStepsPerBeat);
  }
  double Humanise(double velocity) {
    return std::clamp(velocity * rng_.Uniform(0.9, 1.05), 0.0, 1.0);
  }
  bool LastBarOfSection(int bar, const Section& s) const {
    return bar == s.first_bar + s.num_bars - 1;
  }

  void Drums(int bar, const Section& section, int section_index) {
    const int steps = plan_.beats_per_bar * kStepsPerBeat;
    const bool chorus_like = section.kind == SectionKind::kChorus;
    const std::string& kick = KickPatterns(
        plan_.beats_per_bar)[chorus_like ? style_.chorus_kick_pattern : style_.verse_kick_pattern];
    const bool next_is_louder = section_index + 1 < static_cast<int>(plan_.sections.size()) &&
                                plan_.sections[section_index + 1].energy > section.energy + 0.15;
    const bool fill =
        LastBarOfSection(bar, section) && next_is_louder && section.kind != SectionKind::kIntro;
    // A fill takes the last beat of the bar (the last two beats in a build).
    const int fill_start = steps - kStepsPerBeat * (section.kind == SectionKind::kBuild ? 2 : 1);
    if (bar == section.first_bar &&
        (chorus_like || (section.kind == SectionKind::kVerse && section_index > 1))) {
      RenderCrash(style_.kit, StepTime(bar, 0), Humanise(0.8), 0.3, bus_, rng_);
    }
    for (int step = 0; step < steps; ++step) {
      const double energy = EnergyAt(bar, step);
      const Tier tier = TierOf(energy);
      const double t = StepTime(bar, step);
      const bool on_beat = step % kStepsPerBeat == 0;
      const int beat_in_bar = step / kStepsPerBeat;
      if (fill && step >= fill_start) {
        // 16th snare and toms, rising in level towards the next section.
        const double rise =
            0.5 + 0.5 * (step - fill_start) / static_cast<double>(steps - fill_start);
        if (step % 2 == 0 && rng_.Bernoulli(0.5)) {
          RenderTom(style_.kit, rng_.UniformInt(0, 2), t, Humanise(rise), rng_.Uniform(-0.4, 0.4),
                    bus_);
        } else {
          RenderSnare(style_.kit, t, Humanise(0.7 * rise), 0.1, bus_, rng_);
        }
        if (on_beat) RenderKick(style_.kit, t, Humanise(0.9), bus_);
        continue;
      }
      if (section.kind == SectionKind::kBuild) {
        // Quarter kicks and a snare roll doubling its rate halfway through.
        const int beat =
            bar * plan_.beats_per_bar + beat_in_bar - section.first_bar * plan_.beats_per_bar;
        const int beats = section.num_bars * plan_.beats_per_bar;
        const int every = beat < beats / 2 ? 2 : 1;
        if (on_beat) RenderKick(style_.kit, t, Humanise(0.85), bus_);
        if (step % every == 0)
          RenderSnare(style_.kit, t, Humanise(0.3 + 0.4 * energy), 0.1, bus_, rng_);
        continue;
      }
      // Kick: the pattern from the mid tier up; only the downbeat in quiet sections (none in a
      // break).
      if (tier == Tier::kLow) {
        if (step == 0 && section.kind != SectionKind::kBreak)
          RenderKick(style_.kit, t, Humanise(0.7), bus_);
      } else if (kick[step] == 'x') {
        RenderKick(style_.kit, t, Humanise(on_beat ? 0.95 : 0.8), bus_);
      }
      // Backbeat: beats 2 and 4 in 4/4, beats 2 and 3 (softer) in 3/4.
      if (tier != Tier::kLow && on_beat && beat_in_bar > 0) {
        const bool backbeat = plan_.beats_per_bar == 3 || beat_in_bar % 2 == 1;
        if (backbeat) {
          RenderSnare(style_.kit, t, Humanise(plan_.beats_per_bar == 3 ? 0.55 : 0.8), 0.1, bus_,
                      rng_);
        }
      }
      // Hats: quarters when quiet, 8ths in the middle, 16ths (with open hats on the off-beats) when
      // loud.
      const int hat_every = tier == Tier::kLow ? 4 : (tier == Tier::kMid ? 2 : 1);
      if (step % hat_every == 0 &&
          !(tier == Tier::kLow && section.kind == SectionKind::kIntro && bar % 2 == 0)) {
        const bool open = tier == Tier::kHigh && step % kStepsPerBeat == 2;
        const double accent = on_beat ? 1.0 : (step % 2 == 0 ? 0.75 : 0.5);
        RenderHat(style_.kit, t, Humanise((0.35 + 0.5 * energy) * accent), open, -0.3, bus_, rng_);
      }
    }
  }

  void Bass(int bar, const Section& section) {
    if (section.kind == SectionKind::kIntro && section.energy < 0.2) return;
    const Chord& chord = plan_.chord_per_bar[bar];
    const int root = NearestNote(chord.root_pitch_class, 40);
    const int fifth = NearestNote((chord.root_pitch_class + 7) % 12, 45);
    const int steps = plan_.beats_per_bar * kStepsPerBeat;
    const double sixteenth = plan_.beat_seconds() / kStepsPerBeat;
    for (int step = 0; step < steps; step += 2) {
      const double energy = EnergyAt(bar, step);
      const Tier tier = TierOf(energy);
      const bool on_beat = step % kStepsPerBeat == 0;
      int length_steps = 0;
      int note = root;
      if (tier == Tier::kLow) {
        if (step == 0) length_steps = steps;  // one long note a bar
      } else if (tier == Tier::kMid) {
        if (on_beat && (step / kStepsPerBeat) % 2 == 0) length_steps = 3;
        if (step == steps - 2 && rng_.Bernoulli(0.5)) {
          length_steps = 2;
          note = fifth;  // a pickup into the next bar
        }
      } else {
        length_steps = 2;  // driving 8ths with octave jumps on the off-beats
        if (!on_beat) note = rng_.Bernoulli(0.5) ? root + 12 : fifth;
      }
      if (length_steps == 0) continue;
      NoteEvent n;
      n.start_s = StepTime(bar, step);
      n.duration_s = length_steps * sixteenth * 0.9;
      n.midi_note = note;
      n.velocity = Humanise(0.6 + 0.35 * energy);
      n.brightness = energy;
      RenderNote(style_.bass, n, bus_, rng_);
    }
  }

  void Chords(int bar, const std::vector<int>& voicing) {
    const int steps = plan_.beats_per_bar * kStepsPerBeat;
    const double sixteenth = plan_.beat_seconds() / kStepsPerBeat;
    const double energy = EnergyAt(bar, 0);
    std::vector<std::pair<int, int>> hits;  // (step, length in steps)
    if (!style_.chord_stabs || TierOf(energy) == Tier::kLow) {
      hits.push_back({0, steps});
    } else if (TierOf(energy) == Tier::kMid) {
      for (int beat = 0; beat < plan_.beats_per_bar; ++beat)
        hits.push_back({beat * kStepsPerBeat, 2});
    } else {
      for (int step = 0; step < steps; step += 2) {
        if (step % kStepsPerBeat != 0 || rng_.Bernoulli(0.5)) hits.push_back({step, 1});
      }
    }
    for (const auto& [step, length] : hits) {
      for (size_t v = 0; v < voicing.size(); ++v) {
        NoteEvent n;
        n.start_s = StepTime(bar, step);
        n.duration_s = length * sixteenth * 0.95;
        n.midi_note = voicing[v];
        n.velocity = Humanise(0.5 + 0.4 * energy);
        n.pan = voicing.size() > 1 ? -0.5 + static_cast<double>(v) / (voicing.size() - 1) : 0.0;
        n.brightness = 0.25 + 0.75 * energy;
        RenderNote(style_.chords, n, bus_, rng_);
      }
    }
  }

  void Melody(int bar, const Section& section) {
    const bool verse = section.kind == SectionKind::kVerse || section.kind == SectionKind::kOutro;
    const bool chorus = section.kind == SectionKind::kChorus;
    if (!verse && !chorus) return;
    const std::vector<MotifNote>& motif = chorus ? chorus_motif_ : verse_motif_;
    const int eighths_per_bar = plan_.beats_per_bar * 2;
    const int half = (bar - section.first_bar) % 2;  // which bar of the two-bar motif
    const Chord& chord = plan_.chord_per_bar[bar];
    // Scale degree of the chord's root, so motif steps are counted from the chord.
    int root_degree = 0;
    for (int i = 0; i < 7; ++i) {
      if (scale_[i] == chord.root_pitch_class) root_degree = i;
    }
    const double eighth_s = plan_.beat_seconds() / 2;
    for (const MotifNote& m : motif) {
      if (m.eighth / eighths_per_bar != half) continue;
      const int eighth = m.eighth % eighths_per_bar;
      const int degree = root_degree + m.scale_step;
      const int pc = scale_[((degree % 7) + 7) % 7];
      const double energy = EnergyAt(bar, eighth * 2);
      NoteEvent n;
      n.start_s = StepTime(bar, eighth * 2);
      n.duration_s = m.length_eighths * eighth_s * 0.85;
      n.midi_note = NearestNote(pc, 71);  // B4: the lead sits in 330..1000 Hz, inside the CQT range
      n.velocity = Humanise(0.55 + 0.35 * energy);
      n.pan = 0.15;
      n.brightness = 0.4 + 0.6 * energy;
      RenderNote(style_.lead, n, lead_bus_, rng_);
    }
  }

  const SongPlan& plan_;
  const MusicStyle& style_;
  StereoBuffer& bus_;
  StereoBuffer& lead_bus_;
  Random& rng_;
  std::vector<int> scale_;
  std::vector<MotifNote> verse_motif_, chorus_motif_;
};

// Tempo-synced ping-pong echo of the lead (a dotted 8th, 35 % feedback), mixed into the main bus.
void MixLeadWithEcho(const StereoBuffer& lead, double beat_seconds, StereoBuffer& bus) {
  const int64_t delay = std::max<int64_t>(1, std::llround(0.75 * beat_seconds * lead.sample_rate));
  std::vector<float> echo_l(lead.frames(), 0.0f), echo_r(lead.frames(), 0.0f);
  for (int64_t i = 0; i < lead.frames(); ++i) {
    if (i >= delay) {
      echo_l[i] = 0.35f * (lead.right[i - delay] + echo_r[i - delay]);
      echo_r[i] = 0.35f * (lead.left[i - delay] + echo_l[i - delay]);
    }
    bus.left[i] += lead.left[i] + echo_l[i];
    bus.right[i] += lead.right[i] + echo_r[i];
  }
}

}  // namespace

std::string MusicStyle::Describe() const {
  return absl::StrCat("kit=", kit.clap ? "clap" : "snare", " bass=", WaveformName(bass.waveform),
                      " chords=", chord_stabs ? "stabs:" : "pad:", WaveformName(chords.waveform),
                      " lead=", WaveformName(lead.waveform),
                      " swing=", std::round(swing * 100) / 100);
}

absl::StatusOr<RenderedMusic> RenderMusic(const SongPlan& plan, int sample_rate) {
  if (sample_rate < 8000 || sample_rate > 192000) {
    return absl::InvalidArgumentError(
        absl::StrCat("sample rate ", sample_rate, " Hz is outside 8000..192000"));
  }
  if (plan.sections.empty() || plan.chord_per_bar.empty()) {
    return absl::InvalidArgumentError("song plan has no bars");
  }
  Random rng(DeriveSeed(plan.seed, {0x5EC7}));
  RenderedMusic out;
  out.sample_rate = sample_rate;
  out.style = DrawStyle(rng, plan);

  const int64_t frames = std::llround(plan.duration_seconds() * sample_rate);
  StereoBuffer bus(sample_rate, frames);
  StereoBuffer lead_bus(sample_rate, frames);
  Arranger(plan, out.style, bus, lead_bus, rng).Run();
  MixLeadWithEcho(lead_bus, plan.beat_seconds(), bus);

  // Master: loudness follows the energy (quiet sections ~10 dB down), a tanh soft clip, then a peak
  // normalisation to -1 dBFS, with 5 ms / 50 ms fades so the file starts and ends at silence.
  // The level is smoothed over ~20 ms so section changes do not click.
  const double smoothing = 1.0 - std::exp(-1.0 / (0.02 * sample_rate));
  double level = 0.3 + 0.7 * plan.EnergyAtBeat(0);
  double peak = 0;
  for (int64_t i = 0; i < frames; ++i) {
    const double t = static_cast<double>(i) / sample_rate;
    int beat = static_cast<int>(std::floor((t - plan.first_beat_seconds) / plan.beat_seconds()));
    beat = std::clamp(beat, 0, std::max(0, plan.num_beats() - 1));
    level += smoothing * (0.3 + 0.7 * plan.EnergyAtBeat(beat) - level);
    const double fade = std::min({1.0, t / 0.005, (plan.duration_seconds() - t) / 0.05});
    for (float* channel : {&bus.left[i], &bus.right[i]}) {
      *channel = static_cast<float>(std::tanh(1.2 * level * *channel) * std::max(0.0, fade));
      peak = std::max(peak, static_cast<double>(std::abs(*channel)));
    }
  }
  const float scale = peak > 0 ? static_cast<float>(0.891 / peak) : 1.0f;  // 0.891 = -1 dBFS
  out.interleaved.resize(2 * frames);
  for (int64_t i = 0; i < frames; ++i) {
    out.interleaved[2 * i] = bus.left[i] * scale;
    out.interleaved[2 * i + 1] = bus.right[i] * scale;
  }
  return out;
}

}  // namespace bailando::corpus
