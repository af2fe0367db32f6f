// TD errors, critic and actor losses against hand-computed values (and their gradients).
#include "core/train/actor_critic_loss.h"

#include <gtest/gtest.h>

#include <cmath>

namespace bailando::train {
namespace {

TEST(TdErrors, HandComputedWithGradientsOnlyThroughTheCurrentValue) {
  torch::Tensor values = torch::tensor({1.0f, 2.0f, 3.0f}).view({1, 3}).set_requires_grad(true);
  torch::Tensor rewards = torch::tensor({0.5f, -1.0f}).view({1, 2});
  torch::Tensor td = TdErrors(values, rewards, 0.9);
  // eps_0 = 0.5 + 0.9 * 2 - 1 = 1.3; eps_1 = -1 + 0.9 * 3 - 2 = -0.3
  EXPECT_NEAR(td[0][0].item<double>(), 1.3, 1e-6);
  EXPECT_NEAR(td[0][1].item<double>(), -0.3, 1e-6);
  torch::Tensor loss = CriticLoss(td);
  EXPECT_NEAR(loss.item<double>(), (1.3 * 1.3 + 0.3 * 0.3) / 2, 1e-6);
  loss.backward();
  // d/dv_t of mean(eps^2) = -eps_t (sg[v_{t+1}] carries none): -1.3, +0.3, 0.
  EXPECT_NEAR(values.grad()[0][0].item<double>(), -1.3, 1e-6);
  EXPECT_NEAR(values.grad()[0][1].item<double>(), 0.3, 1e-6);
  EXPECT_EQ(values.grad()[0][2].item<double>(), 0.0);
}

TEST(TdErrors, GammaZeroIsTheRewardMinusTheValue) {
  torch::Tensor td =
      TdErrors(torch::tensor({4.0f, 100.0f}).view({1, 2}), torch::tensor({1.0f}).view({1, 1}), 0.0);
  EXPECT_FLOAT_EQ(td.item<float>(), -3.0f);
  EXPECT_THROW(TdErrors(torch::zeros({1, 3}), torch::zeros({1, 3}), 1.0), c10::Error);
}

TEST(ActorLoss, HandComputedCrossEntropyWeightedByTheDetachedTdError) {
  // Two steps, vocabulary 2. Up logits [0, ln 3] -> p = [1/4, 3/4]; down logits [ln 2, 0] -> [2/3,
  // 1/3].
  const float ln2 = std::log(2.0f), ln3 = std::log(3.0f);
  torch::Tensor lu = torch::tensor({0.0f, ln3, 0.0f, ln3}).view({1, 2, 2}).set_requires_grad(true);
  torch::Tensor ld = torch::tensor({ln2, 0.0f, ln2, 0.0f}).view({1, 2, 2}).set_requires_grad(true);
  torch::Tensor au = torch::tensor({1, 0}, torch::kLong).view({1, 2});
  torch::Tensor ad = torch::tensor({0, 1}, torch::kLong).view({1, 2});
  torch::Tensor values = torch::tensor({2.0f, -1.0f}).view({1, 2}).set_requires_grad(true);
  torch::Tensor td =
      values * 1.0;  // stands for eps; the actor loss must not send gradients into it
  const double ce_u0 = -std::log(0.75), ce_u1 = -std::log(0.25), ce_d0 = -std::log(2.0 / 3),
               ce_d1 = -std::log(1.0 / 3);
  EXPECT_NEAR(StepCrossEntropy(lu, au)[0][0].item<double>(), ce_u0, 1e-6);
  EXPECT_NEAR(StepCrossEntropy(ld, ad)[0][1].item<double>(), ce_d1, 1e-6);
  torch::Tensor loss = ActorLoss(lu, ld, au, ad, td);
  const double expected = (0.5 * (ce_u0 + ce_d0) * 2.0 + 0.5 * (ce_u1 + ce_d1) * -1.0) / 2.0;
  EXPECT_NEAR(loss.item<double>(), expected, 1e-6);
  loss.backward();
  EXPECT_FALSE(values.grad().defined());
  // d loss / d logit = eps_t / (2 * steps) * (softmax - onehot): up step 0, class 1: 2/4 * (3/4 -
  // 1).
  EXPECT_NEAR(lu.grad()[0][0][1].item<double>(), 0.5 * (0.75 - 1.0), 1e-6);
  EXPECT_NEAR(ld.grad()[0][1][0].item<double>(), -0.25 * (2.0 / 3), 1e-6);
}

TEST(PolicyKl, ExactDivergenceWithGradientsOnlyToThePolicy) {
  // One state, two codes per half: p = softmax(0, log 3) = (1/4, 3/4) against q = (1/2, 1/2);
  // KL = 1/4 log(1/2) + 3/4 log(3/2). The down half equals its reference: KL 0.
  torch::Tensor up = torch::tensor({0.0f, std::log(3.0f)}).view({1, 1, 2}).requires_grad_(true);
  torch::Tensor down = torch::tensor({1.0f, 2.0f}).view({1, 1, 2}).requires_grad_(true);
  torch::Tensor ref_up = torch::zeros({1, 1, 2}).requires_grad_(true);
  torch::Tensor ref_down = torch::tensor({1.0f, 2.0f}).view({1, 1, 2}).requires_grad_(true);
  torch::Tensor kl = PolicyKl(up, down, ref_up, ref_down);
  const double expected = 0.5 * (0.25 * std::log(0.5) + 0.75 * std::log(1.5));
  EXPECT_NEAR(kl.item<double>(), expected, 1e-6);
  kl.backward();
  EXPECT_TRUE(up.grad().defined());
  EXPECT_GT(up.grad().abs().sum().item<double>(), 0);
  EXPECT_NEAR(down.grad().abs().sum().item<double>(), 0, 1e-7);  // at its minimum
  EXPECT_FALSE(ref_up.grad().defined());
  EXPECT_FALSE(ref_down.grad().defined());
}

}  // namespace
}  // namespace bailando::train
