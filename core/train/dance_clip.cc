// Clip validation, alignment and the world <-> model space conversions.
#include "core/train/dance_clip.h"

#include <cmath>

#include "absl/strings/str_cat.h"

namespace bailando::train {

absl::Status ValidateClip(const DanceClip& clip) {
  auto bad = [&](const std::string& what) {
    return absl::InvalidArgumentError(absl::StrCat(clip.name, ": ", what));
  };
  if (clip.num_frames <= 0 || clip.num_music_frames <= 0) {
    return bad(absl::StrCat(clip.num_frames, " dance frames and ", clip.num_music_frames,
                            " music frames"));
  }
  if (static_cast<int64_t>(clip.joints.size()) != clip.num_frames * kPoseChannels) {
    return bad(absl::StrCat("dance has ", clip.joints.size(), " values, expected ", clip.num_frames,
                            " x 24 x 3"));
  }
  if (static_cast<int64_t>(clip.music.size()) != clip.num_music_frames * kMusicFeatureDim) {
    return bad(absl::StrCat("music has ", clip.music.size(), " values, expected ",
                            clip.num_music_frames, " x ", kMusicFeatureDim));
  }
  if (!clip.beat60.empty() && static_cast<int64_t>(clip.beat60.size()) != clip.num_frames) {
    return bad(absl::StrCat("beat60 has ", clip.beat60.size(), " values for ", clip.num_frames,
                            " dance frames"));
  }
  for (size_t i = 0; i < clip.joints.size(); ++i) {
    if (!std::isfinite(clip.joints[i])) {
      return bad(absl::StrCat("dance frame ", i / kPoseChannels, ", joint ",
                              (i % kPoseChannels) / 3, " is not finite"));
    }
    if (std::fabs(clip.joints[i]) > 1.0e4f) {
      return bad(absl::StrCat("dance frame ", i / kPoseChannels, ", joint ",
                              (i % kPoseChannels) / 3, " is at ", clip.joints[i],
                              " m: positions must be in metres"));
    }
  }
  for (size_t i = 0; i < clip.music.size(); ++i) {
    if (!std::isfinite(clip.music[i])) {
      return bad(absl::StrCat("music frame ", i / kMusicFeatureDim, ", feature ",
                              i % kMusicFeatureDim, " is not finite"));
    }
  }
  for (size_t i = 0; i < clip.beat60.size(); ++i) {
    if (clip.beat60[i] != 0.0f && clip.beat60[i] != 1.0f) {
      return bad(absl::StrCat("beat60[", i, "] = ", clip.beat60[i], ", expected 0 or 1"));
    }
  }
  return absl::OkStatus();
}

absl::Status AlignClip(DanceClip* clip, int64_t min_music_frames) {
  const int64_t n = std::min(clip->num_music_frames, clip->num_frames / kFramesPerCode);
  if (n < min_music_frames) {
    return absl::OutOfRangeError(absl::StrCat(
        clip->name, ": ", clip->num_music_frames, " music frames and ", clip->num_frames,
        " dance frames give ", n, " aligned music frames (", n * kFramesPerCode,
        " dance frames); at least ", min_music_frames, " are needed"));
  }
  const int64_t t = n * kFramesPerCode;
  if (!clip->beat60.empty()) {
    const int64_t have = static_cast<int64_t>(clip->beat60.size());
    if (have + kFramesPerCode < t) {
      return absl::InvalidArgumentError(absl::StrCat(clip->name, ": the 60 fps beat column has ",
                                                     have, " frames, the dance ", t));
    }
    clip->beat60.resize(t, clip->beat60.back());
  }
  clip->joints.resize(t * kPoseChannels);
  clip->music.resize(n * kMusicFeatureDim);
  clip->num_frames = t;
  clip->num_music_frames = n;
  return absl::OkStatus();
}

std::vector<float> WorldToModelSpace(absl::Span<const float> joints, int64_t frames) {
  std::vector<float> pose(joints.begin(), joints.end());
  for (int64_t f = 0; f < frames; ++f) {
    float* p = pose.data() + f * kPoseChannels;
    for (int j = 1; j < kNumJoints; ++j) {
      for (int c = 0; c < 3; ++c) p[3 * j + c] -= p[c];
    }
  }
  // Root velocity from the world root positions (joint 0 of the input).
  for (int64_t f = 0; f < frames; ++f) {
    for (int c = 0; c < 3; ++c) {
      float v;
      if (f + 1 < frames) {
        v = joints[(f + 1) * kPoseChannels + c] - joints[f * kPoseChannels + c];
      } else {
        v = frames >= 2 ? joints[f * kPoseChannels + c] - joints[(f - 1) * kPoseChannels + c]
                        : 0.0f;
      }
      pose[f * kPoseChannels + c] = v;
    }
  }
  return pose;
}

std::vector<float> ModelSpaceToWorldJoints(absl::Span<const float> pose, int64_t frames,
                                           const float root0[3]) {
  std::vector<float> world(pose.begin(), pose.end());
  float root[3] = {root0[0], root0[1], root0[2]};
  for (int64_t f = 0; f < frames; ++f) {
    float* p = world.data() + f * kPoseChannels;
    const float velocity[3] = {p[0], p[1], p[2]};
    for (int c = 0; c < 3; ++c) p[c] = root[c];
    for (int j = 1; j < kNumJoints; ++j) {
      for (int c = 0; c < 3; ++c) p[3 * j + c] += root[c];
    }
    for (int c = 0; c < 3; ++c) root[c] += velocity[c];
  }
  return world;
}

}  // namespace bailando::train
