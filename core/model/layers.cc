// Layer factories: a stand-in layer built with tiny (or empty) parameters, so that LibTorch's
// reset() initialises next to nothing, then given the real options and uninitialised parameters of
// the real shapes (set_data keeps the registered parameter objects, so names stay as they are).
#include "core/model/layers.h"

#include <ATen/CPUGeneratorImpl.h>

#include <mutex>
#include <vector>

namespace bailando::model {
namespace {

namespace nn = torch::nn;

thread_local int scope_depth = 0;

// Weight shape of a Conv (transposed or not) with these options, as ConvNdImpl::reset makes it.
template <size_t D>
std::vector<int64_t> ConvWeightShape(const nn::detail::ConvNdOptions<D>& options) {
  std::vector<int64_t> shape =
      options.transposed()
          ? std::vector<int64_t>{options.in_channels(), options.out_channels() / options.groups()}
          : std::vector<int64_t>{options.out_channels(), options.in_channels() / options.groups()};
  for (int64_t k : *options.kernel_size()) shape.push_back(k);
  return shape;
}

// ConvNdImpl::reset computes its padding bookkeeping from the kernel size only for
// padding = kSame; the stand-in has kernel 1, so that case takes the plain constructor.
// (ConvTranspose has explicit padding only.)
bool PaddingIsExplicit(const nn::Conv1dOptions& options) {
  return c10::get_if<torch::enumtype::kSame>(&options.padding()) == nullptr;
}
bool PaddingIsExplicit(const nn::ConvTranspose1dOptions&) { return true; }

template <typename Module, typename Options>
Module MakeConv(const Options& options) {
  if (!UninitializedParametersScope::active() || !PaddingIsExplicit(options) ||
      options.groups() <= 0) {
    return Module(options);
  }
  // One input and one output channel per group, kernel 1: a few parameters, initialised for
  // nothing (the scope restores the generator afterwards).
  Options tiny = options;
  tiny.in_channels(options.groups()).out_channels(options.groups()).kernel_size(1);
  Module module(tiny);
  module->options.in_channels(options.in_channels())
      .out_channels(options.out_channels())
      .kernel_size(options.kernel_size());
  module->weight.set_data(torch::empty(ConvWeightShape(module->options)));
  if (module->bias.defined()) module->bias.set_data(torch::empty({options.out_channels()}));
  return module;
}

}  // namespace

UninitializedParametersScope::UninitializedParametersScope() {
  if (scope_depth++ == 0) {
    at::Generator generator = at::detail::getDefaultCPUGenerator();
    std::lock_guard<std::mutex> lock(generator.mutex());
    generator_state_ = generator.get_state();
  }
}

UninitializedParametersScope::~UninitializedParametersScope() {
  if (--scope_depth == 0) {
    at::Generator generator = at::detail::getDefaultCPUGenerator();
    std::lock_guard<std::mutex> lock(generator.mutex());
    generator.set_state(generator_state_);
  }
}

bool UninitializedParametersScope::active() { return scope_depth > 0; }

nn::Linear MakeLinear(const nn::LinearOptions& options) {
  if (!UninitializedParametersScope::active() || options.in_features() <= 0) {
    return nn::Linear(options);
  }
  // A (0, in) weight and a (0) bias: LibTorch's init has nothing to draw.
  nn::Linear module(nn::LinearOptions(options.in_features(), 0).bias(options.bias()));
  module->options = options;
  module->weight.set_data(torch::empty({options.out_features(), options.in_features()}));
  if (module->bias.defined()) module->bias.set_data(torch::empty({options.out_features()}));
  return module;
}

nn::Embedding MakeEmbedding(const nn::EmbeddingOptions& options) {
  if (!UninitializedParametersScope::active() || options.padding_idx().has_value() ||
      options._weight().defined()) {
    return nn::Embedding(options);
  }
  nn::EmbeddingOptions empty = options;
  empty.num_embeddings(0);
  nn::Embedding module(empty);
  module->options = options;
  module->weight.set_data(torch::empty({options.num_embeddings(), options.embedding_dim()}));
  return module;
}

nn::Conv1d MakeConv1d(const nn::Conv1dOptions& options) { return MakeConv<nn::Conv1d>(options); }

nn::ConvTranspose1d MakeConvTranspose1d(const nn::ConvTranspose1dOptions& options) {
  return MakeConv<nn::ConvTranspose1d>(options);
}

}  // namespace bailando::model
