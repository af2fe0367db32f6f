// Whole-clip VQ-VAE encoding and batched decoding.
#include "core/train/clip_codes.h"

namespace bailando::train {

ClipCodes EncodeClip(model::SepVQVAERImpl& vqvae, const DanceClip& clip) {
  torch::NoGradGuard no_grad;
  std::vector<float> pose = WorldToModelSpace(clip.joints, clip.num_frames);
  torch::Tensor x =
      torch::from_blob(pose.data(), {1, clip.num_frames, kPoseChannels}, torch::kFloat).clone();
  x.narrow(2, 0, 3).zero_();  // the GPT stage zeroes the root before encoding (mc_gpt_all.py)
  auto [up, down] = vqvae.Encode(x);
  ClipCodes out;
  out.up.assign(up.data_ptr<int64_t>(), up.data_ptr<int64_t>() + up.numel());
  out.down.assign(down.data_ptr<int64_t>(), down.data_ptr<int64_t>() + down.numel());
  return out;
}

torch::Tensor DecodeCodes(model::SepVQVAERImpl& vqvae, const torch::Tensor& up,
                          const torch::Tensor& down) {
  torch::NoGradGuard no_grad;
  return vqvae.Decode(up, down);
}

}  // namespace bailando::train
