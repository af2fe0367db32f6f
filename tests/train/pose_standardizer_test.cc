// The pose standardisation folds into the plain VQ-VAE: the decoder exactly, the encoder away from
// the sequence ends.
#include "core/train/pose_standardizer.h"

#include <gtest/gtest.h>

namespace bailando::train {
namespace {

TEST(PoseStandardizer, FitsMeanAndStdAndLeavesConstantChannelsAlone) {
  torch::Tensor a =
      torch::stack({torch::tensor({1.0f, 5.0f, 0.0f}), torch::tensor({3.0f, 5.0f, 0.0f})});
  PoseStandardizer s = PoseStandardizer::Fit({a});
  EXPECT_TRUE(torch::allclose(s.mean(), torch::tensor({2.0f, 0.0f, 0.0f})));
  EXPECT_TRUE(torch::allclose(s.std(), torch::tensor({1.0f, 1.0f, 1.0f})));
  torch::Tensor x = a.unsqueeze(0);
  EXPECT_TRUE(torch::allclose(s.Denormalize(s.Normalize(x)), x));
}

TEST(PoseStandardizer, FoldingReproducesTheStandardisedNetwork) {
  torch::manual_seed(1);
  model::VqvaeConfig config;
  config.width = 16;
  config.emb_width = 8;
  config.l_bins = 8;
  config.depth = 2;
  model::VQVAE vq(config, 45, /*with_root_decoder=*/false);
  const int64_t t = 512;  // 64 codes
  torch::Tensor x = 0.3f + 0.1f * torch::randn({2, t, 45});
  PoseStandardizer s = PoseStandardizer::Fit({x[0], x[1]});
  torch::NoGradGuard no_grad;
  torch::Tensor latent =
      vq->encoders[0]->as<model::Encoder>()->forward(s.Normalize(x).permute({0, 2, 1})).back();
  torch::Tensor decoded = s.Denormalize(vq->DecodeLatent(latent));
  s.Fold(*vq);
  torch::Tensor folded_latent = vq->EncodeLatent(x);
  torch::Tensor folded_decoded = vq->DecodeLatent(latent);
  EXPECT_LT((folded_decoded - decoded).abs().max().item<double>(), 1e-5);
  // Away from the ends (where the first conv reads its zero padding) the latents agree; 16 codes
  // are more than the encoder's receptive field.
  const int64_t codes = latent.size(2);
  torch::Tensor inner = (folded_latent - latent).narrow(2, 16, codes - 32).abs().max();
  EXPECT_LT(inner.item<double>(), 1e-4);
  EXPECT_GT((folded_latent - latent).abs().max().item<double>(), 1e-4)
      << "the padding should make the ends differ";
}

}  // namespace
}  // namespace bailando::train
