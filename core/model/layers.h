// Factories for the LibTorch layers the model modules are made of (Linear, Embedding, Conv1d,
// ConvTranspose1d). Normally they are the plain LibTorch constructors, random initialisation
// included. Inside an UninitializedParametersScope they build the same layers (same options,
// parameter names and shapes) without running that initialisation: LoadModel overwrites every
// parameter, and initialising ~150 M random numbers first took most of a full-size load.
#pragma once

#include <torch/torch.h>

namespace bailando::model {

// While one is alive on this thread, the Make* factories leave parameter contents uninitialised
// (torch::empty: untouched memory, not even resident until written). The caller must overwrite
// every parameter. The global LibTorch generator is left as it was: the few draws the tiny
// stand-in layers make are undone when the outermost scope ends, so the caller must keep other
// users of that generator out meanwhile (LoadModel holds the lock InitModel seeds under).
class UninitializedParametersScope {
 public:
  UninitializedParametersScope();
  ~UninitializedParametersScope();
  UninitializedParametersScope(const UninitializedParametersScope&) = delete;
  UninitializedParametersScope& operator=(const UninitializedParametersScope&) = delete;

  static bool active();  // on this thread

 private:
  torch::Tensor generator_state_;  // saved by the outermost scope
};

torch::nn::Linear MakeLinear(const torch::nn::LinearOptions& options);
torch::nn::Embedding MakeEmbedding(const torch::nn::EmbeddingOptions& options);
torch::nn::Conv1d MakeConv1d(const torch::nn::Conv1dOptions& options);
torch::nn::ConvTranspose1d MakeConvTranspose1d(const torch::nn::ConvTranspose1dOptions& options);

}  // namespace bailando::model
