// The synthesiser's voices: a drum kit (kick, snare/clap, hats, crash, toms) and a subtractive /
// plucked / FM tone voice for bass, chords and melody. Each call renders one hit or note into a
// bus.
#pragma once

#include "core/corpus/random.h"
#include "core/corpus/stereo_buffer.h"

namespace bailando::corpus {

// Per-clip drum sound; drawn once so a clip keeps one kit.
struct DrumKit {
  double kick_start_hz = 150;  // pitch sweep start ..
  double kick_end_hz = 50;     // .. and end
  double kick_sweep_s = 0.04;  // time constant of the sweep, seconds
  double kick_decay_s = 0.3;   // amplitude time constant, seconds
  double snare_tone_hz = 190;
  double snare_decay_s = 0.15;
  double snare_noise_hz = 3000;  // centre of the snare's noise band
  bool clap = false;             // a hand clap (three noise bursts) instead of a snare
  double hat_decay_s = 0.045;    // closed hat; the open hat rings 6x longer
  double hat_cutoff_hz = 7000;   // high-pass corner of the hat noise
  double tom_hz = 110;           // lowest tom; fills use it and two higher ones
};
// tonic_pitch_class: the kick is tuned to the key's tonic (between 41 and 78 Hz), as producers
// do; an untuned kick's tail is a steady low tone that would dominate the chroma of every bar.
DrumKit DrawDrumKit(Random& rng, int tonic_pitch_class);

void RenderKick(const DrumKit& kit, double start_s, double velocity, StereoBuffer& bus);
void RenderSnare(const DrumKit& kit, double start_s, double velocity, double pan, StereoBuffer& bus,
                 Random& rng);
void RenderHat(const DrumKit& kit, double start_s, double velocity, bool open, double pan,
               StereoBuffer& bus, Random& rng);
void RenderCrash(const DrumKit& kit, double start_s, double velocity, double pan, StereoBuffer& bus,
                 Random& rng);
void RenderTom(const DrumKit& kit, int tom_index, double start_s, double velocity, double pan,
               StereoBuffer& bus);

enum class Waveform { kSaw, kSquare, kTriangle, kSine, kPluck, kFmKeys, kOrgan };
const char* WaveformName(Waveform waveform);

// A tone voice: oscillator(s) -> resonant low-pass with an envelope -> ADSR amplifier.
struct Patch {
  Waveform waveform = Waveform::kSaw;
  int unison = 1;           // detuned oscillators per note (1..3)
  double detune_cents = 0;  // spread between unison oscillators
  double attack_s = 0.005, decay_s = 0.2, sustain_level = 0.7, release_s = 0.1;
  double cutoff_hz = 2000;               // low-pass corner at brightness 0.5, before the envelope
  double cutoff_envelope_octaves = 1.0;  // how far the filter opens at the note's start
  double resonance_q = 0.8;
  double vibrato_cents = 0, vibrato_hz = 5;
  double fm_ratio = 1.0, fm_index = 0;  // kFmKeys: modulator / carrier, and peak modulation index
  double gain = 1.0;
};

struct NoteEvent {
  double start_s = 0;
  double duration_s = 0.25;  // gate length; the release rings after it
  double midi_note = 60;     // 69 = A4 = 440 Hz
  double velocity = 0.8;     // 0..1
  double pan = 0;            // -1 .. +1
  double brightness = 0.5;   // 0..1: scales the cutoff by 2^(3 * (brightness - 0.5))
};

void RenderNote(const Patch& patch, const NoteEvent& note, StereoBuffer& bus, Random& rng);

double MidiToHz(double midi_note);

}  // namespace bailando::corpus
