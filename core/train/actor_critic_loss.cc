// TD errors and the actor / critic losses.
#include "core/train/actor_critic_loss.h"

namespace bailando::train {

torch::Tensor TdErrors(const torch::Tensor& values, const torch::Tensor& rewards, double gamma) {
  const int64_t t = values.size(1);
  TORCH_CHECK(rewards.size(0) == values.size(0) && rewards.size(1) == t - 1, "TdErrors: values ",
              values.sizes(), ", rewards ", rewards.sizes());
  torch::Tensor target = (rewards + gamma * values.narrow(1, 1, t - 1)).detach();
  return target - values.narrow(1, 0, t - 1);
}

torch::Tensor CriticLoss(const torch::Tensor& td_errors) { return td_errors.pow(2).mean(); }

torch::Tensor StepCrossEntropy(const torch::Tensor& logits, const torch::Tensor& actions) {
  const int64_t b = logits.size(0), s = logits.size(1), k = logits.size(2);
  return torch::nn::functional::cross_entropy(
             logits.reshape({b * s, k}), actions.reshape({b * s}),
             torch::nn::functional::CrossEntropyFuncOptions().reduction(torch::kNone))
      .view({b, s});
}

torch::Tensor ActorLoss(const torch::Tensor& logits_up, const torch::Tensor& logits_down,
                        const torch::Tensor& actions_up, const torch::Tensor& actions_down,
                        const torch::Tensor& td_errors) {
  torch::Tensor ce =
      0.5 * (StepCrossEntropy(logits_up, actions_up) + StepCrossEntropy(logits_down, actions_down));
  return (ce * td_errors.detach()).mean();
}

torch::Tensor PolicyKl(const torch::Tensor& logits_up, const torch::Tensor& logits_down,
                       const torch::Tensor& reference_up, const torch::Tensor& reference_down) {
  auto kl = [](const torch::Tensor& logits, const torch::Tensor& reference) {
    TORCH_CHECK(logits.sizes() == reference.sizes(), "PolicyKl: logits ", logits.sizes(),
                " vs reference ", reference.sizes());
    torch::Tensor log_p = torch::log_softmax(logits, -1);
    torch::Tensor log_q = torch::log_softmax(reference.detach(), -1);
    return (log_p.exp() * (log_p - log_q)).sum(-1).mean();
  };
  return 0.5 * (kl(logits_up, reference_up) + kl(logits_down, reference_down));
}

}  // namespace bailando::train
