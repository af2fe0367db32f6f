// Access to the front end's reference data (see reference_data.h).
#include "tests/audio/reference_data.h"

#include <openssl/evp.h>

#include <cmath>
#include <limits>
#include <map>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/common/constants.h"
#include "core/common/status_macros.h"
#include "tests/support/test_data.h"

namespace bailando::audio::testing {
namespace {

// Intermediates that are column ranges of features.npy: [begin, end) and whether the original
// array is 1-D (T,) rather than (end - begin, T).
struct FeatureSlice {
  int begin, end;
  bool one_dimensional;
};

const std::map<std::string, FeatureSlice>& FeatureSlices() {
  static const auto* slices = new std::map<std::string, FeatureSlice>{
      {"mfcc", {kMfccColumn, kMfccDeltaColumn, false}},
      {"mfcc_delta", {kMfccDeltaColumn, kChromaColumn, false}},
      {"chroma_cqt", {kChromaColumn, kOnsetColumn, false}},
      {"onset_env", {kOnsetColumn, kBeatColumn, true}},
      {"beats_onehot", {kBeatColumn, kTempogramColumn, true}},
      {"tempogram", {kTempogramColumn, kMusicFeatureDim, false}},
  };
  return *slices;
}

}  // namespace

const std::vector<std::string>& ReferenceClips() {
  static const std::vector<std::string> clips = {"synth120", "media_threat_80s_8s",
                                                 "clicks_sparse_3840"};
  return clips;
}

std::string ReferenceAudioPath(const std::string& clip) {
  return bailando::testing::TestDataPath(
      absl::StrCat("audio/", clip, clip == "clicks_sparse_3840" ? ".wav" : ".flac"));
}

absl::StatusOr<ReferenceClip> ReferenceClip::Load(FeatureProfile profile, const std::string& clip) {
  const std::string relative =
      absl::StrCat(profile == FeatureProfile::k60Fps ? "features60/" : "features/", clip);
  ASSIGN_OR_RETURN(nlohmann::json meta, bailando::testing::ReadTestJson(relative + "/meta.json"));
  if (!meta.contains("arrays") || !meta["arrays"].is_array()) {
    return absl::InvalidArgumentError(absl::StrCat(relative, "/meta.json: no \"arrays\" list"));
  }
  return ReferenceClip(profile, clip, bailando::testing::TestDataPath(relative), std::move(meta));
}

bool ReferenceClip::Stores(const std::string& name) const {
  for (const auto& stored : meta_["arrays"]) {
    if (stored.get<std::string>() == name) return true;
  }
  return false;
}

absl::StatusOr<NpyArray> ReferenceClip::Array(const std::string& name) const {
  const auto slice = FeatureSlices().find(name);
  if (Stores(name) || slice == FeatureSlices().end()) {
    // Listed arrays must exist; an array that is neither listed nor a slice fails here too,
    // naming the file the test asked for.
    return ReadNpy(absl::StrCat(dir_, "/", name, ".npy"));
  }
  ASSIGN_OR_RETURN(const NpyArray features, ReadNpy(dir_ + "/features.npy"));
  if (features.shape.size() != 2 || features.shape[1] != kMusicFeatureDim) {
    return absl::InvalidArgumentError(
        absl::StrCat(dir_, "/features.npy: shape ", features.ShapeString()));
  }
  const int64_t frames = features.shape[0];
  const std::vector<double> all = features.ToDouble();
  const FeatureSlice& s = slice->second;
  const int rows = s.end - s.begin;
  std::vector<double> out(static_cast<size_t>(rows) * frames);
  for (int r = 0; r < rows; ++r) {
    for (int64_t t = 0; t < frames; ++t)
      out[r * frames + t] = all[t * kMusicFeatureDim + s.begin + r];
  }
  return MakeNpy(
      out, s.one_dimensional ? std::vector<int64_t>{frames} : std::vector<int64_t>{rows, frames});
}

absl::StatusOr<std::vector<double>> ReferenceClip::Values(const std::string& name) const {
  ASSIGN_OR_RETURN(const NpyArray array, Array(name));
  return array.ToDouble();
}

absl::StatusOr<std::vector<float>> ReferenceClip::Signal() const {
  if (Stores("audio")) {
    ASSIGN_OR_RETURN(const NpyArray audio, Array("audio"));
    return audio.ToFloat();
  }
  ASSIGN_OR_RETURN(const DecodedAudio decoded, DecodeAudioFile(ReferenceAudioPath(clip_)));
  ASSIGN_OR_RETURN(
      std::vector<float> signal,
      ResampleLikeEssentia(decoded.samples, decoded.sample_rate, ProfileSampleRate(profile_)));
  const std::string digest = Sha256Hex(absl::MakeConstSpan(
      reinterpret_cast<const uint8_t*>(signal.data()), signal.size() * sizeof(float)));
  if (!meta_.contains("audio_sha256") || digest != meta_["audio_sha256"].get<std::string>()) {
    return absl::DataLossError(absl::StrCat(
        dir_, ": the decoded and resampled ", clip_, " (", signal.size(),
        " samples) does not hash to meta.json's audio_sha256; the resampler is not bit-exact"));
  }
  return signal;
}

std::string Sha256Hex(absl::Span<const uint8_t> bytes) {
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int length = 0;
  EVP_Digest(bytes.data(), bytes.size(), digest, &length, EVP_sha256(), nullptr);
  std::string hex;
  for (unsigned int i = 0; i < length; ++i) absl::StrAppendFormat(&hex, "%02x", digest[i]);
  return hex;
}

double MaxAbsDiff(absl::Span<const double> a, absl::Span<const double> b) {
  if (a.size() != b.size()) return std::numeric_limits<double>::infinity();
  double m = 0.0;
  for (size_t i = 0; i < a.size(); ++i) {
    const double d = std::fabs(a[i] - b[i]);
    if (!(d <= m)) m = d;  // NaN propagates as a failure
  }
  return m;
}

}  // namespace bailando::audio::testing
