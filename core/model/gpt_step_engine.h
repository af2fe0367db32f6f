// Batched incremental inference for CrossCondGPT2: one generation step for many streams in one
// ragged batch. The new tokens of every stream (3 for a new time step when its attention cache
// covers the rest of the window, 3 * t when the window must be recomputed) are stacked and go
// through the Linear / MLP layers together; attention runs per stream against its own cache.
//
// The 3 tokens of a cached step, and the last layer's 2 query tokens per stream, go through a
// packing-free skinny kernel (skinny_gemm.h), which for a handful of rows is several times faster
// than sgemm (whose weight packing dominates there); tokens of recomputed windows too when the
// kernel is the AVX-512 one (faster than OpenBLAS's Haswell kernels at every size here), else
// through OpenBLAS.
//
// Precision (precision.h): in fp32 (the default) the above holds and logits equal the reference.
// In bf16 and int8 the linear layers (attention projections, MLP, heads, and in bf16 the music
// embedding; int8 keeps that one in fp32, see PackWeights) run the packed kernels of
// low_precision_gemm.h on every token instead; batch independence holds there too.
//
// Exactness: a stream's logits do not depend on which other streams share the batch, nor on the
// intra-op thread count (bit for bit; tests/model/gpt_step_engine_test.cc). OpenBLAS's sgemm
// rounds a row differently depending on where the row sits in its kernel tiles, so the engine
// places every BLAS row in a fixed kind of tile slot (see PlanRowLayout) and splits columns,
// never rows, into fixed chunks; the skinny kernel is row-independent by construction. Which
// path a token takes depends only on its own stream. Logits equal the plain full-window forward
// within float error.
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <functional>
#include <memory>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/types/span.h"
#include "core/model/gpt.h"
#include "core/model/low_precision_gemm.h"
#include "core/model/precision.h"

namespace bailando::model {

// One stream's attention keys/values for every layer, and which window they belong to.
struct GptStreamCache {
  // Per layer (n_head, 3 * block_size, head_dim) float32. Slot = 3 * time + stream
  // (stream 0 music, 1 up, 2 down; time relative to the window start).
  std::vector<torch::Tensor> keys, values;
  int64_t window_start = -1;  // absolute code index of the cached window's time 0 (-1: empty)
  int64_t cached_steps = 0;   // window times [0, cached_steps) are in the cache
  void Invalidate() {
    window_start = -1;
    cached_steps = 0;
  }
};

// One stream's step: the window of `context` time steps starting at code `window_start`.
struct GptStepInput {
  GptStreamCache* cache = nullptr;  // updated in place; must not be shared by two inputs
  int64_t window_start = 0;
  int64_t context = 1;                // t, 1 <= t <= block_size
  const float* music = nullptr;       // (t, n_music) row-major: the window's conditioning frames
  const int64_t* codes_up = nullptr;  // (t) codes of the window
  const int64_t* codes_down = nullptr;
  // False recomputes the whole window even when the cache holds times [0, t-1) of this window
  // (the reference behaviour; for tests and benchmarks).
  bool reuse_cache = true;
};

struct GptStepOutput {
  torch::Tensor logits_up;    // (S, vocab_size_up) float32: logits at the window's last time
  torch::Tensor logits_down;  // (S, vocab_size_down)
};

// Rows of a batched activation: [0, blas_rows) go through RowStableLinear (padded tile layout),
// the next skinny_rows through SkinnyLinear.
struct RowSplit {
  int64_t blas_rows = 0;
  int64_t skinny_rows = 0;
  int64_t total() const { return blas_rows + skinny_rows; }
};

class GptStepEngine {
 public:
  // Shares the module (eval mode). Its key/value/query weights (and head_up/head_down) are
  // rebound to views of fused tensors (values unchanged), so later in-place updates of the
  // module's parameters are seen by the engine; replacing them (set_data) is not. Parts that
  // already lie back to back in one buffer (as LoadModel places them) are used without a copy.
  // `precision` is the linear layers' arithmetic (precision.h); pass ResolvePrecision's
  // `effective` choice: a precision this CPU cannot run is INVALID_ARGUMENT here.
  // `on_packed` (bf16 / int8) is called once per packed layer with its float32 weight (N, K),
  // from a packing thread, as soon as the packed copy exists: the engine reads only the shape of
  // that weight afterwards, so a loader whose weights are a file mapping may drop its pages
  // (SafetensorsFile::Release: reading them again re-reads the file) while the next layers pack.
  using WeightPackedCallback = std::function<void(const torch::Tensor& weight)>;
  static absl::StatusOr<std::unique_ptr<GptStepEngine>> Create(
      CrossCondGPT2 gpt, Precision precision = Precision::kFp32,
      const WeightPackedCallback& on_packed = {});

  // Tokens Step() will feed through the layers for `input` (3 or 3 * context).
  int64_t NewTokens(const GptStepInput& input) const;

  // One step for every input. Thread-safe for inputs with disjoint caches; runs under the
  // caller's intra-op thread setting (at::get_num_threads()). Enables InferenceMode itself.
  absl::StatusOr<GptStepOutput> Step(absl::Span<const GptStepInput> inputs) const;

  Precision precision() const { return precision_; }
  int64_t block_size() const { return block_size_; }
  int64_t n_music() const { return n_music_; }
  int64_t num_layers() const { return static_cast<int64_t>(layers_.size()); }

 private:
  // One linear layer: float32 weight (N, K) and bias (N) or undefined, and for bf16 / int8 the
  // same weights packed.
  struct LinearWeights {
    torch::Tensor weight, bias;
    PackedWeights packed;
    LinearWeights Rows(int64_t begin, int64_t count) const;  // output features [begin, +count)
  };
  struct Layer {
    torch::Tensor ln1_weight, ln1_bias, ln2_weight, ln2_bias;
    LinearWeights kvq;  // (3C, C), (3C): rows [key | value | query]
    LinearWeights proj, fc1, fc2;
  };
  struct Plan;  // per-Step bookkeeping (gpt_step_engine.cc)

  GptStepEngine() = default;
  std::vector<LinearWeights*> PackedLayers();  // the linear layers that run packed at precision_
  // Fills every LinearWeights::packed for precision_, on all cores; calls on_packed (if set) with
  // each layer's float32 weight once its packed copy exists.
  void PackWeights(const WeightPackedCallback& on_packed);
  bool ReusesCache(const GptStepInput& input) const;
  torch::Tensor Linear(const torch::Tensor& x, const RowSplit& split, const LinearWeights& weights,
                       bool gelu) const;
  void Attention(const Plan& plan, int64_t layer, const std::vector<torch::Tensor>& kv_rows,
                 const std::vector<torch::Tensor>& q_rows, bool queries_are_new_tokens,
                 std::vector<torch::Tensor>* out) const;
  // The steps of Step(), in order.
  absl::Status ValidateInputs(absl::Span<const GptStepInput> inputs) const;
  Plan PlanRows(absl::Span<const GptStepInput> inputs) const;
  void EnsureCache(GptStreamCache* cache) const;  // allocates the key/value caches once
  torch::Tensor Embed(const Plan& plan, absl::Span<const GptStepInput> inputs) const;
  void FullLayer(const Plan& plan, int64_t layer, const std::vector<torch::Tensor>& stream_rows,
                 torch::Tensor& x) const;
  torch::Tensor LastLayerLogits(const Plan& plan, const std::vector<torch::Tensor>& stream_rows,
                                const torch::Tensor& x) const;

  CrossCondGPT2 gpt_{nullptr};
  std::vector<Layer> layers_;
  torch::Tensor tok_emb_up_, tok_emb_down_, pos_emb_;  // pos_emb_ (3 * block, C)
  LinearWeights cond_;                                 // music embedding (C, n_music)
  LinearWeights heads_;  // (vocab_up + vocab_down, C), no bias: rows [head_up | head_down]
  torch::Tensor ln_f_weight_, ln_f_bias_;
  torch::Tensor blocked_;  // (3 * block, 3 * block) bool: key slot after the query's time
  Precision precision_ = Precision::kFp32;
  // Every token through one row-independent kernel (fp32 AVX-512 skinny, or the packed bf16 /
  // int8 kernels), else BLAS for recomputed windows.
  bool all_skinny_ = false;
  int64_t block_size_ = 0, n_embd_ = 0, n_head_ = 0, n_music_ = 0, vocab_up_ = 0, vocab_down_ = 0;
};

// Y = X W^T (+ b) (then GELU if `gelu`), X (n, K), W (N, K) -> (n, N) float32, computed so that
// every row's result depends only on that row and on which OpenBLAS tile slot class it occupies,
// not on n or on the thread count: columns go in chunks that depend only on N to separate
// single-threaded sgemm calls, spread over the threads. Exposed for tests.
torch::Tensor RowStableLinear(const torch::Tensor& x, const torch::Tensor& weight,
                              const torch::Tensor& bias, bool gelu);
void RowStableLinearInto(const torch::Tensor& x, const torch::Tensor& weight,
                         const torch::Tensor& bias, bool gelu, torch::Tensor out);
// The same product for a few rows with the skinny kernel (skinny_gemm.h): no packing, and every
// row's result independent of the other rows, their number and the thread count.
torch::Tensor SkinnyLinear(const torch::Tensor& x, const torch::Tensor& weight,
                           const torch::Tensor& bias, bool gelu);
void SkinnyLinearInto(const torch::Tensor& x, const torch::Tensor& weight,
                      const torch::Tensor& bias, bool gelu, torch::Tensor out);

// Padded row layout for RowStableLinear inputs: real row i (of class row_class[i], 0 or 1) goes
// to row position[i] of a matrix with `rows` rows; the others are padding. Exposed for tests.
struct RowLayout {
  int64_t rows = 0;
  std::vector<int64_t> position;
};
RowLayout PlanRowLayout(const std::vector<uint8_t>& row_class);

}  // namespace bailando::model
