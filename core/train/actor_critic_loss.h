// The actor-critic objective of the paper's supplementary, for one batch of windows of T' states
// s_0..s_{T'-1} (T' = block_size) and the T'-1 actions a_t (the next code pair) between them:
//   TD error     eps_t = r_t + gamma * sg[v_{t+1}] - v_t                     (eq. 10)
//   critic loss  mean_t eps_t^2
//   actor loss   mean over t and both halves of CE(pi(.|s_t), a_t) * sg[eps_t]  (eq. 9)
// where a_t are the policy's own greedy choices, so descending the actor loss raises their
// probability where eps_t > 0 (better than the critic expected) and lowers it where eps_t < 0.
#pragma once

#include <torch/torch.h>

namespace bailando::train {

// values (B, T') and rewards (B, T'-1) -> eps (B, T'-1); gradients reach v_t only.
torch::Tensor TdErrors(const torch::Tensor& values, const torch::Tensor& rewards, double gamma);

// mean(eps^2) (gradients through eps to the critic).
torch::Tensor CriticLoss(const torch::Tensor& td_errors);

// Per-step cross-entropy (B, S) of integer actions (B, S) under logits (B, S, K).
torch::Tensor StepCrossEntropy(const torch::Tensor& logits, const torch::Tensor& actions);

// logits (B, S, K) per half, actions (B, S) per half, td_errors (B, S) (detached here).
torch::Tensor ActorLoss(const torch::Tensor& logits_up, const torch::Tensor& logits_down,
                        const torch::Tensor& actions_up, const torch::Tensor& actions_down,
                        const torch::Tensor& td_errors);

// KL(pi || pi_ref) of two policies given as logits (B, S, K) per half: the exact divergence over
// the K codes, averaged over the B x S states and the two halves. Gradients reach `logits_*` only.
torch::Tensor PolicyKl(const torch::Tensor& logits_up, const torch::Tensor& logits_down,
                       const torch::Tensor& reference_up, const torch::Tensor& reference_down);

}  // namespace bailando::train
