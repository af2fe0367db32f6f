// Fuzz target for the Generate RPC's request stream: the input bytes are decoded into a call (a
// GenerateOptions message whose fields are drawn from edge values, then a sequence of feature
// frames, audio chunks, second options, empty messages, pauses, a half-close and a client cancel,
// in any order), which runs against one in-process DanceServer per process (the facade's TEST
// DOUBLE, tests/service/fake_dance_model.h, with the real audio front end behind it, and small
// limits so that a call takes milliseconds). Every call must
//   - end, within a bounded time (a hang aborts: kInputTimeout);
//   - end with a documented status (docs/service.md, "Error codes"): OK or INVALID_ARGUMENT, plus
//     CANCELLED when the client cancelled and DEADLINE_EXCEEDED when it set a deadline or let the
//     input idle; never UNKNOWN, INTERNAL or RESOURCE_EXHAUSTED (nothing here can fill the slots
//     or the input budget);
//   - send a well-formed stream: header first, motion chunks contiguous in frame order with the
//     asked-for contents, the summary last with frames = the sum of the chunks' frames (a failed
//     stream's messages must be a prefix of that, without a summary);
//   - succeed when the options and every message are valid (a spec oracle, written from the docs
//     rather than from the validation code), and fail when one is not;
// and afterwards the server must be back to idle (no active, queued or pending call, no buffered
// input byte, nothing in the scheduler) and still serve a known-good stream with the same result
// as at the start. A violation prints the decoded call and the input, then aborts.
//
// Two builds: a libFuzzer target (clang, -DBAILANDO_BUILD_FUZZERS=ON: fuzz/CMakeLists.txt), and
// with BAILANDO_FUZZ_STANDALONE_MAIN a plain executable for any compiler (the ctest
// request_stream_fuzz_smoke, gcc Release): a deterministic seed corpus, then mutated seeds and
// random inputs for --seconds; `request_stream_fuzz FILE...` replays inputs (a libFuzzer crash
// file, say), `--write-seeds DIR` writes the seed corpus for libFuzzer.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include <grpcpp/grpcpp.h>

#include "absl/strings/str_cat.h"
#include "absl/time/time.h"
#include "bailando/v1/dance.grpc.pb.h"
#include "core/audio/music_features.h"
#include "core/common/seed_mix.h"
#include "service/rpc/stream_options.h"
#include "service/server.h"
#include "tests/service/fake_dance_model.h"

#ifdef BAILANDO_FUZZ_STANDALONE_MAIN
#include <fstream>
#include <iterator>
#include <random>
#endif

namespace {

namespace v1 = bailando::v1;
using bailando::kMusicFeatureDim;
using Clock = std::chrono::steady_clock;

// ---- server limits (small: a call takes milliseconds) ----------------------------------------
constexpr int64_t kMaxMessageBytes = 32 << 10;
constexpr int64_t kMaxAudioBytes = 64 << 10;
constexpr int64_t kMaxMusicFrames = 24;
// More than one call can buffer (audio: kMaxAudioBytes plus one message; features:
// kMaxMusicFrames frames plus one message): RESOURCE_EXHAUSTED is never right here.
constexpr int64_t kMaxBufferedBytes = 1 << 20;
constexpr auto kIdleTimeout = absl::Seconds(2);           // also the options timeout
constexpr auto kInputTimeout = std::chrono::seconds(30);  // one input (a call + the checks)

// ---- the decoded call -------------------------------------------------------------------------

enum class EndMode { kHalfClose, kCancel, kIdle };

struct Action {
  enum Kind { kSend, kHalfClose, kCancel, kPause } kind = kSend;
  v1::GenerateRequest message;
  int wait_responses = 0;  // kCancel: first wait (at most 100 ms) for this many responses
  int pause_ms = 0;        // kPause, and kCancel's jitter
};

struct Call {
  EndMode end = EndMode::kHalfClose;
  int deadline_ms = 0;  // 0 = no client deadline
  bool has_options = false;
  v1::GenerateOptions options;  // when the first message sent carries options: those
  std::vector<Action> actions;
};

// The input, consumed front to back; reads past its end return 0, which every choice below maps
// to the plain case, so a short input is a plain call.
class Bytes {
 public:
  Bytes(const uint8_t* data, size_t size) : p_(data), end_(data + size) {}
  bool empty() const { return p_ >= end_; }
  uint8_t U8() { return p_ < end_ ? *p_++ : 0; }
  uint16_t U16() { return static_cast<uint16_t>(U8() | (U8() << 8)); }
  uint32_t U32() { return U16() | (static_cast<uint32_t>(U16()) << 16); }
  uint64_t U64() { return U32() | (static_cast<uint64_t>(U32()) << 32); }
  template <class T, size_t N>
  T Pick(const T (&table)[N]) {
    return table[U8() % N];
  }

 private:
  const uint8_t* p_;
  const uint8_t* end_;
};

// Deterministic bulk bytes from a small seed (so that a few input bytes make a large message).
std::string PseudoRandomBytes(uint64_t seed, size_t n) {
  std::string out(n, '\0');
  for (size_t i = 0; i < n; ++i) {
    out[i] = static_cast<char>(bailando::MixSeed(seed, i / 8) >> (8 * (i % 8)));
  }
  return out;
}

// The reference audio: 0.8 s of 16 kHz mono 16-bit WAV (a tone with clicks), which the real front
// end turns into 6 music frames.
std::string ReferenceWav() {
  constexpr int kRate = 16000;
  constexpr int kSamples = kRate * 4 / 5;
  constexpr double kPi = 3.14159265358979323846;
  std::string wav;
  auto u32 = [&wav](uint32_t v) {
    for (int i = 0; i < 4; ++i) wav.push_back(static_cast<char>(v >> (8 * i)));
  };
  auto u16 = [&wav](uint16_t v) {
    wav.push_back(static_cast<char>(v & 0xff));
    wav.push_back(static_cast<char>(v >> 8));
  };
  wav += "RIFF";
  u32(36 + 2 * kSamples);
  wav += "WAVEfmt ";
  u32(16);
  u16(1);  // PCM
  u16(1);  // mono
  u32(kRate);
  u32(2 * kRate);
  u16(2);
  u16(16);
  wav += "data";
  u32(2 * kSamples);
  for (int i = 0; i < kSamples; ++i) {
    double v = 0.3 * std::sin(2 * kPi * 440.0 * i / kRate);
    if (i % (kRate / 4) < 80) v += 0.6;  // a click every 0.25 s
    u16(static_cast<uint16_t>(static_cast<int16_t>(std::lround(v * 32000))));
  }
  return wav;
}

const std::string& Wav() {
  static const std::string wav = ReferenceWav();
  return wav;
}

constexpr float kEdgeFloats[] = {std::numeric_limits<float>::quiet_NaN(),
                                 std::numeric_limits<float>::infinity(),
                                 -std::numeric_limits<float>::infinity(),
                                 std::numeric_limits<float>::max(),
                                 -std::numeric_limits<float>::max(),
                                 std::numeric_limits<float>::denorm_min(),
                                 -0.0f,
                                 1e30f};

// Feature frames: (frames, 438) finite values (never the test double's poison values), their
// size possibly off by some floats, a few values possibly replaced by edge values.
v1::GenerateRequest FeatureMessage(Bytes& in) {
  static constexpr int kFrames[] = {1, 1, 2, 3, 4, 8, 0, 12};
  const int frames = in.Pick(kFrames);
  const uint8_t delta = in.U8() % 16;
  int64_t size = static_cast<int64_t>(frames) * kMusicFeatureDim;
  if (delta == 13) size -= 1;
  if (delta == 14) size += 1;
  if (delta == 15) size += kMusicFeatureDim - 1;
  size = std::max<int64_t>(size, 0);
  const uint16_t seed = in.U16();
  std::vector<float> music =
      bailando::testing::MakeMusic((size + kMusicFeatureDim - 1) / kMusicFeatureDim, seed);
  music.resize(static_cast<size_t>(size));
  const uint8_t pokes = in.U8() % 8;
  const int num_pokes = pokes == 7 ? 3 : pokes == 6 ? 1 : 0;
  for (int i = 0; i < num_pokes && size > 0; ++i) {
    const size_t at = in.U16() % static_cast<size_t>(size);
    music[at] = in.Pick(kEdgeFloats);
  }
  v1::GenerateRequest request;
  request.mutable_features()->mutable_values()->Add(music.begin(), music.end());
  return request;
}

// An audio chunk: the reference WAV's next bytes (the natural case), a truncated or corrupted
// real header, other formats' magic followed by garbage, garbage, or a message over the size
// limit. `sent` is how many bytes this call has sent so far.
v1::GenerateRequest AudioMessage(Bytes& in, size_t sent) {
  const std::string& wav = Wav();
  std::string data;
  const uint8_t kind = in.U8() % 8;
  switch (kind) {
    case 0:
    case 1:
    case 2: {  // the next bytes of the WAV (all of it when the length byte is 0)
      const size_t len = in.U16() % 16384;
      if (sent < wav.size()) {
        data = wav.substr(sent, len == 0 ? std::string::npos : len);
      } else {
        data = PseudoRandomBytes(len, len + 1);
      }
      break;
    }
    case 3:  // a truncated header
      data = wav.substr(0, in.U8() % 64);
      break;
    case 4: {  // the WAV with one header field replaced by an edge value
      static constexpr size_t kFields[] = {4, 16, 20, 22, 24, 28, 32, 34, 40};
      static constexpr uint32_t kValues[] = {
          0, 1, 2, 3, 7, 64, 0xffff, 65535, 1000000, 0x7fffffff, 0xffffffff, 44100, 768000};
      data = wav;
      const size_t field = in.Pick(kFields);
      const uint32_t value = in.Pick(kValues);
      const int width = (field == 20 || field == 22 || field == 32 || field == 34) ? 2 : 4;
      for (int i = 0; i < width; ++i) data[field + i] = static_cast<char>(value >> (8 * i));
      if (in.U8() % 2 == 1) data.resize(in.U16() % data.size());
      break;
    }
    case 5: {  // another format's magic, then garbage
      static const std::string kMagic[] = {"fLaC",
                                           "OggS",
                                           "ID3\x04",
                                           "\xff\xfb\x90\x64",
                                           std::string("RIFF\x10\0\0\0WAVE", 12),
                                           std::string("FORM\0\0\0\x10"
                                                       "AIFF",
                                                       12),
                                           "OpusHead"};
      data = in.Pick(kMagic);
      const uint16_t len = in.U16() % 4096;
      data += PseudoRandomBytes(in.U16(), len);
      break;
    }
    case 6:  // garbage (possibly empty)
      data = PseudoRandomBytes(in.U16(), in.U16() % 16384);
      break;
    case 7:  // over max_message_bytes (below gRPC's own receive limit)
      data = PseudoRandomBytes(in.U8(), kMaxMessageBytes + in.U8());
      break;
  }
  v1::GenerateRequest request;
  request.mutable_audio()->set_data(std::move(data));
  return request;
}

// Options a well-behaved client could send (of the given input kind).
v1::GenerateOptions ValidOptions(Bytes& in, v1::InputKind kind) {
  v1::GenerateOptions options;
  options.set_input(kind);
  const uint8_t b = in.U8();
  options.set_latency_mode(b & 1   ? v1::LATENCY_MODE_LOW
                           : b & 2 ? v1::LATENCY_MODE_EXACT
                                   : v1::LATENCY_MODE_UNSPECIFIED);
  options.mutable_output()->set_omit_joints((b >> 2) & 1);
  options.mutable_output()->set_omit_codes((b >> 3) & 1);
  options.mutable_output()->set_rotations((b >> 4) & 1);
  const int sampling = (b >> 5) & 3;
  const uint8_t c = in.U8();
  static constexpr int kShifts[] = {0, 15, 28};
  options.set_shift(c % 4 < 3 ? kShifts[c % 4] : 1 + (c >> 2) % 27);
  const uint8_t d = in.U8();
  if (d & 1) options.set_start_code_up((d >> 1) % 64);
  if (d & 0x80) options.set_start_code_down(d % 64);
  if (d & 0x40) options.set_model("fake-test-double");
  if (sampling > 0) {
    options.set_temperature(0.25f * static_cast<float>(1 + in.U8() % 40));  // (0, 10]
    options.set_seed(in.U8());
  }
  if (sampling == 2) options.set_top_k(1 + in.U8() % 64);
  if (sampling == 3) options.set_top_p(static_cast<float>(1 + in.U8() % 100) / 100.0f);
  return options;
}

// One field of the options set to an edge value (most of them invalid).
void MutateField(Bytes& in, v1::GenerateOptions* options, bool* declared_set) {
  constexpr int64_t kI64Min = std::numeric_limits<int64_t>::min();
  constexpr int64_t kI64Max = std::numeric_limits<int64_t>::max();
  constexpr int32_t kI32Min = std::numeric_limits<int32_t>::min();
  constexpr int32_t kI32Max = std::numeric_limits<int32_t>::max();
  constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
  constexpr float kInf = std::numeric_limits<float>::infinity();
  const uint8_t field = in.U8() % 12;
  switch (field) {
    case 0: {
      static constexpr int kInputs[] = {0, 1, 2, 3, -1, kI32Max};
      options->set_input(static_cast<v1::InputKind>(in.Pick(kInputs)));
      break;
    }
    case 1: {
      static const std::string kModels[] = {"", "fake-test-double", "x", std::string(3000, 'm'),
                                            std::string("fake-test-double\0", 17)};
      options->set_model(in.Pick(kModels));
      break;
    }
    case 2:
    case 3: {
      static constexpr int64_t kCodes[] = {0, 63, 64, -1, kI64Min, kI64Max, 1 << 20};
      const uint8_t pick = in.U8();
      const int64_t value = pick % 8 == 7 ? static_cast<int64_t>(in.U64()) : kCodes[pick % 8 % 7];
      if (field == 2) options->set_start_code_up(value);
      if (field == 3) options->set_start_code_down(value);
      break;
    }
    case 4: {
      static constexpr int32_t kShifts[] = {0, 1, 27, 28, 29, -1, kI32Min, kI32Max};
      options->set_shift(in.Pick(kShifts));
      break;
    }
    case 5: {
      static constexpr int kModes[] = {0, 1, 2, 3, -1, 1000};
      options->set_latency_mode(static_cast<v1::LatencyMode>(in.Pick(kModes)));
      break;
    }
    case 6: {
      static constexpr int64_t kFrames[] = {
          0, 1, 2, -1, kI64Min, kI64Max, kMaxMusicFrames, kMaxMusicFrames + 1};
      options->set_music_frames(in.Pick(kFrames));
      *declared_set = true;
      break;
    }
    case 7: {
      static constexpr float kTemperatures[] = {0,  1e-30f, 0.5f, 10,    10.001f, -0.0f,
                                                -1, kNaN,   kInf, -kInf, 3e38f,   1e-45f};
      options->set_temperature(in.Pick(kTemperatures));
      break;
    }
    case 8: {
      static constexpr int32_t kTopK[] = {0, 1, 64, 65, -1, kI32Min, kI32Max};
      options->set_top_k(in.Pick(kTopK));
      break;
    }
    case 9: {
      static constexpr float kTopP[] = {0, 1e-9f, 0.5f, 1, 1.0001f, -0.5f, kNaN, kInf};
      options->set_top_p(in.Pick(kTopP));
      break;
    }
    case 10:
      options->set_seed(in.U64());
      break;
    case 11: {
      const uint8_t bits = in.U8();
      options->mutable_output()->set_omit_joints(bits & 1);
      options->mutable_output()->set_omit_codes(bits & 2);
      options->mutable_output()->set_rotations(bits & 4);
      break;
    }
  }
}

// The layout: byte 0 the call's end (half-close, cancel, a short client deadline, or idle input
// the server's timeout ends), byte 1 the options (valid of either kind, with 0-3 fields mutated;
// every field mutated; or no options message) and how music_frames is declared, then one action
// per byte (with its own parameter bytes) until the input ends.
Call Decode(const uint8_t* data, size_t size) {
  Bytes in(data, size);
  Call call;
  const uint8_t mode = in.U8();
  if (mode % 8 == 6) call.end = EndMode::kCancel;
  if (mode % 8 == 7) {
    const uint8_t e = in.U8();
    if (e == 0 && in.U8() == 0x5a) {
      call.end = EndMode::kIdle;  // costs kIdleTimeout: rare in random inputs
    } else {
      call.deadline_ms = 1 + (e % 32) * 5;
    }
  }
  const uint8_t om = in.U8();
  bool declared_set = false;
  const int declare = (om >> 5) & 3;  // music_frames: none, exact, one more, one less
  if (om % 4 != 3) {
    call.has_options = true;
    if (om % 4 == 2) {
      call.options = ValidOptions(in, v1::INPUT_KIND_FEATURES);
      for (int i = 0; i < 12; ++i) MutateField(in, &call.options, &declared_set);
    } else {
      call.options =
          ValidOptions(in, (om >> 2) & 1 ? v1::INPUT_KIND_AUDIO : v1::INPUT_KIND_FEATURES);
      for (int i = 0, n = (om >> 3) % 4; i < n; ++i) MutateField(in, &call.options, &declared_set);
    }
    Action options;
    *options.message.mutable_options() = call.options;
    call.actions.push_back(options);
  }
  const bool audio = call.has_options && call.options.input() == v1::INPUT_KIND_AUDIO;
  size_t audio_sent = 0;
  int64_t frames = 0;
  while (!in.empty() && call.actions.size() < 40) {
    Action action;
    const uint8_t op = in.U8() % 16;
    if (op <= 8) {  // the payload of the stream's kind (features when it has none), mostly
      if (op <= 6 ? audio : op == 8) {
        action.message = AudioMessage(in, audio_sent);
        audio_sent += action.message.audio().data().size();
      } else {
        action.message = FeatureMessage(in);
        frames += action.message.features().values_size() / kMusicFeatureDim;
      }
    } else if (op == 9) {
      action.message = AudioMessage(in, audio_sent);
      audio_sent += action.message.audio().data().size();
    } else if (op == 10) {
      *action.message.mutable_options() = ValidOptions(in, v1::INPUT_KIND_FEATURES);
    } else if (op == 11) {
      // an empty message (no payload)
    } else if (op == 12) {
      action.message = FeatureMessage(in);
    } else if (op == 13) {
      action.kind = Action::kHalfClose;
    } else if (op == 14) {
      action.kind = Action::kCancel;
      const uint8_t w = in.U8();
      action.wait_responses = w % 4;
      action.pause_ms = (w >> 2) % 4;
    } else {
      action.kind = Action::kPause;
      action.pause_ms = in.U8() % 20;
    }
    call.actions.push_back(std::move(action));
  }
  if (call.has_options && !declared_set && declare != 0) {
    const int64_t declared = frames + (declare == 2 ? 1 : declare == 3 ? -1 : 0);
    call.options.set_music_frames(declared);
    call.actions[0].message.mutable_options()->set_music_frames(declared);
  }
  // The options are whatever the first message sent carries (a later op can send the first).
  call.has_options = false;
  for (const Action& action : call.actions) {
    if (action.kind == Action::kHalfClose || action.kind == Action::kCancel) break;
    if (action.kind != Action::kSend) continue;
    call.has_options = action.message.has_options();
    call.options = call.has_options ? action.message.options() : v1::GenerateOptions();
    break;
  }
  if (call.end == EndMode::kCancel) {
    Action cancel;
    cancel.kind = Action::kCancel;
    call.actions.push_back(cancel);
  }
  return call;
}

std::string Describe(const Call& call) {
  std::string out = absl::StrCat("end=",
                                 call.end == EndMode::kCancel ? "cancel"
                                 : call.end == EndMode::kIdle ? "idle"
                                                              : "half-close",
                                 " deadline_ms=", call.deadline_ms, "\n");
  for (const Action& action : call.actions) {
    switch (action.kind) {
      case Action::kSend: {
        const v1::GenerateRequest& m = action.message;
        if (m.has_options()) {
          std::string text = m.options().ShortDebugString();
          if (text.size() > 300) text = absl::StrCat(text.substr(0, 300), "...");
          absl::StrAppend(&out, "  options {", text, "}\n");
        } else if (m.has_features()) {
          absl::StrAppend(&out, "  features ", m.features().values_size(), " floats\n");
        } else if (m.has_audio()) {
          absl::StrAppend(&out, "  audio ", m.audio().data().size(), " bytes\n");
        } else {
          absl::StrAppend(&out, "  empty message\n");
        }
        break;
      }
      case Action::kHalfClose:
        absl::StrAppend(&out, "  half-close\n");
        break;
      case Action::kCancel:
        absl::StrAppend(&out, "  cancel after ", action.wait_responses, " responses + ",
                        action.pause_ms, " ms\n");
        break;
      case Action::kPause:
        absl::StrAppend(&out, "  pause ", action.pause_ms, " ms\n");
        break;
    }
  }
  return out;
}

// ---- the spec oracle (docs/service.md, "A Generate stream", "Sampling", "Error codes") --------

// Why a call names a model the server does not serve: NOT_FOUND, or INVALID_ARGUMENT for a
// malformed name.
constexpr char kUnservedModel[] = "a model the server does not serve";

struct Expectation {
  bool valid = true;         // the server must accept the call (when it half-closes in time)
  bool client_ends = false;  // cancelled, or a deadline / idle input: any documented end
  int64_t frames = 0;        // feature frames sent (valid streams)
  std::string why;           // the first invalid thing, for the report
};

// Whether the server must accept these options: the service's own rules (ResolveStreamOptions)
// on the test double's model, so that a rule lives in one place. The fuzzer sends no PCM: a PCM
// input kind is refused here as the double's server refuses it (no live front end).
bool OptionsValid(const v1::GenerateOptions& o, std::string* why) {
  static const bailando::testing::FakeDanceModel model;  // the served double's dimensions
  // The model is picked first: the double is the only one, by its name, with or without its
  // version, or by default.
  const std::string& asked = o.model();
  if (!asked.empty() && asked != model.info().name && asked != model.info().name + ":1") {
    *why = kUnservedModel;
    return false;
  }
  const absl::StatusOr<bailando::service::StreamOptions> resolved =
      bailando::service::ResolveStreamOptions(o, model.info(), kMaxMusicFrames, /*audio_rpc=*/false,
                                              /*validate_pcm=*/{});
  if (!resolved.ok()) *why = std::string(resolved.status().message());
  return resolved.ok();
}

bool FeaturesValid(const v1::FeatureFrames& f) {
  if (f.values_size() == 0 || f.values_size() % kMusicFeatureDim != 0) return false;
  for (float v : f.values()) {
    if (!std::isfinite(v)) return false;
  }
  return true;
}

Expectation Expect(const Call& call) {
  Expectation e;
  e.client_ends = call.end != EndMode::kHalfClose || call.deadline_ms > 0;
  for (const Action& action : call.actions) {
    if (action.kind == Action::kCancel) e.client_ends = true;  // also after the half-close
  }
  auto invalid = [&e](std::string why) {
    if (e.valid) e.why = std::move(why);
    e.valid = false;
  };
  if (!call.has_options) invalid("no options message first");
  std::string why;
  if (call.has_options && !OptionsValid(call.options, &why)) invalid(why);
  const bool audio = call.has_options && call.options.input() == v1::INPUT_KIND_AUDIO;
  std::string audio_bytes;
  bool first = true;
  for (const Action& action : call.actions) {
    if (action.kind == Action::kHalfClose) break;  // nothing is sent after it
    if (action.kind == Action::kCancel) break;
    if (action.kind != Action::kSend) continue;
    const v1::GenerateRequest& m = action.message;
    if (std::exchange(first, false) && call.has_options) continue;  // the options message
    if (static_cast<int64_t>(m.ByteSizeLong()) > kMaxMessageBytes) invalid("message size");
    if (m.has_options()) invalid("options twice");
    if (m.payload_case() == v1::GenerateRequest::PAYLOAD_NOT_SET) invalid("empty message");
    if (m.has_features()) {
      if (audio) invalid("features in an audio stream");
      if (!FeaturesValid(m.features())) invalid("bad feature frames");
      e.frames += m.features().values_size() / kMusicFeatureDim;
    }
    if (m.has_audio()) {
      if (!audio) invalid("audio in a feature stream");
      audio_bytes += m.audio().data();
    }
  }
  if (audio) {
    if (audio_bytes.empty()) invalid("no audio");
    if (audio_bytes.size() > static_cast<size_t>(kMaxAudioBytes)) invalid("audio too long");
    // Only the reference file is known to decode; anything else may be refused (not required).
    if (audio_bytes != Wav()) invalid("audio other than the reference WAV (may be refused)");
  } else {
    if (e.frames < 2) invalid("fewer than 2 music frames");
    if (e.frames > kMaxMusicFrames) invalid("more than max_music_frames");
    if (call.options.music_frames() != 0 && call.options.music_frames() != e.frames) {
      invalid("music_frames differs from the frames sent");
    }
  }
  return e;
}

// Invalid calls that must be refused whatever the audio bytes are (the others, an audio stream
// whose bytes are not the reference file, may decode).
bool MustBeRefused(const Expectation& e) {
  return !e.valid && e.why != "audio other than the reference WAV (may be refused)";
}

// ---- the server, the harness ------------------------------------------------------------------

struct Harness {
  std::shared_ptr<bailando::testing::FakeDanceModel> model;
  std::unique_ptr<bailando::service::DanceServer> server;
  std::shared_ptr<grpc::Channel> channel;
  std::unique_ptr<v1::DanceService::Stub> stub;
  std::vector<int64_t> good_codes;  // the known-good stream's codes, from the first run
  std::map<std::string, int64_t> statuses;
  int64_t executions = 0;
};

std::mutex g_report_mu;
std::string g_current_input;  // hex of the input being run (for the hang report)
std::string g_current_call;
std::atomic<int64_t> g_input_deadline_ns{0};  // steady clock; 0 = nothing running
std::atomic<const char*> g_phase{"start-up"};

std::string Hex(const uint8_t* data, size_t size) {
  static const char* const kDigits = "0123456789abcdef";
  std::string out;
  for (size_t i = 0; i < size; ++i) {
    out.push_back(kDigits[data[i] >> 4]);
    out.push_back(kDigits[data[i] & 15]);
  }
  return out;
}

[[noreturn]] void Violation(const std::string& what) {
  std::lock_guard<std::mutex> lock(g_report_mu);
  std::fprintf(stderr,
               "request_stream_fuzzer: VIOLATION: %s\n  phase: %s\n  call:\n%s  input (hex): %s\n",
               what.c_str(), g_phase.load(), g_current_call.c_str(), g_current_input.c_str());
  std::fflush(stderr);
  std::abort();
}

void StartHangWatchdog() {
  std::thread([] {
    for (;;) {
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
      const int64_t deadline = g_input_deadline_ns.load();
      if (deadline != 0 && Clock::now().time_since_epoch().count() > deadline) {
        Violation(
            absl::StrCat("an input did not finish within ", kInputTimeout.count(), " s (a hang)"));
      }
    }
  }).detach();
}

struct CallResult {
  grpc::Status status;
  std::vector<v1::GenerateResponse> responses;
  bool cancelled = false;
};

CallResult RunCall(v1::DanceService::Stub& stub, const Call& call) {
  grpc::ClientContext context;
  if (call.deadline_ms > 0) {
    context.set_deadline(std::chrono::system_clock::now() +
                         std::chrono::milliseconds(call.deadline_ms));
  }
  auto stream = stub.Generate(&context);
  CallResult result;
  std::mutex mu;
  std::condition_variable cv;
  bool reads_done = false;
  std::thread reader([&] {
    v1::GenerateResponse response;
    while (stream->Read(&response)) {
      std::lock_guard<std::mutex> lock(mu);
      result.responses.push_back(response);
      cv.notify_all();
    }
    std::lock_guard<std::mutex> lock(mu);
    reads_done = true;
    cv.notify_all();
  });
  bool open = true;  // the input side: writes allowed
  for (const Action& action : call.actions) {
    if (action.kind == Action::kSend) {
      if (open && !stream->Write(action.message)) open = false;  // the call has ended
    } else if (action.kind == Action::kHalfClose) {
      if (open) stream->WritesDone();
      open = false;
    } else if (action.kind == Action::kPause) {
      std::this_thread::sleep_for(std::chrono::milliseconds(action.pause_ms));
    } else {
      {
        std::unique_lock<std::mutex> lock(mu);
        cv.wait_for(lock, std::chrono::milliseconds(100), [&] {
          return reads_done ||
                 result.responses.size() >= static_cast<size_t>(action.wait_responses);
        });
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(action.pause_ms));
      context.TryCancel();
      result.cancelled = true;
      open = false;
      break;
    }
  }
  if (open && call.end != EndMode::kIdle) stream->WritesDone();
  reader.join();
  result.status = stream->Finish();
  return result;
}

// The response stream's shape: header first, contiguous motion chunks with the asked-for
// contents, the summary last (only on OK, or when the client ended the call after it).
void CheckResponses(const Call& call, const Expectation& e, const CallResult& r) {
  const bool ok = r.status.ok();
  const v1::OutputOptions& output = call.options.output();
  int64_t frames = 0;
  bool summary = false;
  for (size_t i = 0; i < r.responses.size(); ++i) {
    const v1::GenerateResponse& m = r.responses[i];
    if (summary) Violation(absl::StrCat("response ", i, " comes after the summary"));
    if (i == 0) {
      if (!m.has_header()) Violation("the first response is not the header");
      const v1::StreamHeader& h = m.header();
      if (h.fps() != 60 || h.frames_per_code() != 8 || h.joint_names_size() != 24) {
        Violation("the header's fps / frames_per_code / joint names are wrong");
      }
      if (h.shift() != call.options.shift()) Violation("the header does not echo the shift");
      const int64_t declared = call.options.music_frames();
      if (call.options.input() == v1::INPUT_KIND_FEATURES && h.expected_frames() != 8 * declared) {
        Violation(absl::StrCat("header expected_frames ", h.expected_frames(), " for music_frames ",
                               declared));
      }
      continue;
    }
    if (m.has_header()) Violation(absl::StrCat("response ", i, " is a second header"));
    if (m.has_motion()) {
      const v1::MotionChunk& c = m.motion();
      if (c.first_frame() != frames || c.num_frames() <= 0 || c.num_frames() % 8 != 0 ||
          c.first_code() * 8 != c.first_frame()) {
        Violation(absl::StrCat("motion chunk ", i, " (first_frame ", c.first_frame(), ", ",
                               c.num_frames(), " frames) does not follow frame ", frames));
      }
      const int64_t n = c.num_frames();
      if (c.joints_size() != (output.omit_joints() ? 0 : n * 72)) {
        Violation(absl::StrCat("motion chunk ", i, ": ", c.joints_size(), " joint values"));
      }
      const int64_t codes = output.omit_codes() ? 0 : n / 8;
      if (c.codes_up_size() != codes || c.codes_down_size() != codes) {
        Violation(absl::StrCat("motion chunk ", i, ": ", c.codes_up_size(), " codes"));
      }
      for (int64_t code : c.codes_up()) {
        if (code < 0 || code >= 64) Violation("a code outside the codebook");
      }
      for (int64_t code : c.codes_down()) {
        if (code < 0 || code >= 64) Violation("a code outside the codebook");
      }
      if (c.local_rotations_size() != (output.rotations() ? n * 96 : 0) ||
          c.root_positions_size() != (output.rotations() ? n * 3 : 0)) {
        Violation(
            absl::StrCat("motion chunk ", i, ": ", c.local_rotations_size(), " rotation values"));
      }
      frames += n;
      continue;
    }
    if (!m.has_summary()) Violation(absl::StrCat("response ", i, " has no payload"));
    summary = true;
    const v1::GenerationSummary& s = m.summary();
    if (s.frames() != frames || s.codes() * 8 != frames) {
      Violation(absl::StrCat("summary: ", s.frames(), " frames, ", s.codes(), " codes; the chunks ",
                             frames, " frames"));
    }
    if (call.options.input() == v1::INPUT_KIND_FEATURES && s.music_frames() != e.frames) {
      Violation(absl::StrCat("summary: ", s.music_frames(), " music frames, ", e.frames, " sent"));
    }
    if (s.codes() != s.music_frames()) Violation("summary: codes != music frames");
  }
  if (ok && !summary) Violation("an OK stream without a summary");
  if (ok && r.responses.empty()) Violation("an OK stream without a header");
  if (!ok && summary && !r.cancelled && call.deadline_ms == 0) {
    Violation(absl::StrCat("a summary, then status ", r.status.error_code()));
  }
}

const char* CodeName(grpc::StatusCode code) {
  switch (code) {
    case grpc::StatusCode::OK:
      return "OK";
    case grpc::StatusCode::CANCELLED:
      return "CANCELLED";
    case grpc::StatusCode::INVALID_ARGUMENT:
      return "INVALID_ARGUMENT";
    case grpc::StatusCode::DEADLINE_EXCEEDED:
      return "DEADLINE_EXCEEDED";
    case grpc::StatusCode::RESOURCE_EXHAUSTED:
      return "RESOURCE_EXHAUSTED";
    case grpc::StatusCode::INTERNAL:
      return "INTERNAL";
    case grpc::StatusCode::UNKNOWN:
      return "UNKNOWN";
    default:
      return "other";
  }
}

void CheckStatus(const Call& call, const Expectation& e, const CallResult& r) {
  const grpc::StatusCode code = r.status.error_code();
  bool allowed = code == grpc::StatusCode::OK || code == grpc::StatusCode::INVALID_ARGUMENT;
  if (r.cancelled && code == grpc::StatusCode::CANCELLED) allowed = true;
  if (e.why == kUnservedModel && code == grpc::StatusCode::NOT_FOUND) allowed = true;
  if ((call.deadline_ms > 0 || call.end == EndMode::kIdle) &&
      code == grpc::StatusCode::DEADLINE_EXCEEDED) {
    allowed = true;
  }
  const std::string status =
      absl::StrCat(CodeName(code), " (", static_cast<int>(code), "): ", r.status.error_message());
  if (!allowed) Violation("status " + status);
  if (code == grpc::StatusCode::INVALID_ARGUMENT && r.status.error_message().empty()) {
    Violation("INVALID_ARGUMENT without a message");
  }
  if (r.status.error_message().size() > 1000) {
    Violation(absl::StrCat("a status message of ", r.status.error_message().size(), " bytes"));
  }
  if (code == grpc::StatusCode::OK && MustBeRefused(e)) {
    Violation("OK, but the call was invalid: " + e.why);
  }
  if (code == grpc::StatusCode::INVALID_ARGUMENT && e.valid) {
    Violation("a valid call was refused: " + status);
  }
  if (e.valid && !e.client_ends && code != grpc::StatusCode::OK) {
    Violation("a valid call failed: " + status);
  }
}

// Every call has ended on the server's side too: no slot, queue entry, pending call, buffered
// byte or scheduler entry is left (within a few seconds: the server's callbacks may trail the
// client's Finish).
void WaitUntilIdle(bailando::service::DanceServer& server) {
  bailando::service::ServiceContext& context = server.context();
  const auto deadline = Clock::now() + std::chrono::seconds(10);
  std::string state;
  for (;;) {
    const bailando::service::Scheduler::Stats s = context.scheduler_stats();
    const int admitted = context.admission().active() + context.admission().queued();
    const int64_t buffered = context.input_budget().used();
    const int pending = context.pending_calls();
    const int scheduled = s.waiting_for_slot + s.idle + s.ready + s.running;
    if (admitted == 0 && buffered == 0 && pending == 0 && scheduled == 0) return;
    if (Clock::now() > deadline) {
      Violation(absl::StrCat("the server did not return to idle: ", context.admission().active(),
                             " active, ", context.admission().queued(), " queued, ", pending,
                             " pending calls, ", buffered, " buffered bytes, ", scheduled,
                             " scheduled streams"));
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
}

// A plain feature stream: must succeed with the same codes every time.
void CheckKnownGood(Harness& h) {
  Call call;
  call.has_options = true;
  call.options.set_input(v1::INPUT_KIND_FEATURES);
  Action options;
  *options.message.mutable_options() = call.options;
  call.actions.push_back(options);
  const std::vector<float> music = bailando::testing::MakeMusic(6, 7);
  for (int i = 0; i < 3; ++i) {
    Action frames;
    frames.message.mutable_features()->mutable_values()->Add(
        music.begin() + i * 2 * kMusicFeatureDim, music.begin() + (i + 1) * 2 * kMusicFeatureDim);
    call.actions.push_back(std::move(frames));
  }
  const CallResult r = RunCall(*h.stub, call);
  if (!r.status.ok()) {
    Violation(absl::StrCat("the known-good stream failed: ", CodeName(r.status.error_code()), " ",
                           r.status.error_message()));
  }
  CheckResponses(call, Expect(call), r);
  std::vector<int64_t> codes;
  for (const v1::GenerateResponse& m : r.responses) {
    if (m.has_motion()) {
      codes.insert(codes.end(), m.motion().codes_up().begin(), m.motion().codes_up().end());
      codes.insert(codes.end(), m.motion().codes_down().begin(), m.motion().codes_down().end());
    }
  }
  if (h.good_codes.empty()) h.good_codes = codes;
  if (codes != h.good_codes) Violation("the known-good stream's codes changed");
}

Harness& GetHarness() {
  static Harness* harness = [] {
    auto* h = new Harness();
    h->model = std::make_shared<bailando::testing::FakeDanceModel>();
    bailando::service::ModelBackend backend = bailando::testing::FakeBackend(h->model);
    // The real music front end: the fuzzer's audio bytes reach the real decoders.
    backend.extract_features = [](absl::Span<const uint8_t> audio, bailando::FeatureProfile profile,
                                  const bailando::AudioLimits& limits,
                                  const bailando::ExtractOptions& options) {
      return bailando::ExtractFeaturesFromBytes(audio, profile, limits, options);
    };
    bailando::service::ServerConfig config;
    config.listen_address = "127.0.0.1:0";
    config.metrics_address = "";
    config.model_dir = "(the test double)";
    config.reflection = false;
    config.min_codes_per_chunk = 2;  // several chunks per stream
    config.outbox_messages = 2;
    config.max_active_streams = 2;
    config.max_queued_streams = 2;
    config.drain_timeout = absl::Seconds(2);
    config.options_timeout = kIdleTimeout;
    config.idle_timeout = kIdleTimeout;
    config.max_stream_duration = absl::Seconds(20);
    config.write_stall_timeout = absl::Seconds(10);
    config.max_pending_calls = 4;
    config.max_message_bytes = kMaxMessageBytes;
    config.max_audio_bytes = kMaxAudioBytes;
    config.max_audio_seconds = 8;
    config.max_decoded_samples = 200000;
    config.max_music_frames = kMaxMusicFrames;
    config.max_buffered_bytes = kMaxBufferedBytes;
    absl::StatusOr<std::unique_ptr<bailando::service::DanceServer>> server =
        bailando::service::DanceServer::Start(config, std::move(backend));
    if (!server.ok())
      Violation(absl::StrCat("the server did not start: ", server.status().ToString()));
    h->server = *std::move(server);
    if (absl::Status loaded = h->server->WaitForModel(absl::Seconds(30)); !loaded.ok()) {
      Violation(absl::StrCat("the model did not load: ", loaded.ToString()));
    }
    grpc::ChannelArguments arguments;
    arguments.SetMaxReceiveMessageSize(-1);
    h->channel = grpc::CreateCustomChannel(absl::StrCat("127.0.0.1:", h->server->port()),
                                           grpc::InsecureChannelCredentials(), arguments);
    h->stub = v1::DanceService::NewStub(h->channel);
    StartHangWatchdog();
    g_input_deadline_ns = (Clock::now() + kInputTimeout).time_since_epoch().count();
    g_phase = "the known-good stream (first run)";
    CheckKnownGood(*h);
    g_input_deadline_ns = 0;
    return h;
  }();
  return *harness;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size > 4096) return 0;  // 40 actions need far less; bulk bytes are generated
  Harness& h = GetHarness();
  const Call call = Decode(data, size);
  {
    std::lock_guard<std::mutex> lock(g_report_mu);
    g_current_input = Hex(data, size);
    g_current_call = Describe(call);
  }
  g_input_deadline_ns = (Clock::now() + kInputTimeout).time_since_epoch().count();
  const Expectation expectation = Expect(call);
  g_phase = "the fuzzed call";
  const CallResult result = RunCall(*h.stub, call);
  g_phase = "checking the fuzzed call";
  CheckStatus(call, expectation, result);
  CheckResponses(call, expectation, result);
  ++h.statuses[CodeName(result.status.error_code())];
  g_phase = "waiting for the server to be idle after the fuzzed call";
  WaitUntilIdle(*h.server);
  g_phase = "the known-good stream";
  CheckKnownGood(h);
  g_phase = "waiting for the server to be idle after the known-good stream";
  WaitUntilIdle(*h.server);
  g_input_deadline_ns = 0;
  ++h.executions;
  return 0;
}

#ifdef BAILANDO_FUZZ_STANDALONE_MAIN
namespace {

// Seed inputs written in Decode's layout.
class Seed {
 public:
  // The call's end: 0 half-close, 6 cancel, 7 then `e`: a deadline (e > 0) or idle input (e = 0).
  explicit Seed(int mode, int e = -1) {
    Byte(mode);
    if (e >= 0) Byte(e);
    if (e == 0) Byte(0x5a);
  }
  Seed& Byte(int v) {
    bytes_.push_back(static_cast<char>(v));
    return *this;
  }
  // Byte 1 and ValidOptions' bytes: `om` = 4 * audio + 8 * mutations + 32 * declare (+ 2: every
  // field mutated, + 3: no options); `b` latency, output, sampling; `c` shift; `d` start codes.
  Seed& Options(int om, int b = 0, int c = 0, int d = 0) {
    Byte(om);
    if (om % 4 == 3) return *this;
    Byte(b).Byte(c).Byte(d);
    const int sampling = (b >> 5) & 3;
    if (sampling > 0) Byte(3).Byte(7);  // temperature 1, seed 7
    if (sampling >= 2) Byte(20);        // top_k 21 / top_p 0.21
    return *this;
  }
  Seed& Mutation(int field, std::initializer_list<int> value) {
    Byte(field);
    for (int v : value) Byte(v);
    return *this;
  }
  // op 0 (the stream's kind) or 7 (always features); frames = kFrames[pick]; delta 13-15 = off
  // by -1, +1, +437 floats; pokes (position, edge value index).
  Seed& Features(int pick, int delta = 0, std::vector<std::pair<int, int>> pokes = {}, int op = 0) {
    Byte(op).Byte(pick).Byte(delta).Byte(pick + 1).Byte(0);
    Byte(pokes.empty() ? 0 : pokes.size() == 1 ? 6 : 7);
    pokes.resize(pokes.empty() ? 0 : pokes.size() == 1 ? 1 : 3, {0, 0});
    for (auto [at, value] : pokes) Byte(at & 0xff).Byte(at >> 8).Byte(value);
    return *this;
  }
  // op 0 (the stream's kind) or 8 (always audio), then AudioMessage's kind and its bytes.
  Seed& Audio(int kind, std::initializer_list<int> params, int op = 0) {
    Byte(op).Byte(kind);
    for (int v : params) Byte(v);
    return *this;
  }
  std::string str() const { return bytes_; }

 private:
  std::string bytes_;
};

// The seed corpus: plain valid calls of both kinds and each kind of edge, in Decode's layout.
std::vector<std::string> SeedCorpus() {
  std::vector<std::string> seeds;
  auto add = [&seeds](const Seed& seed) { seeds.push_back(seed.str()); };
  constexpr int kFeat = 0, kAudio = 4, kDeclare = 32, kDeclareMore = 64, kDeclareLess = 96;
  // Feature streams.
  add(Seed(0).Options(kFeat).Features(2).Features(3));                          // 5 frames
  add(Seed(0).Options(kFeat | kDeclare, 1, 3).Features(5).Features(2));         // declared, low
  add(Seed(0).Options(kFeat | kDeclareMore, 0x3c, 2, 0x41).Features(5));        // declared + 1
  add(Seed(0).Options(kFeat | kDeclareLess, 0xf1, 1, 0x81).Features(5));        // declared - 1
  add(Seed(0).Options(kFeat, 0x20, 7, 0xc3).Features(5).Features(7).Byte(13));  // sampled
  add(Seed(0).Options(kFeat, 0x40).Features(5).Features(7));                    // top_k
  add(Seed(0).Options(kFeat, 0x70, 3).Features(4).Features(4));                 // top_p, rotations
  add(Seed(0).Options(kFeat, 0x0c).Features(5));                                // omit both
  add(Seed(0).Options(kFeat).Features(7).Features(7).Features(7));              // too many frames
  add(Seed(0).Options(kFeat).Features(0));                                      // 1 frame
  add(Seed(0).Options(kFeat).Features(4, 13).Features(2));                      // a float short
  add(Seed(0).Options(kFeat).Features(4, 14));                                  // a float extra
  add(Seed(0).Options(kFeat).Features(4, 15));                                  // 437 extra
  add(Seed(0).Options(kFeat).Features(6));                                      // no floats
  for (int value = 0; value < 8; ++value) {
    add(Seed(0).Options(kFeat).Features(4, 0, {{100 + 400 * value, value}}));  // an edge float
  }
  add(Seed(0).Options(kFeat).Features(3).Features(4, 0, {{1, 0}, {2, 1}, {900, 2}}));
  add(Seed(0).Options(kFeat).Features(5).Byte(10).Byte(0).Byte(0).Byte(0));  // options twice
  add(Seed(0).Options(kFeat).Features(5).Byte(11));                          // an empty message
  add(Seed(0).Options(kFeat).Features(5).Audio(6, {1, 0, 64, 0}, 8));        // audio in features
  add(Seed(0).Options(kFeat).Byte(13).Features(5));                          // half-close first
  add(Seed(0).Options(kFeat));                                               // options only
  add(Seed(0).Options(kFeat).Features(5).Byte(15).Byte(19).Features(5));     // a pause
  // Options edges: one field set to each of its edge values.
  for (int field = 0; field < 12; ++field) {
    for (int value = 0; value < 13; ++value) {
      Seed seed(0);
      seed.Options(kFeat | 8);
      if (field == 10 || ((field == 2 || field == 3) && value % 8 == 7)) {  // a 64-bit value
        seed.Mutation(field, {value, 0x11, 0x22, 0x33, 0x44, 0x55, 0x66, 0x77, 0x88});
      } else {
        seed.Mutation(field, {value});
      }
      add(seed.Features(5).Features(2));
    }
  }
  add(Seed(0).Options(kFeat | 2, 0, 0, 0).Features(5));  // 12 mutations
  add(Seed(0).Options(3).Features(5));                   // no options: features first
  add(Seed(0).Options(3).Audio(0, {0, 0}, 8));           // no options: audio first
  add(Seed(0).Options(3).Byte(10));                      // no options: options later
  // Audio streams: the WAV (kind 0, 1, 2 with length 0 = the rest), in chunks, edges.
  add(Seed(0).Options(kAudio).Audio(0, {0, 0}));  // in one message
  add(Seed(0).Options(kAudio, 1).Audio(1, {0, 0x20}).Audio(2, {0, 0x20}).Audio(0, {0, 0}));
  add(Seed(0).Options(kAudio).Audio(0, {0, 0}).Audio(6, {1, 0, 0, 0}));  // + empty
  add(Seed(0).Options(kAudio).Audio(0, {0, 0x10}));                      // truncated
  add(Seed(0).Options(kAudio).Audio(0, {0, 0}).Audio(0, {0, 0x10}));     // + garbage
  for (int len : {0, 4, 12, 20, 36, 43, 44, 60}) add(Seed(0).Options(kAudio).Audio(3, {len}));
  for (int field = 0; field < 9; ++field) {
    for (int value = 0; value < 13; ++value) {
      add(Seed(0).Options(kAudio).Audio(4, {field, value, 0}));
      if (value % 4 == 0) add(Seed(0).Options(kAudio).Audio(4, {field, value, 1, 0x80, 0x02}));
    }
  }
  for (int magic = 0; magic < 7; ++magic) {
    add(Seed(0).Options(kAudio).Audio(5, {magic, 0x00, 0x02, magic, 0}));
  }
  add(Seed(0).Options(kAudio).Audio(6, {1, 0, 0, 0x20}));               // garbage
  add(Seed(0).Options(kAudio).Audio(6, {1, 0, 0, 0}));                  // an empty chunk only
  add(Seed(0).Options(kAudio));                                         // no audio at all
  add(Seed(0).Options(kAudio).Audio(7, {3, 9}));                        // over max_message_bytes
  add(Seed(0).Options(kAudio).Audio(0, {0, 0}).Features(5, 0, {}, 7));  // features in audio
  add(Seed(0).Options(kAudio | kDeclare).Audio(0, {0, 0}));             // music_frames, audio
  for (int i = 0; i < 3; ++i) {  // over max_audio_bytes in chunks under max_message_bytes
    add(Seed(0)
            .Options(kAudio)
            .Audio(0, {0, 0})
            .Audio(6, {1, 0, 0xff, 0x7f})
            .Audio(6, {2, 0, 0xff, 0x7f})
            .Audio(6, {3, 0, 0xff, 0x3f + i}));
  }
  // Client ends: cancel at the end, at points in between, short deadlines, idle input.
  add(Seed(6).Options(kFeat).Features(5).Features(5));
  add(Seed(6).Options(kAudio).Audio(0, {0, 0}));
  for (int wait = 0; wait < 16; ++wait) {
    add(Seed(0).Options(kFeat).Features(5).Byte(14).Byte(wait).Features(5));
    add(Seed(0).Options(kFeat).Features(5).Features(5).Byte(13).Byte(14).Byte(wait));
    add(Seed(0).Options(kAudio).Audio(0, {0, 0}).Byte(13).Byte(14).Byte(wait));
  }
  for (int e : {1, 2, 5, 20, 63}) {
    add(Seed(7, e).Options(kFeat).Features(5).Features(5));
    add(Seed(7, e).Options(kAudio).Audio(0, {0, 0}));
  }
  add(Seed(7, 0).Options(kFeat).Features(5));  // idle input: the idle timeout ends it
  add(Seed(7, 0).Options(3));                  // no options: the options timeout
  return seeds;
}

std::string Mutate(std::string input, std::mt19937_64& rng) {
  const int edits = 1 + static_cast<int>(rng() % 4);
  for (int i = 0; i < edits; ++i) {
    const size_t at = input.empty() ? 0 : rng() % (input.size() + 1);
    switch (rng() % 5) {
      case 0:  // overwrite a byte
        if (at < input.size()) input[at] = static_cast<char>(rng());
        break;
      case 1:  // insert a byte
        input.insert(input.begin() + static_cast<std::ptrdiff_t>(at), static_cast<char>(rng()));
        break;
      case 2:  // erase a byte
        if (at < input.size()) input.erase(at, 1);
        break;
      case 3:  // truncate
        input.resize(at);
        break;
      case 4:  // a small value (most choices are small numbers)
        if (at < input.size()) input[at] = static_cast<char>(rng() % 16);
        break;
    }
  }
  return input;
}

void RunOne(const std::string& input) {
  LLVMFuzzerTestOneInput(reinterpret_cast<const uint8_t*>(input.data()), input.size());
}

}  // namespace

int main(int argc, char** argv) {
  double seconds = 20;
  uint64_t seed =
      static_cast<uint64_t>(std::chrono::system_clock::now().time_since_epoch().count());
  std::string seeds_dir;
  std::vector<std::string> files;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--seconds" && i + 1 < argc) {
      seconds = std::atof(argv[++i]);
    } else if (arg == "--seed" && i + 1 < argc) {
      seed = std::strtoull(argv[++i], nullptr, 10);
    } else if (arg == "--write-seeds" && i + 1 < argc) {
      seeds_dir = argv[++i];
    } else if (arg == "--help" || (!arg.empty() && arg[0] == '-')) {
      std::fprintf(stderr,
                   "usage: %s [--seconds N] [--seed S] [--write-seeds DIR] [FILE...]\n"
                   "  no FILE: the seed corpus, then mutated seeds and random inputs for N s\n"
                   "  FILE...: replay these inputs (e.g. libFuzzer crash files)\n",
                   argv[0]);
      return arg == "--help" ? 0 : 2;
    } else {
      files.push_back(arg);
    }
  }
  const std::vector<std::string> seeds = SeedCorpus();
  if (!seeds_dir.empty()) {
    for (size_t i = 0; i < seeds.size(); ++i) {
      std::ofstream out(absl::StrCat(seeds_dir, "/seed-", i), std::ios::binary);
      out << seeds[i];
      if (!out) {
        std::fprintf(stderr, "cannot write into %s\n", seeds_dir.c_str());
        return 2;
      }
    }
    std::printf("wrote %zu seeds into %s\n", seeds.size(), seeds_dir.c_str());
    return 0;
  }
  const auto start = Clock::now();
  Harness& h = GetHarness();
  if (!files.empty()) {
    for (const std::string& file : files) {
      std::ifstream in(file, std::ios::binary);
      if (!in) {
        std::fprintf(stderr, "cannot read %s\n", file.c_str());
        return 2;
      }
      RunOne(std::string(std::istreambuf_iterator<char>(in), {}));
    }
    std::printf("request_stream_fuzzer: %zu inputs replayed, no violation\n", files.size());
    return 0;
  }
  std::mt19937_64 rng(seed);
  for (const std::string& input : seeds) RunOne(input);
  int64_t mutated = 0, random = 0;
  const auto end = start + std::chrono::duration<double>(seconds);
  while (Clock::now() < end) {
    if (rng() % 2 == 0) {
      RunOne(Mutate(seeds[rng() % seeds.size()], rng));
      ++mutated;
    } else {
      std::string input(1 + rng() % 256, '\0');
      for (char& c : input) c = static_cast<char>(rng() % 4 == 0 ? rng() : rng() % 16);
      RunOne(input);
      ++random;
    }
  }
  const double elapsed = std::chrono::duration<double>(Clock::now() - start).count();
  std::printf(
      "request_stream_fuzzer: %lld executions (%zu seeds, %lld mutated, %lld random) in %.1f s, "
      "seed %llu, no violation\n  statuses:",
      static_cast<long long>(h.executions), seeds.size(), static_cast<long long>(mutated),
      static_cast<long long>(random), elapsed, static_cast<unsigned long long>(seed));
  for (const auto& [name, count] : h.statuses) {
    std::printf(" %s %lld", name.c_str(), static_cast<long long>(count));
  }
  std::printf("\n");
  // Exit without destroying the server (a static the fuzzer shares): the process ends here.
  std::fflush(stdout);
  std::_Exit(0);
}
#endif  // BAILANDO_FUZZ_STANDALONE_MAIN
