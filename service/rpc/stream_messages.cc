// Proto builders for generation streams.
#include "service/rpc/stream_messages.h"

namespace bailando::service {

v1::StreamHeader MakeStreamHeader(const ModelInfo& model, const StreamOptions& options,
                                  int64_t expected_frames) {
  v1::StreamHeader header;
  header.set_fps(kDanceFps);
  header.set_music_fps(kMusicFps);
  header.set_frames_per_code(static_cast<int32_t>(model.frames_per_code));
  for (const char* name : kSmplJointNames) header.add_joint_names(name);
  FillSkeleton(model.rest_skeleton, header.mutable_skeleton());
  v1::CoordinateSystem* coordinates = header.mutable_coordinates();
  coordinates->set_units("metres");
  coordinates->set_up_axis("+y");
  coordinates->set_positions("world");
  coordinates->set_root(
      "pelvis integrated from the model's per-frame velocity, starting at the origin at frame 0 "
      "(p[0] = 0, p[i] = p[i-1] + v[i-1])");
  header.set_expected_frames(expected_frames);
  header.set_model(model.name);
  header.set_start_code_up(options.session.start_up.value_or(model.default_start_up));
  header.set_start_code_down(options.session.start_down.value_or(model.default_start_down));
  header.set_shift(options.session.shift);
  header.set_latency_mode(options.low_latency ? v1::LATENCY_MODE_LOW : v1::LATENCY_MODE_EXACT);
  header.set_cleanup(CleanupToProto(options.cleanup));
  const SamplingOptions& sampling = options.session.sampling;
  header.set_temperature(static_cast<float>(sampling.temperature));
  header.set_top_k(sampling.top_k);
  header.set_top_p(static_cast<float>(sampling.top_p));
  header.set_seed(sampling.seed);
  // A live stream runs until the client half-closes (expected_frames stays 0); the caller adds
  // the front end's delay.
  header.set_live(options.live());
  return header;
}

void FillSkeleton(const motion::RestSkeleton& skeleton, v1::Skeleton* out) {
  for (int j = 0; j < kNumJoints; ++j) {
    out->add_joint_names(kSmplJointNames[j]);
    out->add_parents(kSmplParents[j]);
    for (double v : skeleton.offsets[j]) out->add_rest_offsets(static_cast<float>(v));
  }
  out->set_quaternion_order("x,y,z,w");
  out->set_convention(
      "local rotation of each joint in its parent's frame (active, unit quaternion); "
      "R_world[j] = R_world[parent] * R_local[j]; p[child] = p[j] + R_world[j] * "
      "rest_offset[child]; "
      "p[root] = root_position; metres, +y up, rest pose a T-pose facing +z");
}

void FillMotionChunk(const StreamingDecoder::Chunk& chunk, const StreamOptions& options,
                     int64_t frames_per_code, const motion::CleanedMotion* cleaned,
                     v1::MotionChunk* out) {
  out->set_first_frame(chunk.first_frame);
  out->set_num_frames(static_cast<int32_t>(chunk.num_frames));
  out->set_first_code(frames_per_code > 0 ? chunk.first_frame / frames_per_code : 0);
  if (!options.omit_joints) {
    const std::vector<float>& joints = cleaned != nullptr ? cleaned->joints : chunk.joints;
    out->mutable_joints()->Add(joints.begin(), joints.end());
  }
  if (!options.omit_codes) {
    out->mutable_codes_up()->Add(chunk.codes.up.begin(), chunk.codes.up.end());
    out->mutable_codes_down()->Add(chunk.codes.down.begin(), chunk.codes.down.end());
  }
  if (cleaned != nullptr && cleaned->rotations) {
    const motion::MotionFrames& rotations = *cleaned->rotations;
    out->mutable_local_rotations()->Add(rotations.local_rotations.begin(),
                                        rotations.local_rotations.end());
    out->mutable_root_positions()->Add(rotations.root_positions.begin(),
                                       rotations.root_positions.end());
  }
  if (cleaned != nullptr) {
    out->mutable_foot_contacts()->Add(cleaned->foot_contacts.begin(), cleaned->foot_contacts.end());
  }
}

void AppendBeatTimes(absl::Span<const float> frames, int64_t first_frame,
                     std::vector<double>* times) {
  const size_t n = frames.size() / kMusicFeatureDim;
  for (size_t i = 0; i < n; ++i) {
    if (frames[i * kMusicFeatureDim + kBeatColumn] > 0.5f) {
      times->push_back(static_cast<double>(first_frame + static_cast<int64_t>(i)) / kMusicFps);
    }
  }
}

}  // namespace bailando::service
