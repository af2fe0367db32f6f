// Voice DSP: analytic drum models (pitch-swept sine kick, tone+noise snare, filtered-noise hats),
// band-limited (PolyBLEP) oscillators, Karplus-Strong plucks, two-operator FM, a TPT state-variable
// filter (Zavalishin's topology-preserving form) and linear-segment ADSR envelopes.
#include "core/corpus/instruments.h"

#include <algorithm>
#include <cmath>
#include <vector>

namespace bailando::corpus {
namespace {

constexpr double kTwoPi = 2.0 * M_PI;

// TPT state-variable filter; stable for any cutoff below Nyquist.
class StateVariableFilter {
 public:
  void SetCutoff(double cutoff_hz, double q, double sample_rate) {
    const double nyquist_guard = 0.45 * sample_rate;
    const double g = std::tan(M_PI * std::clamp(cutoff_hz, 10.0, nyquist_guard) / sample_rate);
    k_ = 1.0 / q;
    a1_ = 1.0 / (1.0 + g * (g + k_));
    a2_ = g * a1_;
    a3_ = g * a2_;
  }
  // Returns {low, band, high} for one input sample.
  void Process(double in, double* low, double* band, double* high) {
    const double v3 = in - ic2_;
    const double v1 = a1_ * ic1_ + a2_ * v3;
    const double v2 = ic2_ + a2_ * ic1_ + a3_ * v3;
    ic1_ = 2 * v1 - ic1_;
    ic2_ = 2 * v2 - ic2_;
    *low = v2;
    *band = v1;
    *high = in - k_ * v1 - v2;
  }
  double LowPass(double in) {
    double l, b, h;
    Process(in, &l, &b, &h);
    return l;
  }
  double HighPass(double in) {
    double l, b, h;
    Process(in, &l, &b, &h);
    return h;
  }
  double BandPass(double in) {
    double l, b, h;
    Process(in, &l, &b, &h);
    return b;
  }

 private:
  double k_ = 1, a1_ = 0, a2_ = 0, a3_ = 0, ic1_ = 0, ic2_ = 0;
};

// PolyBLEP residual that removes most of the aliasing of a naive saw/square step (t: phase in
// [0,1)).
double PolyBlep(double t, double dt) {
  if (t < dt) {
    t /= dt;
    return t + t - t * t - 1.0;
  }
  if (t > 1.0 - dt) {
    t = (t - 1.0) / dt;
    return t * t + t + t + 1.0;
  }
  return 0.0;
}

double Noise(Random& rng) { return rng.Uniform(-1.0, 1.0); }

// Samples over which a voice with an exponential decay of time constant tau stays above -52 dB
// (six time constants); below that it is masked by the rest of the mix.
int64_t RingSamples(double tau_s, int sample_rate) {
  return static_cast<int64_t>(tau_s * 6.0 * sample_rate) + 1;
}

// exp(-n / (tau * rate)) for n = 0, 1, ... by repeated multiplication (one exp per voice, not per
// sample).
class Decay {
 public:
  Decay(double tau_s, int sample_rate) : factor_(std::exp(-1.0 / (tau_s * sample_rate))) {}
  double Next() {
    const double v = value_;
    value_ *= factor_;
    return v;
  }

 private:
  double factor_;
  double value_ = 1.0;
};

}  // namespace

double MidiToHz(double midi_note) { return 440.0 * std::pow(2.0, (midi_note - 69.0) / 12.0); }

const char* WaveformName(Waveform waveform) {
  switch (waveform) {
    case Waveform::kSaw:
      return "saw";
    case Waveform::kSquare:
      return "square";
    case Waveform::kTriangle:
      return "triangle";
    case Waveform::kSine:
      return "sine";
    case Waveform::kPluck:
      return "pluck";
    case Waveform::kFmKeys:
      return "fm_keys";
    case Waveform::kOrgan:
      return "organ";
  }
  return "?";
}

DrumKit DrawDrumKit(Random& rng, int tonic_pitch_class) {
  DrumKit kit;
  kit.kick_start_hz = rng.Uniform(110, 190);
  // The tonic in the octave from E1 (MIDI 28, 41.2 Hz) to D#2 (77.8 Hz).
  kit.kick_end_hz = MidiToHz(28 + ((tonic_pitch_class - 4) % 12 + 12) % 12);
  kit.kick_sweep_s = rng.Uniform(0.025, 0.06);
  kit.kick_decay_s = rng.Uniform(0.12, 0.3);
  kit.snare_tone_hz = rng.Uniform(160, 240);
  kit.snare_decay_s = rng.Uniform(0.09, 0.22);
  kit.snare_noise_hz = rng.Uniform(1500, 4500);
  kit.clap = rng.Bernoulli(0.3);
  kit.hat_decay_s = rng.Uniform(0.03, 0.07);
  kit.hat_cutoff_hz = rng.Uniform(5500, 9500);
  kit.tom_hz = rng.Uniform(90, 140);
  return kit;
}

void RenderKick(const DrumKit& kit, double start_s, double velocity, StereoBuffer& bus) {
  const int sr = bus.sample_rate;
  const int64_t start = bus.FrameAt(start_s);
  const int64_t length = RingSamples(kit.kick_decay_s, sr);
  float lg, rg;
  StereoBuffer::PanGains(0.0, &lg, &rg);
  double phase = 0;
  Decay sweep(kit.kick_sweep_s, sr), body_decay(kit.kick_decay_s, sr), click_decay(0.002, sr);
  for (int64_t i = 0; i < length; ++i) {
    const double hz = kit.kick_end_hz + (kit.kick_start_hz - kit.kick_end_hz) * sweep.Next();
    phase += hz / sr;
    phase -= std::floor(phase);
    const double body = std::sin(kTwoPi * phase) * body_decay.Next();
    const double click = click_decay.Next() * 0.5;  // the beater's 2 ms transient
    bus.AddPanned(start + i, static_cast<float>(velocity * 0.9 * (body + click)), lg, rg);
  }
}

void RenderSnare(const DrumKit& kit, double start_s, double velocity, double pan, StereoBuffer& bus,
                 Random& rng) {
  const int sr = bus.sample_rate;
  const int64_t start = bus.FrameAt(start_s);
  float lg, rg;
  StereoBuffer::PanGains(pan, &lg, &rg);
  StateVariableFilter band;
  band.SetCutoff(kit.snare_noise_hz, 0.7, sr);
  const int64_t length = RingSamples(kit.snare_decay_s, sr);
  // A clap is three 10 ms noise bursts followed by a longer tail.
  const double burst_gap_s = 0.011;
  Decay noise_decay(kit.snare_decay_s, sr), tone_decay(0.05, sr);
  for (int64_t i = 0; i < length; ++i) {
    const double t = static_cast<double>(i) / sr;
    double envelope = noise_decay.Next();
    double tone = 0;
    if (kit.clap) {
      const double since_burst =
          t < 3 * burst_gap_s ? std::fmod(t, burst_gap_s) : t - 2 * burst_gap_s;
      envelope = std::exp(-since_burst / (t < 3 * burst_gap_s ? 0.004 : kit.snare_decay_s));
    } else if (t < 0.3) {  // the drum's tone is 52 dB down after 0.3 s
      tone = 0.5 * std::sin(kTwoPi * kit.snare_tone_hz * t) * tone_decay.Next();
    }
    const double noise = band.BandPass(Noise(rng)) * 1.6;
    bus.AddPanned(start + i, static_cast<float>(velocity * 0.6 * (tone + noise * envelope)), lg,
                  rg);
  }
}

void RenderHat(const DrumKit& kit, double start_s, double velocity, bool open, double pan,
               StereoBuffer& bus, Random& rng) {
  const int sr = bus.sample_rate;
  const int64_t start = bus.FrameAt(start_s);
  float lg, rg;
  StereoBuffer::PanGains(pan, &lg, &rg);
  StateVariableFilter high;
  high.SetCutoff(kit.hat_cutoff_hz, 0.9, sr);
  const double decay = open ? kit.hat_decay_s * 6 : kit.hat_decay_s;
  const int64_t length = RingSamples(decay, sr);
  Decay envelope(decay, sr);
  for (int64_t i = 0; i < length; ++i) {
    const double value = high.HighPass(Noise(rng)) * envelope.Next();
    bus.AddPanned(start + i, static_cast<float>(velocity * 0.35 * value), lg, rg);
  }
}

void RenderCrash(const DrumKit& kit, double start_s, double velocity, double pan, StereoBuffer& bus,
                 Random& rng) {
  const int sr = bus.sample_rate;
  const int64_t start = bus.FrameAt(start_s);
  float lg, rg;
  StereoBuffer::PanGains(pan, &lg, &rg);
  StateVariableFilter high;
  high.SetCutoff(kit.hat_cutoff_hz * 0.6, 0.6, sr);
  const double decay = 0.6;
  const int64_t length = RingSamples(decay, sr);
  Decay envelope(decay, sr);
  for (int64_t i = 0; i < length; ++i) {
    const double value = high.HighPass(Noise(rng)) * envelope.Next();
    bus.AddPanned(start + i, static_cast<float>(velocity * 0.3 * value), lg, rg);
  }
}

void RenderTom(const DrumKit& kit, int tom_index, double start_s, double velocity, double pan,
               StereoBuffer& bus) {
  const int sr = bus.sample_rate;
  const int64_t start = bus.FrameAt(start_s);
  float lg, rg;
  StereoBuffer::PanGains(pan, &lg, &rg);
  const double base_hz = kit.tom_hz * std::pow(1.35, tom_index);  // three toms a fourth-ish apart
  const double decay = 0.18;
  const int64_t length = RingSamples(decay, sr);
  double phase = 0;
  Decay bend(0.02, sr), envelope(decay, sr);
  for (int64_t i = 0; i < length; ++i) {
    phase += base_hz * (1.0 + 0.5 * bend.Next()) / sr;
    phase -= std::floor(phase);
    const double value = std::sin(kTwoPi * phase) * envelope.Next();
    bus.AddPanned(start + i, static_cast<float>(velocity * 0.7 * value), lg, rg);
  }
}

void RenderNote(const Patch& patch, const NoteEvent& note, StereoBuffer& bus, Random& rng) {
  const int sr = bus.sample_rate;
  const int64_t start = bus.FrameAt(note.start_s);
  const double hz = MidiToHz(note.midi_note);
  const int64_t gate = std::max<int64_t>(1, static_cast<int64_t>(note.duration_s * sr));
  const int64_t release = static_cast<int64_t>(patch.release_s * sr) + 1;
  // Plucks and FM keys decay on their own: they ring for their decay, whatever the gate.
  const bool percussive = patch.waveform == Waveform::kPluck || patch.waveform == Waveform::kFmKeys;
  const int64_t length =
      percussive ? std::max(gate, RingSamples(patch.decay_s, sr)) : gate + release;
  float lg, rg;
  StereoBuffer::PanGains(note.pan, &lg, &rg);

  const int unison = std::clamp(patch.unison, 1, 3);
  double phases[3];
  double ratios[3];
  for (int u = 0; u < unison; ++u) {
    phases[u] = rng.Uniform01();
    const double spread =
        unison == 1 ? 0.0 : (static_cast<double>(u) / (unison - 1) - 0.5) * patch.detune_cents;
    ratios[u] = std::pow(2.0, spread / 1200.0);
  }
  double fm_phase = 0;

  // Karplus-Strong string: a delay line of one period, excited by noise, averaged every pass.
  std::vector<double> string;
  size_t string_pos = 0;
  if (patch.waveform == Waveform::kPluck) {
    string.resize(std::max<size_t>(2, static_cast<size_t>(std::lround(sr / hz))));
    for (double& s : string) s = Noise(rng);
  }
  // Per-pass loss that gives the pluck a decay time constant of decay_s at this pitch.
  const double pluck_loss = std::exp(-1.0 / (patch.decay_s * hz));

  StateVariableFilter filter;
  const double cutoff_base = patch.cutoff_hz * std::pow(2.0, 3.0 * (note.brightness - 0.5));
  constexpr int kControlInterval =
      32;  // filter coefficients and vibrato are updated every 32 samples
  const double attack = std::max(1.0, patch.attack_s * sr);
  Decay body(std::max(1e-3, patch.decay_s), sr);    // after the attack
  Decay damping(0.3 * patch.release_s + 1e-3, sr);  // percussive voices after the gate
  Decay filter_envelope(std::max(0.01, patch.decay_s), sr);
  Decay fm_envelope(std::max(1e-3, 0.5 * patch.decay_s), sr);
  double level_at_release = 0;
  double vibrato = 1.0;

  for (int64_t i = 0; i < length; ++i) {
    const double t = static_cast<double>(i) / sr;
    // Amplitude envelope: linear attack, exponential decay (to the sustain level unless the voice
    // is percussive), then a linear release after the gate.
    double amp;
    const double decayed = i < attack ? 1.0 : body.Next();
    if (percussive) {
      amp = i < attack ? i / attack : decayed;
      if (i >= gate) amp *= damping.Next();
    } else if (i < gate) {
      amp = i < attack ? i / attack : patch.sustain_level + (1.0 - patch.sustain_level) * decayed;
      level_at_release = amp;
    } else {
      amp = level_at_release * (1.0 - static_cast<double>(i - gate) / release);
    }
    const double filter_open = filter_envelope.Next();
    const double fm_index = patch.fm_index * fm_envelope.Next();
    if (i % kControlInterval == 0) {
      filter.SetCutoff(cutoff_base * std::pow(2.0, patch.cutoff_envelope_octaves * filter_open),
                       patch.resonance_q, sr);
      if (patch.vibrato_cents != 0) {
        vibrato =
            std::pow(2.0, patch.vibrato_cents / 1200.0 * std::sin(kTwoPi * patch.vibrato_hz * t));
      }
    }
    double raw = 0;
    switch (patch.waveform) {
      case Waveform::kPluck: {
        const size_t next = (string_pos + 1) % string.size();
        const double out = string[string_pos];
        string[string_pos] = pluck_loss * 0.5 * (string[string_pos] + string[next]);
        string_pos = next;
        raw = out;
        break;
      }
      case Waveform::kFmKeys: {
        const double dt = hz * vibrato / sr;
        phases[0] += dt;
        fm_phase += dt * patch.fm_ratio;
        phases[0] -= std::floor(phases[0]);
        fm_phase -= std::floor(fm_phase);
        raw = std::sin(kTwoPi * phases[0] + fm_index * std::sin(kTwoPi * fm_phase));
        break;
      }
      default: {
        for (int u = 0; u < unison; ++u) {
          const double dt = hz * ratios[u] * vibrato / sr;
          double& p = phases[u];
          p += dt;
          p -= std::floor(p);
          double v = 0;
          switch (patch.waveform) {
            case Waveform::kSaw:
              v = 2.0 * p - 1.0 - PolyBlep(p, dt);
              break;
            case Waveform::kSquare: {
              v = (p < 0.5 ? 1.0 : -1.0) + PolyBlep(p, dt) - PolyBlep(std::fmod(p + 0.5, 1.0), dt);
              break;
            }
            case Waveform::kTriangle:
              v = 1.0 - 4.0 * std::abs(p - 0.5);
              break;
            case Waveform::kSine:
              v = std::sin(kTwoPi * p);
              break;
            case Waveform::kOrgan: {
              // Drawbar-like partials 1, 2, 3, 4 (the octave and twelfth carry the chroma).
              v = std::sin(kTwoPi * p) + 0.5 * std::sin(2 * kTwoPi * p) +
                  0.3 * std::sin(3 * kTwoPi * p) + 0.2 * std::sin(4 * kTwoPi * p);
              v *= 0.5;
              break;
            }
            default:
              break;
          }
          raw += v;
        }
        raw /= std::sqrt(static_cast<double>(unison));
        break;
      }
    }
    const double filtered = filter.LowPass(raw);
    bus.AddPanned(start + i, static_cast<float>(patch.gain * note.velocity * amp * filtered), lg,
                  rg);
  }
}

}  // namespace bailando::corpus
