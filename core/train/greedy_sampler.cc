// Batched greedy sampling with the plain windowed forward.
#include "core/train/greedy_sampler.h"

#include <algorithm>

namespace bailando::train {

std::vector<ClipCodes> GreedyRollouts(model::CrossCondGPT2Impl& gpt,
                                      const std::vector<RolloutRequest>& requests,
                                      int64_t max_batch, double temperature) {
  torch::NoGradGuard no_grad;
  gpt.eval();
  const int64_t context_max = gpt.config().block_size - 1;  // 28: the reference's default window
  const int64_t n_music = gpt.config().base.n_music;
  std::vector<ClipCodes> out(requests.size());
  int64_t longest = 0;
  for (size_t i = 0; i < requests.size(); ++i) {
    out[i].up = {requests[i].start_up};
    out[i].down = {requests[i].start_down};
    longest = std::max(longest, requests[i].num_frames);
  }
  for (int64_t k = 0; k + 1 < longest; ++k) {
    std::vector<size_t> alive;
    for (size_t i = 0; i < requests.size(); ++i) {
      if (k + 1 < requests[i].num_frames) alive.push_back(i);
    }
    const int64_t t = std::min(k + 1, context_max);
    for (size_t first = 0; first < alive.size(); first += static_cast<size_t>(max_batch)) {
      const size_t count = std::min(alive.size() - first, static_cast<size_t>(max_batch));
      torch::Tensor up = torch::empty({static_cast<int64_t>(count), t}, torch::kLong);
      torch::Tensor down = torch::empty({static_cast<int64_t>(count), t}, torch::kLong);
      torch::Tensor cond = torch::empty({static_cast<int64_t>(count), t, n_music});
      for (size_t j = 0; j < count; ++j) {
        const size_t i = alive[first + j];
        // Codes k+1-t .. k and music frames k+2-t .. k+1 (the reference drops m[0]).
        std::copy_n(out[i].up.end() - t, t, up[j].data_ptr<int64_t>());
        std::copy_n(out[i].down.end() - t, t, down[j].data_ptr<int64_t>());
        std::copy_n(requests[i].music + (k + 2 - t) * n_music, t * n_music,
                    cond[j].data_ptr<float>());
      }
      model::HeadOutput logits = gpt.forward(up, down, cond);
      auto choose = [temperature](const torch::Tensor& last) {  // (count, vocab) -> (count,)
        if (temperature <= 0) return last.argmax(-1);
        return torch::multinomial(torch::softmax(last.to(torch::kDouble) / temperature, -1), 1)
            .squeeze(-1);
      };
      torch::Tensor next_up = choose(logits.up.select(1, t - 1));
      torch::Tensor next_down = choose(logits.down.select(1, t - 1));
      for (size_t j = 0; j < count; ++j) {
        const size_t i = alive[first + j];
        out[i].up.push_back(next_up[j].item<int64_t>());
        out[i].down.push_back(next_down[j].item<int64_t>());
      }
    }
  }
  return out;
}

}  // namespace bailando::train
