// StreamingDecoder: decodes a growing code sequence chunk by chunk with the decoder's receptive
// field as context, carrying the root's running position across chunks. No LibTorch here.
#include <algorithm>

#include "absl/strings/str_cat.h"
#include "core/common/status_macros.h"
#include "core/generation/dance_model.h"
#include "core/generation/pose_decoder.h"
#include "core/model/pose.h"

namespace bailando {
namespace {

class StreamingDecoderImpl final : public StreamingDecoder {
 public:
  StreamingDecoderImpl(std::shared_ptr<const DanceModel> model, const PoseDecoder* decoder,
                       bool low_latency)
      : model_(std::move(model)),
        decoder_(decoder),
        low_latency_(low_latency),
        context_(model_->decode_context_codes()),
        frames_per_code_(model_->info().frames_per_code) {}

  absl::StatusOr<Chunk> Push(const DanceCodes& codes_so_far, bool final) override {
    if (finished_)
      return absl::FailedPreconditionError("StreamingDecoder: Push after the final chunk");
    const int64_t n = static_cast<int64_t>(codes_so_far.up.size());
    if (static_cast<int64_t>(codes_so_far.down.size()) != n) {
      return absl::InvalidArgumentError(absl::StrCat("StreamingDecoder: ", n, " up codes but ",
                                                     codes_so_far.down.size(), " down codes"));
    }
    if (n < known_) {
      return absl::InvalidArgumentError(absl::StrCat(
          "StreamingDecoder: the code sequence shrank from ", known_, " to ", n, " codes"));
    }
    // Keep the new tail; earlier codes are only needed as left context.
    up_.insert(up_.end(), codes_so_far.up.begin() + known_, codes_so_far.up.end());
    down_.insert(down_.end(), codes_so_far.down.begin() + known_, codes_so_far.down.end());
    known_ = n;

    Chunk chunk;
    chunk.first_frame = emitted_ * frames_per_code_;
    const bool to_the_end = final || low_latency_;
    const int64_t ready_end = to_the_end ? n : std::max(emitted_, n - context_);
    if (ready_end <= emitted_) {
      if (final) finished_ = true;
      return chunk;
    }

    // Decode codes [begin, end): the left context is exact (final codes); on the right, exact
    // mode has `context_` codes (or the stream's end), low-latency mode whatever exists.
    const int64_t begin = std::max<int64_t>(0, emitted_ - context_);
    const int64_t end = to_the_end ? n : std::min(n, ready_end + context_);
    auto window = [&](const std::vector<int64_t>& codes) {
      return absl::MakeConstSpan(codes.data() + (begin - kept_from_),
                                 static_cast<size_t>(end - begin));
    };
    ASSIGN_OR_RETURN(std::vector<float> pose,
                     decoder_->DecodeModelSpace(window(up_), window(down_)));

    const int64_t frames = (ready_end - emitted_) * frames_per_code_;
    float* first = pose.data() + (emitted_ - begin) * frames_per_code_ * kPoseChannels;
    if (low_latency_) BlendIn(pose, first - kPoseChannels, first, frames, emitted_ > begin);
    chunk.num_frames = frames;
    chunk.joints.resize(static_cast<size_t>(frames * kPoseChannels));
    model::ModelSpaceToWorld(first, frames, root_, chunk.joints.data());
    chunk.codes.up.assign(up_.begin() + (emitted_ - kept_from_),
                          up_.begin() + (ready_end - kept_from_));
    chunk.codes.down.assign(down_.begin() + (emitted_ - kept_from_),
                            down_.begin() + (ready_end - kept_from_));
    emitted_ = ready_end;
    if (final) finished_ = true;

    const int64_t keep = std::max<int64_t>(0, emitted_ - context_);
    if (keep - kept_from_ > 1024) {
      up_.erase(up_.begin(), up_.begin() + (keep - kept_from_));
      down_.erase(down_.begin(), down_.begin() + (keep - kept_from_));
      kept_from_ = keep;
    }
    return chunk;
  }

  int64_t frames_emitted() const override { return emitted_ * frames_per_code_; }

 private:
  // Low-latency mode: the previous chunk's last frame was decoded without the codes that exist
  // now, and this decode of it differs, so the new chunk would start with a jump (measured on the
  // demo model, one code per chunk: the largest joint step at code edges averaged 9.4 m/s against
  // 1.8 m/s inside a code). The difference between the frame as sent and as decoded now
  // (`redecoded`, model space) is added to the new frames, fading out over one code's frames, so
  // that the motion continues from what was sent. Then the new chunk's last frame is kept.
  void BlendIn(const std::vector<float>& pose, const float* redecoded, float* frames,
               int64_t num_frames, bool have_redecoded) {
    if (!last_sent_.empty() && have_redecoded && redecoded >= pose.data()) {
      const int64_t blend = std::min<int64_t>(num_frames, frames_per_code_);
      for (int64_t k = 0; k < blend; ++k) {
        const float weight = 1.0f - static_cast<float>(k + 1) / static_cast<float>(blend + 1);
        float* frame = frames + k * kPoseChannels;
        for (int c = 0; c < kPoseChannels; ++c) frame[c] += weight * (last_sent_[c] - redecoded[c]);
      }
    }
    const float* last = frames + (num_frames - 1) * kPoseChannels;
    last_sent_.assign(last, last + kPoseChannels);
  }

  std::shared_ptr<const DanceModel> model_;
  const PoseDecoder* decoder_;
  bool low_latency_;
  int64_t context_;
  int64_t frames_per_code_;
  std::vector<int64_t> up_, down_;  // codes [kept_from_, known_)
  int64_t kept_from_ = 0;
  int64_t known_ = 0;
  int64_t emitted_ = 0;           // codes whose frames have been emitted
  float root_[3] = {0, 0, 0};     // world root position of the next frame to emit
  std::vector<float> last_sent_;  // low latency: the last emitted frame, model space (72,)
  bool finished_ = false;
};

}  // namespace

absl::StatusOr<std::unique_ptr<StreamingDecoder>> StreamingDecoder::Create(
    std::shared_ptr<const DanceModel> model, bool low_latency) {
  if (model == nullptr) return absl::InvalidArgumentError("StreamingDecoder: null model");
  const auto* decoder = dynamic_cast<const PoseDecoder*>(model.get());
  if (decoder == nullptr) {
    return absl::InvalidArgumentError(
        "StreamingDecoder: the model was not loaded by DanceModel::Load");
  }
  return std::unique_ptr<StreamingDecoder>(
      new StreamingDecoderImpl(std::move(model), decoder, low_latency));
}

}  // namespace bailando
