// The EMA codebook: initialisation from data, running means, restarts of dead codes, the commitment
// loss and the straight-through gradient.
#include "core/train/ema_codebook.h"

#include <gtest/gtest.h>

namespace bailando::train {
namespace {

// Two tight clusters around (+1, 0) and (-1, 0), width 2, as (1, 2, T).
torch::Tensor TwoClusters(int64_t t) {
  torch::Tensor x = torch::zeros({1, 2, t});
  for (int64_t i = 0; i < t; ++i)
    x[0][0][i] = (i % 2 == 0 ? 1.0f : -1.0f) + 0.01f * static_cast<float>(i % 5);
  return x;
}

TEST(EmaCodebook, InitialisesFromTheBatchAndConvergesToClusterMeans) {
  torch::manual_seed(3);
  model::BottleneckBlock block(2, 2);
  EmaCodebook codebook(block.get(), /*mu=*/0.9);
  EXPECT_FALSE(codebook.initialised());
  torch::Tensor x = TwoClusters(40);
  codebook.Forward(x, /*update=*/true);
  EXPECT_TRUE(codebook.initialised());
  for (int i = 0; i < 200; ++i) codebook.Forward(x, /*update=*/true);
  EmaCodebook::Result r = codebook.Forward(x, /*update=*/false);
  // The used codes sit at the cluster means (1.02 / -0.98 averaged over the 5 offsets, 0 in y).
  torch::Tensor chosen = torch::embedding(block->k, r.codes.view({-1}));  // (40, 2)
  EXPECT_NEAR(chosen[0][0].item<double>(), 1.0 + 0.01 * (0 + 2 + 4 + 1 + 3) / 5.0, 1e-3);
  EXPECT_NEAR(chosen[1][0].item<double>(), -1.0 + 0.01 * (1 + 3 + 0 + 2 + 4) / 5.0, 1e-3);
  EXPECT_NE(r.codes[0][0].item<int64_t>(), r.codes[0][1].item<int64_t>());
  EXPECT_EQ(r.stats.used, 2);  // both clusters in use
  EXPECT_NEAR(r.stats.perplexity, 2.0, 1e-3);
  EXPECT_LT(r.stats.fit, 1e-3);
}

TEST(EmaCodebook, DeadCodesRestartAtBatchVectors) {
  torch::manual_seed(4);
  model::BottleneckBlock block(3, 2);
  EmaCodebook codebook(block.get(), 0.5);
  torch::Tensor x = TwoClusters(12);
  codebook.Forward(x, true);
  // Put code 2 far away: nothing is assigned to it, its count decays below 1 and it restarts.
  {
    torch::NoGradGuard g;
    block->k[2] = torch::tensor({50.0f, 50.0f});
  }
  for (int i = 0; i < 6; ++i) codebook.Forward(x, true);
  EXPECT_LT(block->k[2].abs().max().item<double>(), 2.0)
      << "the dead code was not restarted near the data";
}

TEST(EmaCodebook, CommitLossAndStraightThroughGradient) {
  torch::manual_seed(5);
  model::BottleneckBlock block(2, 2);
  EmaCodebook codebook(block.get(), 0.99);
  torch::Tensor x = TwoClusters(8);
  codebook.Forward(x, true);
  {
    torch::NoGradGuard g;
    block->k.copy_(torch::tensor({1.0f, 0.0f, -1.0f, 0.0f}).view({2, 2}));
  }
  torch::Tensor input = x.clone().set_requires_grad(true);
  EmaCodebook::Result r = codebook.Forward(input, /*update=*/false);
  // commit = ||sg[q] - x||^2 / numel with q the nearest of (+-1, 0).
  torch::Tensor q = torch::where(x.select(1, 0) > 0, torch::ones({1, 8}), -torch::ones({1, 8}));
  const double expected = (x.select(1, 0) - q).pow(2).sum().item<double>() / 16.0;
  EXPECT_NEAR(r.commit_loss.item<double>(), expected, 1e-7);
  // Forward values are the codes; the gradient passes straight through.
  EXPECT_NEAR(r.quantised[0][0][1].item<double>(), -1.0, 1e-6);
  r.quantised.sum().backward();
  EXPECT_TRUE(torch::allclose(input.grad(), torch::ones_like(x)));
}

TEST(EmaCodebook, StateRoundTrips) {
  torch::manual_seed(6);
  model::BottleneckBlock block(4, 2), block2(4, 2);
  EmaCodebook a(block.get(), 0.9), b(block2.get(), 0.9);
  a.Forward(TwoClusters(10), true);
  std::map<std::string, torch::Tensor> state;
  for (auto& [name, t] : a.State("cb.")) state.emplace(name, t);
  ASSERT_TRUE(b.RestoreState(state, "cb.").ok());
  EXPECT_TRUE(b.initialised());
  EXPECT_FALSE(b.RestoreState({}, "cb.").ok());
}

}  // namespace
}  // namespace bailando::train
