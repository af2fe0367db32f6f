// How far the bf16 and int8 engines are from fp32, measured so that one different argmax does not
// decide the figure: along fp32's own greedy path over each clip (teacher forcing), every step is
// also run by the low-precision engine on the same window and codes (its own key/value cache,
// filled from those codes), and the two sets of logits are compared.
//
// Prints, per precision and window: steps compared (one per body half per step), top-1 agreement
// with fp32, the largest and mean |logit difference|, the largest logit range (for scale), and
// the mean KL(fp32 || low) of the softmax distributions in nats.
//
//   precision_fidelity --model DIR --data CORPUS [--split heldout] [--clips 20]
//       [--precisions bf16,int8] [--shifts 0,15] [--threads 1]
//
// CORPUS is a folder `bailando synth-corpus` wrote (clip features as the model was trained on).
#include <ATen/Parallel.h>
#include <torch/torch.h>

#include <cmath>
#include <cstdio>
#include <iostream>
#include <string>
#include <vector>

#include "CLI/CLI.hpp"
#include "absl/strings/numbers.h"
#include "absl/strings/str_split.h"
#include "core/common/constants.h"
#include "core/corpus/corpus_layout.h"
#include "core/generation/window_plan.h"
#include "core/model/gpt_step_engine.h"
#include "core/model/model_io.h"

namespace {

using bailando::model::GptStepEngine;
using bailando::model::GptStepInput;
using bailando::model::GptStreamCache;
using bailando::model::Precision;

struct Agreement {
  int64_t compared = 0, agree = 0;
  double max_error = 0, sum_error = 0, max_range = 0, sum_kl = 0;
  int64_t logits = 0;

  void Add(const torch::Tensor& reference, const torch::Tensor& low) {  // (V) each
    ++compared;
    agree += reference.argmax().item<int64_t>() == low.argmax().item<int64_t>();
    const torch::Tensor diff = (reference - low).abs();
    max_error = std::max(max_error, diff.max().item<double>());
    sum_error += diff.sum().item<double>();
    logits += reference.numel();
    max_range = std::max(max_range, (reference.max() - reference.min()).item<double>());
    const torch::Tensor log_p = torch::log_softmax(reference, -1);
    const torch::Tensor log_q = torch::log_softmax(low, -1);
    sum_kl += (log_p.exp() * (log_p - log_q)).sum().item<double>();
  }
};

int Run(const std::string& model_dir, const std::string& corpus, const std::string& split,
        int clips, const std::vector<std::string>& precision_names,
        const std::vector<int>& shifts) {
  c10::InferenceMode inference_mode;
  auto model = bailando::model::LoadModel(model_dir);
  if (!model.ok()) {
    std::cerr << model.status() << "\n";
    return 1;
  }
  auto index = bailando::corpus::ReadCorpusIndex(corpus);
  if (!index.ok()) {
    std::cerr << index.status() << "\n";
    return 1;
  }
  std::vector<std::vector<float>> music;  // per clip (frames, 438)
  for (const auto& clip : index->clips) {
    if (clip.split != split || static_cast<int>(music.size()) >= clips) continue;
    auto data = bailando::corpus::LoadClip(corpus, clip);
    if (!data.ok() || data->features.empty()) {
      std::cerr << clip.id << ": " << (data.ok() ? "no features" : data.status().ToString())
                << "\n";
      return 1;
    }
    music.emplace_back(data->features.begin(), data->features.end());
  }
  if (music.empty()) {
    std::cerr << corpus << ": no clips in split " << split << "\n";
    return 1;
  }
  auto fp32 = GptStepEngine::Create(model->gpt, Precision::kFp32);
  if (!fp32.ok()) {
    std::cerr << fp32.status() << "\n";
    return 1;
  }
  const int64_t block = (*fp32)->block_size();
  std::printf("model %s, %zu %s clips, %d intra-op threads\n\n", model_dir.c_str(), music.size(),
              split.c_str(), at::get_num_threads());
  std::printf(
      "| precision | window | steps x halves | top-1 agreement | max abs logit error | mean abs "
      "logit error | max logit range | mean KL (nats) |\n|---|---|---|---|---|---|---|---|\n");
  for (const std::string& name : precision_names) {
    auto precision = bailando::model::ParsePrecision(name);
    if (!precision.ok()) {
      std::cerr << precision.status() << "\n";
      return 2;
    }
    const auto choice = bailando::model::ResolvePrecision(*precision);
    if (!choice.fallback_reason.empty()) {
      std::cerr << choice.fallback_reason << "; skipping " << name << "\n";
      continue;
    }
    auto low = GptStepEngine::Create(model->gpt, *precision);
    if (!low.ok()) {
      std::cerr << low.status() << "\n";
      return 1;
    }
    for (int shift : shifts) {
      Agreement agreement;
      for (const std::vector<float>& clip : music) {
        const int64_t frames = static_cast<int64_t>(clip.size()) / bailando::kMusicFeatureDim;
        std::vector<int64_t> up = {model->config.default_start_up},
                             down = {model->config.default_start_down};
        GptStreamCache reference_cache, low_cache;
        for (int64_t step = 0; step + 1 < frames; ++step) {
          const bailando::Window window = bailando::PlanWindow(step, block, shift);
          GptStepInput in;
          in.window_start = window.start;
          in.context = window.context;
          in.music = clip.data() + (window.start + 1) * bailando::kMusicFeatureDim;
          in.codes_up = up.data() + window.start;
          in.codes_down = down.data() + window.start;
          in.cache = &reference_cache;
          auto reference = (*fp32)->Step({in});
          in.cache = &low_cache;
          auto approximate = (*low)->Step({in});
          if (!reference.ok() || !approximate.ok()) {
            std::cerr << (reference.ok() ? approximate.status() : reference.status()) << "\n";
            return 1;
          }
          agreement.Add(reference->logits_up[0], approximate->logits_up[0]);
          agreement.Add(reference->logits_down[0], approximate->logits_down[0]);
          up.push_back(reference->logits_up[0].argmax().item<int64_t>());
          down.push_back(reference->logits_down[0].argmax().item<int64_t>());
        }
      }
      std::printf("| %s | %s | %lld | %.2f%% | %.4f | %.5f | %.2f | %.2e |\n", name.c_str(),
                  shift == 0 ? "default" : ("shift " + std::to_string(shift)).c_str(),
                  static_cast<long long>(agreement.compared),
                  100.0 * static_cast<double>(agreement.agree) / agreement.compared,
                  agreement.max_error, agreement.sum_error / agreement.logits, agreement.max_range,
                  agreement.sum_kl / agreement.compared);
      std::fflush(stdout);
    }
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"bf16 / int8 logits against fp32 on fp32's own greedy path (teacher forcing)"};
  std::string model_dir, corpus, split = "heldout", precisions = "bf16,int8", shifts = "0,15";
  int clips = 20, threads = 1;
  app.add_option("--model", model_dir, "model directory")->required();
  app.add_option("--data", corpus, "corpus folder (bailando synth-corpus)")->required();
  app.add_option("--split", split, "corpus split whose clips are used");
  app.add_option("--clips", clips, "clips of the split to use (the first N)")
      ->check(CLI::Range(1, 100000));
  app.add_option("--precisions", precisions, "comma-separated: bf16,int8");
  app.add_option("--shifts", shifts, "comma-separated windows: 0 = default, else shift");
  app.add_option("--threads", threads, "intra-op threads")->check(CLI::Range(1, 64));
  CLI11_PARSE(app, argc, argv);
  at::set_num_threads(threads);
  std::vector<int> shift_list;
  for (absl::string_view part : absl::StrSplit(shifts, ',')) {
    int shift = 0;
    if (!absl::SimpleAtoi(part, &shift) || shift < 0) {
      std::cerr << "--shifts: '" << part << "' is not a shift (0 = default window)\n";
      return 2;
    }
    shift_list.push_back(shift);
  }
  return Run(model_dir, corpus, split, clips, absl::StrSplit(precisions, ','), shift_list);
}
