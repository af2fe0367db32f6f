// The music front end's reference data (tests/data/features*, tests/data/audio; README there):
// one clip at one profile, its meta.json and its arrays. Intermediates that the data stores only
// as columns of features.npy (mfcc, mfcc_delta, chroma_cqt, onset_env, beats_onehot, tempogram)
// are sliced out of it; the resampled signal comes from audio.npy where it is stored, else from
// decoding the clip, checked against meta.json's SHA-256.
#pragma once

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/types/span.h"
#include "core/audio/music_features.h"
#include "core/common/npy.h"
#include "nlohmann/json.hpp"

namespace bailando::audio::testing {

// synth120 (FLAC, 44.1 kHz), media_threat_80s_8s (FLAC, 48 kHz), clicks_sparse_3840 (WAV).
const std::vector<std::string>& ReferenceClips();
std::string ReferenceAudioPath(const std::string& clip);  // absolute path of the input file

class ReferenceClip {
 public:
  // Reads meta.json of features/<clip> (7.5 fps) or features60/<clip> (60 fps).
  static absl::StatusOr<ReferenceClip> Load(FeatureProfile profile, const std::string& clip);

  const nlohmann::json& meta() const { return meta_; }
  const std::string& dir() const { return dir_; }  // absolute
  // Whether the folder stores <name>.npy (meta.json "arrays").
  bool Stores(const std::string& name) const;
  // <name>.npy, or its slice of features.npy in the original (rows, T) layout as float64.
  absl::StatusOr<NpyArray> Array(const std::string& name) const;
  absl::StatusOr<std::vector<double>> Values(const std::string& name) const;
  // The MonoLoader-equivalent signal (float32, (N,)) the DSP starts from.
  absl::StatusOr<std::vector<float>> Signal() const;

 private:
  ReferenceClip(FeatureProfile profile, std::string clip, std::string dir, nlohmann::json meta)
      : profile_(profile), clip_(std::move(clip)), dir_(std::move(dir)), meta_(std::move(meta)) {}

  FeatureProfile profile_;
  std::string clip_;
  std::string dir_;
  nlohmann::json meta_;
};

// Lower-case hex SHA-256 of `bytes` (OpenSSL).
std::string Sha256Hex(absl::Span<const uint8_t> bytes);

// max |a - b| over all elements; +inf if the sizes differ, and NaN anywhere counts as a failure.
double MaxAbsDiff(absl::Span<const double> a, absl::Span<const double> b);

template <typename T>
std::vector<double> ToDoubles(const std::vector<T>& v) {
  return std::vector<double>(v.begin(), v.end());
}

}  // namespace bailando::audio::testing
