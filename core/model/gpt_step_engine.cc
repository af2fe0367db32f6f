// Ragged batched GPT step: row layout, row-stable GEMMs, per-stream cached attention.
#include "core/model/gpt_step_engine.h"

#include <ATen/Parallel.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <exception>
#include <limits>
#include <mutex>
#include <set>
#include <string>
#include <thread>

#include "absl/strings/str_cat.h"
#include "core/common/status_macros.h"
#include "core/model/skinny_gemm.h"

namespace bailando::model {
namespace {

// OpenBLAS (Haswell kernels, as OPENBLAS_CORETYPE selects here) computes C = A B^T for our
// row-major activations with the rows in the kernel's N dimension, in tiles of 12 rows; tails of
// 8 / 4 / 1..3 rows use other kernels. Measured on this build: the first 6 rows of a full 12-row
// tile round one way ("class 0"), its last 6 rows and the rows of a 1..3-row tail after full
// tiles round another ("class 1"), 4- and 8-row tails differ again. A row therefore gets the
// same bits whenever it sits in a slot of the same class, whatever the other rows are.
constexpr int64_t kTileRows = 12;
constexpr int64_t kHalfTile = 6;
constexpr int64_t kMaxClass1Tail = 3;
// Columns go to separate single-threaded sgemm calls in chunks that depend only on the column
// count: OpenBLAS's blocking of a call's M dimension (its own column blocks, 320 wide here, with
// a remainder rule) changes a column's rounding, so the chunks must be the same whatever the
// thread count. Chunk edges are multiples of the 16-wide M tile.
constexpr int64_t kMaxColumnChunk = 384;
constexpr int64_t kColumnQuantum = 16;

int64_t ColumnChunk(int64_t columns) {
  if (columns > 2 * kMaxColumnChunk) return kMaxColumnChunk;
  const int64_t half = (columns + 1) / 2;
  return std::max(kColumnQuantum, (half + kColumnQuantum - 1) / kColumnQuantum * kColumnQuantum);
}

// Row class of a token: its slot parity, so that a stream's rows split evenly between classes
// and a batch needs little padding (3 rows of one new time step: 2 + 1 or 1 + 2).
uint8_t SlotClass(int64_t slot) { return static_cast<uint8_t>(slot & 1); }

torch::Tensor LongTensor(const std::vector<int64_t>& values) {
  return torch::from_blob(const_cast<int64_t*>(values.data()),
                          {static_cast<int64_t>(values.size())}, torch::kLong)
      .clone();
}

// `parts` stacked along dim 0: a view when they already lie back to back in one buffer, in this
// order (LoadModel loads them so), else a copy.
torch::Tensor Stacked(const std::vector<torch::Tensor>& parts) {
  const torch::Tensor& first = parts[0];
  bool adjacent = first.dim() > 0 && first.size(0) > 0;
  const int64_t row_elements = adjacent ? first.numel() / first.size(0) : 0;
  int64_t rows = 0;
  for (const torch::Tensor& part : parts) {
    adjacent = adjacent && part.is_contiguous() && part.dim() == first.dim() &&
               part.dtype() == first.dtype() && part.sizes().slice(1) == first.sizes().slice(1) &&
               part.storage().unsafeGetStorageImpl() == first.storage().unsafeGetStorageImpl() &&
               part.storage_offset() == first.storage_offset() + rows * row_elements;
    rows += part.size(0);
  }
  if (!adjacent) return torch::cat(parts, 0).contiguous();
  std::vector<int64_t> sizes = first.sizes().vec();
  sizes[0] = rows;
  return first.as_strided(sizes, first.strides(), first.storage_offset());
}

torch::Tensor LayerNorm(const torch::Tensor& x, const torch::Tensor& weight,
                        const torch::Tensor& bias) {
  return torch::layer_norm(x, {x.size(1)}, weight, bias, 1e-5);
}

}  // namespace

RowLayout PlanRowLayout(const std::vector<uint8_t>& row_class) {
  int64_t n0 = 0, n1 = 0;
  for (uint8_t c : row_class) (c == 0 ? n0 : n1)++;
  RowLayout layout;
  layout.position.resize(row_class.size());
  int64_t tiles = 0, tail = 0;
  if (n0 == 0 && n1 <= kMaxClass1Tail) {
    tail = n1;  // a bare tail of 1..3 rows is class 1
  } else {
    tiles = (n0 + kHalfTile - 1) / kHalfTile;
    int64_t extra = std::max<int64_t>(0, n1 - tiles * kHalfTile);
    tiles += extra / kHalfTile;
    tail = extra % kHalfTile;
    if (tail > kMaxClass1Tail) {
      ++tiles;
      tail = 0;
    }
  }
  layout.rows = tiles * kTileRows + tail;
  int64_t i0 = 0, i1 = 0;
  for (size_t r = 0; r < row_class.size(); ++r) {
    if (row_class[r] == 0) {
      layout.position[r] = (i0 / kHalfTile) * kTileRows + i0 % kHalfTile;
      ++i0;
    } else {
      layout.position[r] = i1 < tiles * kHalfTile
                               ? (i1 / kHalfTile) * kTileRows + kHalfTile + i1 % kHalfTile
                               : tiles * kTileRows + (i1 - tiles * kHalfTile);
      ++i1;
    }
  }
  return layout;
}

namespace {

// Runs part(c0, c1) over the fixed column chunks of `columns`, spread over the threads.
template <typename Part>
void ForColumnChunks(int64_t columns, int64_t rows, const Part& part) {
  const int64_t chunk = ColumnChunk(columns);
  const int64_t chunks = (columns + chunk - 1) / chunk;
  auto run = [&](int64_t begin, int64_t end) {
    // Autograd modes are thread-local and ATen's parallel_for does not carry them to its threads.
    c10::InferenceMode inference_mode;
    for (int64_t i = begin; i < end; ++i) part(i * chunk, std::min(columns, (i + 1) * chunk));
  };
  if (chunks <= 1 || rows == 0 || at::get_num_threads() == 1) {
    run(0,
        chunks);  // one thread: OpenBLAS sees omp_get_max_threads() == 1 and stays single-threaded
  } else {
    at::parallel_for(0, chunks, 1,
                     run);  // in an active parallel region OpenBLAS stays single-threaded
  }
}

// GELU goes through a contiguous buffer: on a strided slice ATen takes a loop whose erf rounds
// differently from its vectorised contiguous loop (which is position-independent here, as chunk
// widths are multiples of 16).
void GeluInto(const torch::Tensor& contiguous, torch::Tensor out) {
  out.copy_(torch::gelu(contiguous));
}

}  // namespace

void RowStableLinearInto(const torch::Tensor& x, const torch::Tensor& weight,
                         const torch::Tensor& bias, bool gelu, torch::Tensor out) {
  const int64_t rows = x.size(0);
  ForColumnChunks(weight.size(0), rows, [&](int64_t c0, int64_t c1) {
    torch::Tensor o = out.narrow(1, c0, c1 - c0);
    torch::Tensor w = weight.narrow(0, c0, c1 - c0).t();
    torch::Tensor target = gelu ? torch::empty({rows, c1 - c0}) : o;
    if (bias.defined()) {
      torch::addmm_out(target, bias.narrow(0, c0, c1 - c0), x, w);
    } else {
      torch::mm_out(target, x, w);
    }
    if (gelu) GeluInto(target, o);
  });
}

void SkinnyLinearInto(const torch::Tensor& x, const torch::Tensor& weight,
                      const torch::Tensor& bias, bool gelu, torch::Tensor out) {
  TORCH_CHECK(x.is_contiguous() && weight.is_contiguous() &&
                  (!bias.defined() || bias.is_contiguous()) && out.stride(1) == 1,
              "SkinnyLinearInto: contiguous operands expected");
  const int64_t rows = x.size(0), k = x.size(1), columns = weight.size(0);
  const float* xp = x.data_ptr<float>();
  const float* wp = weight.data_ptr<float>();
  const float* bp = bias.defined() ? bias.data_ptr<float>() : nullptr;
  float* op = out.data_ptr<float>();
  const int64_t ldo = out.stride(0);
  ForColumnChunks(columns, rows, [&](int64_t c0, int64_t c1) {
    if (!gelu) {
      SkinnyGemm(xp, k, rows, wp, k, bp, c0, c1, op, ldo);
      return;
    }
    torch::Tensor target = torch::empty({rows, c1 - c0});
    // SkinnyGemm indexes columns absolutely: shift the weight and bias pointers to the chunk.
    SkinnyGemm(xp, k, rows, wp + c0 * k, k, bp ? bp + c0 : nullptr, 0, c1 - c0,
               target.data_ptr<float>(), c1 - c0);
    GeluInto(target, out.narrow(1, c0, c1 - c0));
  });
}

torch::Tensor RowStableLinear(const torch::Tensor& x, const torch::Tensor& weight,
                              const torch::Tensor& bias, bool gelu) {
  torch::Tensor out = torch::empty({x.size(0), weight.size(0)}, x.options());
  RowStableLinearInto(x, weight, bias, gelu, out);
  return out;
}

torch::Tensor SkinnyLinear(const torch::Tensor& x, const torch::Tensor& weight,
                           const torch::Tensor& bias, bool gelu) {
  torch::Tensor out = torch::empty({x.size(0), weight.size(0)}, x.options());
  SkinnyLinearInto(x.contiguous(), weight, bias, gelu, out);
  return out;
}

// Bookkeeping of one Step(): which rows each stream feeds and where they sit.
struct GptStepEngine::Plan {
  struct Stream {
    GptStreamCache* cache;
    bool incremental;    // one new time step against the cache (else the window is recomputed)
    bool skinny;         // its tokens go through the skinny kernel (else the BLAS group)
    int64_t first_time;  // window time of the first new token (0 = recompute)
    int64_t context;
    int64_t rows;                          // new tokens = 3 * (context - first_time)
    std::vector<int64_t> positions;        // row of each new token (token order: time-major)
    std::vector<int64_t> music_positions;  // row of each new time step's music input
  };
  std::vector<Stream> streams;
  RowSplit main;   // rows [0, blas_rows): recomputing streams; then the incremental streams' tokens
  RowSplit music;  // the music inputs' rows, one per new time step, in the same two groups
};

GptStepEngine::LinearWeights GptStepEngine::LinearWeights::Rows(int64_t begin,
                                                                int64_t count) const {
  LinearWeights part;
  part.weight = weight.narrow(0, begin, count);
  if (bias.defined()) part.bias = bias.narrow(0, begin, count);
  if (!packed.empty()) part.packed = packed.Rows(begin, count);
  return part;
}

torch::Tensor GptStepEngine::Linear(const torch::Tensor& x, const RowSplit& split,
                                    const LinearWeights& weights, bool gelu) const {
  const int64_t rows = split.total(), columns = weights.weight.size(0);
  torch::Tensor out = torch::empty({rows, columns});
  if (!weights.packed.empty()) {
    // Every row alike (no BLAS layout here): convert the inputs once, then the column chunks.
    const torch::Tensor input = x.contiguous();
    const PackedActivations packed_x =
        PackActivations(input.data_ptr<float>(), input.size(1), rows, input.size(1),
                        weights.packed.padded_k, weights.packed.precision);
    const float* bias = weights.bias.defined() ? weights.bias.data_ptr<float>() : nullptr;
    float* y = out.data_ptr<float>();
    ForColumnChunks(columns, rows, [&](int64_t c0, int64_t c1) {
      if (!gelu) {
        PackedGemm(packed_x, weights.packed, bias, c0, c1, y, columns);
        return;
      }
      torch::Tensor target = torch::empty({rows, c1 - c0});
      PackedGemm(packed_x, weights.packed.Rows(c0, c1 - c0), bias ? bias + c0 : nullptr, 0, c1 - c0,
                 target.data_ptr<float>(), c1 - c0);
      GeluInto(target, out.narrow(1, c0, c1 - c0));
    });
    return out;
  }
  if (split.blas_rows > 0) {
    RowStableLinearInto(x.narrow(0, 0, split.blas_rows), weights.weight, weights.bias, gelu,
                        out.narrow(0, 0, split.blas_rows));
  }
  if (split.skinny_rows > 0) {
    SkinnyLinearInto(x.narrow(0, split.blas_rows, split.skinny_rows), weights.weight, weights.bias,
                     gelu, out.narrow(0, split.blas_rows, split.skinny_rows));
  }
  return out;
}

absl::StatusOr<std::unique_ptr<GptStepEngine>> GptStepEngine::Create(
    CrossCondGPT2 gpt, Precision precision, const WeightPackedCallback& on_packed) {
  if (!gpt) return absl::InvalidArgumentError("GptStepEngine: null module");
  if (precision == Precision::kBf16 && !CpuHasBf16()) {
    return absl::InvalidArgumentError(
        "GptStepEngine: bf16 needs AVX512-BF16, which this CPU lacks (ResolvePrecision falls "
        "back)");
  }
  std::unique_ptr<GptStepEngine> engine(new GptStepEngine());
  const GptConfig& config = gpt->config();
  engine->gpt_ = gpt;
  engine->precision_ = precision;
  engine->block_size_ = config.block_size;
  engine->n_embd_ = config.base.n_embd;
  engine->n_head_ = config.base.n_head;
  engine->n_music_ = config.base.n_music;
  engine->vocab_up_ = config.head.vocab_size_up;
  engine->vocab_down_ = config.head.vocab_size_down;
  engine->all_skinny_ = precision != Precision::kFp32 || std::string(SkinnyGemmIsa()) == "avx512";
  if (config.head.n_head != config.base.n_head) {
    return absl::InvalidArgumentError("GptStepEngine: base and head must have the same n_head");
  }
  try {
    torch::NoGradGuard no_grad;
    std::vector<BlockImpl*> blocks;
    for (const auto& m : gpt->gpt_base->blocks->children()) blocks.push_back(m->as<Block>());
    for (const auto& m : gpt->gpt_head->blocks->children()) blocks.push_back(m->as<Block>());
    const int64_t c = engine->n_embd_;
    for (BlockImpl* block : blocks) {
      Layer layer;
      auto& attn = *block->attn;
      layer.ln1_weight = block->ln1->weight;
      layer.ln1_bias = block->ln1->bias;
      layer.ln2_weight = block->ln2->weight;
      layer.ln2_bias = block->ln2->bias;
      layer.kvq.weight = Stacked({attn.key->weight, attn.value->weight, attn.query->weight});
      layer.kvq.bias = Stacked({attn.key->bias, attn.value->bias, attn.query->bias});
      // One copy of the weights: the module's parameters become views of the fused tensors.
      attn.key->weight.set_data(layer.kvq.weight.narrow(0, 0, c));
      attn.value->weight.set_data(layer.kvq.weight.narrow(0, c, c));
      attn.query->weight.set_data(layer.kvq.weight.narrow(0, 2 * c, c));
      attn.key->bias.set_data(layer.kvq.bias.narrow(0, 0, c));
      attn.value->bias.set_data(layer.kvq.bias.narrow(0, c, c));
      attn.query->bias.set_data(layer.kvq.bias.narrow(0, 2 * c, c));
      layer.proj = {attn.proj->weight, attn.proj->bias, {}};
      auto* fc1 = block->mlp[0]->as<torch::nn::Linear>();
      auto* fc2 = block->mlp[2]->as<torch::nn::Linear>();
      layer.fc1 = {fc1->weight, fc1->bias, {}};
      layer.fc2 = {fc2->weight, fc2->bias, {}};
      engine->layers_.push_back(layer);
    }
    auto& base = *gpt->gpt_base;
    auto& head = *gpt->gpt_head;
    engine->tok_emb_up_ = base.tok_emb_up->weight;
    engine->tok_emb_down_ = base.tok_emb_down->weight;
    engine->pos_emb_ = base.pos_emb.view({3 * engine->block_size_, c});
    engine->cond_ = {base.cond_emb->weight, base.cond_emb->bias, {}};
    engine->ln_f_weight_ = head.ln_f->weight;
    engine->ln_f_bias_ = head.ln_f->bias;
    engine->heads_.weight = Stacked({head.head_up->weight, head.head_down->weight});
    head.head_up->weight.set_data(engine->heads_.weight.narrow(0, 0, engine->vocab_up_));
    head.head_down->weight.set_data(
        engine->heads_.weight.narrow(0, engine->vocab_up_, engine->vocab_down_));
    if (precision != Precision::kFp32) engine->PackWeights(on_packed);
    const int64_t slots = 3 * engine->block_size_;
    torch::Tensor slot_time = torch::arange(slots, torch::kLong).div(3, "floor");
    engine->blocked_ = slot_time.view({1, slots}) > slot_time.view({slots, 1});
  } catch (const c10::Error& e) {
    return absl::InternalError(absl::StrCat("GptStepEngine: ", e.what_without_backtrace()));
  }
  return engine;
}

std::vector<GptStepEngine::LinearWeights*> GptStepEngine::PackedLayers() {
  std::vector<LinearWeights*> all;
  if (precision_ == Precision::kFp32) return all;
  // int8 leaves the music embedding in fp32: a music frame's 438 features mix scales from
  // hundreds (MFCC) down to hundredths (chroma, onset strength), and one int8 scale per row
  // rounds the small ones away (measured: that layer alone cost 1 point of top-1 agreement on
  // the demo model, docs/precision.md). It is a 438 x C product for one token in three.
  all.push_back(&heads_);
  if (precision_ != Precision::kInt8) all.push_back(&cond_);
  for (Layer& layer : layers_) {
    for (LinearWeights* w : {&layer.kvq, &layer.proj, &layer.fc1, &layer.fc2}) all.push_back(w);
  }
  return all;
}

void GptStepEngine::PackWeights(const WeightPackedCallback& on_packed) {
  const std::vector<LinearWeights*> all = PackedLayers();
  // One linear layer per task on every core (a one-off part of loading, whatever the intra-op
  // setting of the loading thread): the full-size model has 85 M weights to pack.
  std::atomic<size_t> next{0};
  std::exception_ptr failure;
  std::mutex failure_mutex;
  auto work = [&] {
    for (size_t i = next++; i < all.size(); i = next++) {
      try {
        const torch::Tensor weight = all[i]->weight.contiguous();
        all[i]->packed = PackedWeights::Pack(weight.data_ptr<float>(), weight.size(0),
                                             weight.size(1), precision_);
        if (on_packed) on_packed(all[i]->weight);
      } catch (...) {
        std::lock_guard<std::mutex> lock(failure_mutex);
        if (!failure) failure = std::current_exception();
      }
    }
  };
  const size_t threads =
      std::min<size_t>(all.size(), std::max(1u, std::thread::hardware_concurrency()));
  std::vector<std::thread> pool;
  for (size_t t = 1; t < threads; ++t) pool.emplace_back(work);
  work();
  for (std::thread& thread : pool) thread.join();
  if (failure) std::rethrow_exception(failure);
}

bool GptStepEngine::ReusesCache(const GptStepInput& input) const {
  const GptStreamCache& cache = *input.cache;
  return input.reuse_cache && !cache.keys.empty() && cache.window_start == input.window_start &&
         cache.cached_steps == input.context - 1 && input.context > 1;
}

int64_t GptStepEngine::NewTokens(const GptStepInput& input) const {
  if (input.cache == nullptr) return 3 * input.context;
  return ReusesCache(input) ? 3 : 3 * input.context;
}

void GptStepEngine::Attention(const Plan& plan, int64_t layer,
                              const std::vector<torch::Tensor>& kv_rows,
                              const std::vector<torch::Tensor>& q_rows, bool queries_are_new_tokens,
                              std::vector<torch::Tensor>* out) const {
  const int64_t c = n_embd_, heads = n_head_, hd = c / heads;
  const int64_t streams = static_cast<int64_t>(plan.streams.size());
  const int64_t threads = at::get_num_threads();
  // Work items = (stream, group of heads); split heads only when streams alone cannot use the
  // threads. Each head is its own small matmul either way, so grouping does not change results.
  const int64_t groups =
      streams >= threads ? 1 : std::min<int64_t>(heads, (threads + streams - 1) / streams);
  const double scale = 1.0 / std::sqrt(static_cast<double>(hd));
  auto item = [&](int64_t s, int64_t g) {
    c10::InferenceMode inference_mode;  // thread-local: parallel_for threads do not inherit it
    const Plan::Stream& st = plan.streams[s];
    const int64_t h0 = heads * g / groups, hc = heads * (g + 1) / groups - h0;
    const int64_t first_slot = 3 * st.first_time, keys = 3 * st.context;
    torch::Tensor k_cache = st.cache->keys[layer].narrow(0, h0, hc);  // (hc, 3B, hd)
    torch::Tensor v_cache = st.cache->values[layer].narrow(0, h0, hc);
    const torch::Tensor& kv = kv_rows[s];  // (rows, 2C): [key | value]
    k_cache.narrow(1, first_slot, st.rows)
        .copy_(kv.narrow(1, 0, c).view({st.rows, heads, hd}).narrow(1, h0, hc).transpose(0, 1));
    v_cache.narrow(1, first_slot, st.rows)
        .copy_(kv.narrow(1, c, c).view({st.rows, heads, hd}).narrow(1, h0, hc).transpose(0, 1));
    const torch::Tensor& q_all = q_rows[s];  // (queries, C)
    const int64_t queries = q_all.size(0);
    torch::Tensor q =
        q_all.view({queries, heads, hd}).narrow(1, h0, hc).transpose(0, 1);  // (hc, q, hd)
    torch::Tensor att =
        torch::bmm(q, k_cache.narrow(1, 0, keys).transpose(1, 2)) * scale;  // (hc, q, keys)
    if (queries_are_new_tokens && st.first_time < st.context - 1) {
      // Queries are the new tokens of several times (slots first_slot.. in order): mask the keys
      // of later times. Queries of the last time see every key.
      att.masked_fill_(blocked_.narrow(0, first_slot, queries).narrow(1, 0, keys),
                       -std::numeric_limits<float>::infinity());
    }
    att = torch::softmax(att, -1);
    torch::Tensor y = torch::bmm(att, v_cache.narrow(1, 0, keys));  // (hc, q, hd)
    (*out)[s].view({queries, heads, hd}).narrow(1, h0, hc).copy_(y.transpose(0, 1));
  };
  const int64_t items = streams * groups;
  if (items == 1 || threads == 1) {
    for (int64_t i = 0; i < items; ++i) item(i / groups, i % groups);
  } else {
    at::parallel_for(0, items, 1, [&](int64_t begin, int64_t end) {
      for (int64_t i = begin; i < end; ++i) item(i / groups, i % groups);
    });
  }
}

absl::Status GptStepEngine::ValidateInputs(absl::Span<const GptStepInput> inputs) const {
  std::set<const GptStreamCache*> caches;
  for (size_t s = 0; s < inputs.size(); ++s) {
    const GptStepInput& in = inputs[s];
    auto bad = [&](const std::string& what) {
      return absl::InvalidArgumentError(absl::StrCat("GptStepEngine::Step: input ", s, ": ", what));
    };
    if (in.cache == nullptr || in.music == nullptr || in.codes_up == nullptr ||
        in.codes_down == nullptr) {
      return bad("null cache, music or codes");
    }
    if (!caches.insert(in.cache).second) return bad("its cache is also used by another input");
    if (in.context < 1 || in.context > block_size_) {
      return bad(absl::StrCat("context ", in.context, " outside [1, ", block_size_, "]"));
    }
    if (in.window_start < 0) return bad("negative window start");
    for (int64_t i = 0; i < in.context; ++i) {
      if (in.codes_up[i] < 0 || in.codes_up[i] >= vocab_up_) {
        return bad(absl::StrCat("up code ", in.codes_up[i], " at window time ", i, " outside [0, ",
                                vocab_up_, ")"));
      }
      if (in.codes_down[i] < 0 || in.codes_down[i] >= vocab_down_) {
        return bad(absl::StrCat("down code ", in.codes_down[i], " at window time ", i,
                                " outside [0, ", vocab_down_, ")"));
      }
    }
  }
  return absl::OkStatus();
}

// Token j of a stream's new tokens is (time first_time + j / 3, stream j % 3). With the AVX-512
// skinny kernel every token goes through it (it beats sgemm at every row count here). Otherwise
// streams that recompute their window put their tokens in the row-stable BLAS group (a padded
// tile layout) and streams with one new time step their 3 tokens in the skinny group. Which group
// a token is in depends only on its own stream, so results do not depend on the batch.
GptStepEngine::Plan GptStepEngine::PlanRows(absl::Span<const GptStepInput> inputs) const {
  Plan plan;
  std::vector<uint8_t> blas_classes, blas_music_classes;
  int64_t skinny_rows = 0;
  for (const GptStepInput& in : inputs) {
    Plan::Stream st;
    st.cache = in.cache;
    st.context = in.context;
    st.incremental = ReusesCache(in);
    st.first_time = st.incremental ? in.context - 1 : 0;
    st.rows = 3 * (in.context - st.first_time);
    st.skinny = st.incremental || all_skinny_;
    if (st.skinny) {
      skinny_rows += st.rows;
    } else {
      for (int64_t j = 0; j < st.rows; ++j) {
        const int64_t slot = 3 * st.first_time + j;
        blas_classes.push_back(SlotClass(slot));
        if (j % 3 == 0) blas_music_classes.push_back(SlotClass(slot));
      }
    }
    plan.streams.push_back(std::move(st));
  }
  const RowLayout blas_layout = PlanRowLayout(blas_classes);
  const RowLayout music_layout = PlanRowLayout(blas_music_classes);
  plan.main = {blas_layout.rows, skinny_rows};
  plan.music = {music_layout.rows, skinny_rows / 3};
  int64_t blas_row = 0, blas_music_row = 0, skinny_row = 0;
  for (Plan::Stream& st : plan.streams) {
    for (int64_t j = 0; j < st.rows; ++j) {
      st.positions.push_back(st.skinny ? plan.main.blas_rows + skinny_row++
                                       : blas_layout.position[blas_row++]);
    }
    for (int64_t j = 0; j < st.rows; j += 3) {
      st.music_positions.push_back(st.skinny ? plan.music.blas_rows +
                                                   (st.positions[j] - plan.main.blas_rows) / 3
                                             : music_layout.position[blas_music_row++]);
    }
  }
  return plan;
}

void GptStepEngine::EnsureCache(GptStreamCache* cache) const {
  if (!cache->keys.empty()) return;
  const int64_t hd = n_embd_ / n_head_;
  for (int64_t l = 0; l < num_layers(); ++l) {
    cache->keys.push_back(torch::zeros({n_head_, 3 * block_size_, hd}));
    cache->values.push_back(torch::zeros({n_head_, 3 * block_size_, hd}));
  }
}

// cond_emb(music) for token stream 0, the code tables for 1 and 2, plus pos_emb, each new token
// at its planned row.
torch::Tensor GptStepEngine::Embed(const Plan& plan, absl::Span<const GptStepInput> inputs) const {
  torch::Tensor music = torch::zeros({plan.music.total(), n_music_});
  std::vector<int64_t> music_src, music_dst, music_pos, up_dst, up_pos, up_code, down_dst, down_pos,
      down_code;
  for (size_t s = 0; s < inputs.size(); ++s) {
    const Plan::Stream& st = plan.streams[s];
    const GptStepInput& in = inputs[s];
    for (int64_t time = st.first_time; time < st.context; ++time) {
      const int64_t j = 3 * (time - st.first_time);
      const int64_t mpos = st.music_positions[j / 3];
      std::memcpy(music[mpos].data_ptr<float>(), in.music + time * n_music_,
                  sizeof(float) * n_music_);
      music_src.push_back(mpos);
      music_dst.push_back(st.positions[j]);
      music_pos.push_back(time);
      up_dst.push_back(st.positions[j + 1]);
      up_pos.push_back(block_size_ + time);
      up_code.push_back(in.codes_up[time]);
      down_dst.push_back(st.positions[j + 2]);
      down_pos.push_back(2 * block_size_ + time);
      down_code.push_back(in.codes_down[time]);
    }
  }
  torch::Tensor cond = Linear(music, plan.music, cond_, /*gelu=*/false);
  // (rows, C) residual stream; padding rows stay finite
  torch::Tensor x = torch::zeros({plan.main.total(), n_embd_});
  x.index_copy_(0, LongTensor(music_dst),
                cond.index_select(0, LongTensor(music_src)) +
                    pos_emb_.index_select(0, LongTensor(music_pos)));
  x.index_copy_(0, LongTensor(up_dst),
                tok_emb_up_.index_select(0, LongTensor(up_code)) +
                    pos_emb_.index_select(0, LongTensor(up_pos)));
  x.index_copy_(0, LongTensor(down_dst),
                tok_emb_down_.index_select(0, LongTensor(down_code)) +
                    pos_emb_.index_select(0, LongTensor(down_pos)));
  return x;
}

// One transformer block over every new token: x (rows, C) in place.
void GptStepEngine::FullLayer(const Plan& plan, int64_t l,
                              const std::vector<torch::Tensor>& stream_rows,
                              torch::Tensor& x) const {
  const int64_t c = n_embd_, streams = static_cast<int64_t>(plan.streams.size());
  const Layer& w = layers_[l];
  std::vector<torch::Tensor> kv_rows(streams), q_rows(streams), attn_out(streams);
  torch::Tensor kvq = Linear(LayerNorm(x, w.ln1_weight, w.ln1_bias), plan.main, w.kvq, false);
  for (int64_t s = 0; s < streams; ++s) {
    torch::Tensor rows = kvq.index_select(0, stream_rows[s]);  // (rows, 3C)
    kv_rows[s] = rows.narrow(1, 0, 2 * c);
    q_rows[s] = rows.narrow(1, 2 * c, c);
    attn_out[s] = torch::empty({plan.streams[s].rows, c});
  }
  Attention(plan, l, kv_rows, q_rows, /*queries_are_new_tokens=*/true, &attn_out);
  torch::Tensor y = torch::zeros({plan.main.total(), c});
  for (int64_t s = 0; s < streams; ++s) y.index_copy_(0, stream_rows[s], attn_out[s]);
  x.add_(Linear(y, plan.main, w.proj, false));
  torch::Tensor hidden = Linear(LayerNorm(x, w.ln2_weight, w.ln2_bias), plan.main, w.fc1, true);
  x.add_(Linear(hidden, plan.main, w.fc2, false));
}

// The last block: keys/values for every new token (later steps attend to them), everything else
// only for the last time's up and down tokens, whose outputs feed the heads. Returns the logits
// (2S, vocab_up + vocab_down): row 2s is stream s's up token, 2s + 1 its down token.
torch::Tensor GptStepEngine::LastLayerLogits(const Plan& plan,
                                             const std::vector<torch::Tensor>& stream_rows,
                                             const torch::Tensor& x) const {
  const int64_t c = n_embd_, streams = static_cast<int64_t>(plan.streams.size());
  const int64_t last_layer = num_layers() - 1;
  const RowSplit query_split{0, 2 * streams};  // all skinny
  const Layer& w = layers_[last_layer];
  torch::Tensor h = LayerNorm(x, w.ln1_weight, w.ln1_bias);
  torch::Tensor kv = Linear(h, plan.main, w.kvq.Rows(0, 2 * c), false);
  std::vector<int64_t> query_src;
  for (const Plan::Stream& st : plan.streams) {
    const int64_t j_up = 3 * (st.context - 1 - st.first_time) + 1;
    query_src.push_back(st.positions[j_up]);
    query_src.push_back(st.positions[j_up + 1]);
  }
  torch::Tensor src = LongTensor(query_src);
  torch::Tensor xq = x.index_select(0, src);  // (2S, C)
  torch::Tensor q = Linear(h.index_select(0, src), query_split, w.kvq.Rows(2 * c, c), false);
  std::vector<torch::Tensor> kv_rows(streams), q_rows(streams), attn_out(streams);
  for (int64_t s = 0; s < streams; ++s) {
    kv_rows[s] = kv.index_select(0, stream_rows[s]);
    q_rows[s] = q.narrow(0, 2 * s, 2);
    attn_out[s] = torch::empty({2, c});
  }
  Attention(plan, last_layer, kv_rows, q_rows, /*queries_are_new_tokens=*/false, &attn_out);
  torch::Tensor yq = torch::cat(attn_out, 0);  // (2S, C)
  xq.add_(Linear(yq, query_split, w.proj, false));
  torch::Tensor hidden = Linear(LayerNorm(xq, w.ln2_weight, w.ln2_bias), query_split, w.fc1, true);
  xq.add_(Linear(hidden, query_split, w.fc2, false));
  return Linear(LayerNorm(xq, ln_f_weight_, ln_f_bias_), query_split, heads_, false);
}

absl::StatusOr<GptStepOutput> GptStepEngine::Step(absl::Span<const GptStepInput> inputs) const {
  c10::InferenceMode inference_mode;
  const int64_t streams = static_cast<int64_t>(inputs.size());
  if (streams == 0)
    return GptStepOutput{torch::empty({0, vocab_up_}), torch::empty({0, vocab_down_})};
  RETURN_IF_ERROR(ValidateInputs(inputs));  // before touching any cache

  try {
    const Plan plan = PlanRows(inputs);
    for (const GptStepInput& in : inputs) EnsureCache(in.cache);
    torch::Tensor x = Embed(plan, inputs);
    std::vector<torch::Tensor> stream_rows(streams);  // main-layout rows of each stream (long)
    for (int64_t s = 0; s < streams; ++s) stream_rows[s] = LongTensor(plan.streams[s].positions);
    for (int64_t l = 0; l + 1 < num_layers(); ++l) FullLayer(plan, l, stream_rows, x);
    torch::Tensor logits = LastLayerLogits(plan, stream_rows, x);

    GptStepOutput out;
    torch::Tensor per_stream = logits.view({streams, 2, vocab_up_ + vocab_down_});
    out.logits_up = per_stream.select(1, 0).narrow(1, 0, vocab_up_).contiguous();
    out.logits_down = per_stream.select(1, 1).narrow(1, vocab_up_, vocab_down_).contiguous();
    for (const GptStepInput& in : inputs) {
      in.cache->window_start = in.window_start;
      in.cache->cached_steps = in.context;
    }
    return out;
  } catch (const c10::Error& e) {
    for (const GptStepInput& in : inputs) in.cache->Invalidate();
    return absl::InternalError(absl::StrCat("GptStepEngine::Step: ", e.what_without_backtrace()));
  }
}

}  // namespace bailando::model
