// Model directory load/save and seeded random initialisation.
#include "core/model/model_io.h"

#include <cstring>
#include <filesystem>
#include <mutex>
#include <set>
#include <unordered_map>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "core/common/file_io.h"
#include "core/common/status_macros.h"
#include "core/model/layers.h"

namespace bailando::model {
namespace {

constexpr const char* kMaskSuffix = ".attn.mask";

void AppendNamed(const torch::nn::Module& module, const std::string& prefix, bool with_masks,
                 std::vector<std::pair<std::string, torch::Tensor>>* out) {
  for (const auto& item : module.named_parameters(/*recurse=*/true)) {
    out->emplace_back(prefix + item.key(), item.value());
  }
  for (const auto& item : module.named_buffers(/*recurse=*/true)) {
    if (!with_masks && absl::EndsWith(item.key(), kMaskSuffix)) continue;
    out->emplace_back(prefix + item.key(), item.value());
  }
}

std::vector<std::pair<std::string, torch::Tensor>> Collect(const BailandoModel& model,
                                                           bool with_masks) {
  std::vector<std::pair<std::string, torch::Tensor>> out;
  // The VQ-VAE's children are vqvae_up / vqvae_down and the GPT's gpt_base / gpt_head / critic_net:
  // the same top-level names as the original checkpoints' keys after `module.`.
  AppendNamed(*model.vqvae, "", with_masks, &out);
  AppendNamed(*model.gpt, "", with_masks, &out);
  return out;
}

std::string ShapeString(c10::IntArrayRef sizes) {
  std::string s = "[";
  for (size_t i = 0; i < sizes.size(); ++i) absl::StrAppend(&s, i ? ", " : "", sizes[i]);
  return s + "]";
}

// True when an entry is used in place from the mapping: F32 at a 4-byte aligned address, and
// at a whole float from byte 0 (MappedFloats' views count in floats from there).
bool MapsInPlace(const SafetensorsFile& file, const SafetensorsEntry& entry) {
  return entry.dtype == TensorDtype::kF32 && entry.offset % sizeof(float) == 0 &&
         reinterpret_cast<uintptr_t>(file.bytes()) % sizeof(float) == 0;
}

// The whole file as one float32 tensor (file_size / 4 elements from byte 0) whose deleter keeps
// the mapping alive. Every in-place entry is a view of this one storage, so that entries lying
// back to back in the file are back to back in the storage too: GptStepEngine's Stacked() then
// uses a stack group as one view instead of a copy.
torch::Tensor MappedFloats(const std::shared_ptr<const SafetensorsFile>& file) {
  return torch::from_blob(
      const_cast<uint8_t*>(file->bytes()),
      {static_cast<int64_t>(file->file_size() / sizeof(float))}, [keep = file](void*) {},
      torch::TensorOptions().dtype(torch::kFloat));
}

// A float32 view (or widened copy) of a validated safetensors entry; `mapped` is
// MappedFloats(file).
absl::StatusOr<torch::Tensor> EntryAsFloat(const SafetensorsFile& file, const torch::Tensor& mapped,
                                           const SafetensorsEntry& entry) {
  if (MapsInPlace(file, entry)) {
    // Zero-copy: a view at the entry's offset, in floats from byte 0.
    std::vector<int64_t> strides(entry.shape.size(), 1);
    for (size_t d = strides.size(); d-- > 1;) strides[d - 1] = strides[d] * entry.shape[d];
    return mapped.as_strided(entry.shape, strides,
                             static_cast<int64_t>(entry.offset / sizeof(float)));
  }
  void* data = const_cast<uint8_t*>(file.data(entry));
  torch::ScalarType stored;
  switch (entry.dtype) {
    case TensorDtype::kF32:
      stored = torch::kFloat;
      break;
    case TensorDtype::kF16:
      stored = torch::kHalf;
      break;
    case TensorDtype::kBF16:
      stored = torch::kBFloat16;
      break;
    default:
      return absl::InvalidArgumentError(absl::StrCat(file.origin(), ": tensor '", entry.name,
                                                     "' has dtype ", TensorDtypeName(entry.dtype),
                                                     "; weights must be F32, F16 or BF16"));
  }
  torch::Tensor tensor = torch::empty(entry.shape, torch::TensorOptions().dtype(stored));
  std::memcpy(tensor.data_ptr(), data, entry.byte_size);
  if (stored != torch::kFloat) tensor = tensor.to(torch::kFloat);
  return tensor;
}
// No NaN or Inf among a contiguous float32 tensor's elements (exponent bits all ones), in one
// pass that the compiler vectorises (blocks of 16 words, no early exit inside a block).
bool AllFinite(const torch::Tensor& tensor) {
  using Word = uint32_t __attribute__((may_alias));
  const Word* bits = static_cast<const Word*>(tensor.data_ptr());
  const int64_t n = tensor.numel();
  constexpr uint32_t kExponent = 0x7f800000u;
  constexpr int64_t kBlock = 16;
  uint32_t non_finite = 0;
  int64_t i = 0;
  for (; i + kBlock <= n; i += kBlock) {
    for (int64_t j = 0; j < kBlock; ++j) {
      non_finite |= static_cast<uint32_t>((bits[i + j] & kExponent) == kExponent);
    }
  }
  for (; i < n; ++i) non_finite |= static_cast<uint32_t>((bits[i] & kExponent) == kExponent);
  return non_finite == 0;
}

// The parameter groups GptStepEngine::Create stacks along dim 0, in its order: key, value, query
// weights and biases of every attention; head_up, head_down weights of every head. Only groups
// whose members share their trailing shape.
std::vector<std::vector<torch::Tensor>> StackGroups(const CrossCondGPT2Impl& gpt) {
  std::vector<std::vector<torch::Tensor>> groups;
  for (const auto& module : gpt.modules(/*include_self=*/false)) {
    if (const auto* attn = module->as<CausalCrossConditionalSelfAttention>()) {
      groups.push_back({attn->key->weight, attn->value->weight, attn->query->weight});
      groups.push_back({attn->key->bias, attn->value->bias, attn->query->bias});
    } else if (const auto* head = module->as<CrossCondGPTHead>()) {
      groups.push_back({head->head_up->weight, head->head_down->weight});
    }
  }
  std::vector<std::vector<torch::Tensor>> stackable;
  for (auto& group : groups) {
    bool ok = true;
    for (const torch::Tensor& t : group) {
      ok = ok && t.defined() && t.dim() == group[0].dim() &&
           t.sizes().slice(1) == group[0].sizes().slice(1);
    }
    if (ok) stackable.push_back(std::move(group));
  }
  return stackable;
}

// True when a stack group's entries are used in place and lie back to back in the file, in the
// group's order (as SaveModel writes them): they then load as one view of the mapping.
bool BackToBack(const SafetensorsFile& file, const std::vector<const SafetensorsEntry*>& entries) {
  for (size_t i = 0; i < entries.size(); ++i) {
    if (entries[i] == nullptr || !MapsInPlace(file, *entries[i])) return false;
    if (i > 0 && entries[i - 1]->offset + entries[i - 1]->byte_size != entries[i]->offset) {
      return false;
    }
  }
  return true;
}

// One buffer per stack group (rows of its members, in order), keyed by member: loading a group
// that is not back to back in the file into these slots makes the engine's stacking a view
// instead of a second copy.
std::unordered_map<const c10::TensorImpl*, torch::Tensor> StackedSlots(
    const std::vector<std::vector<torch::Tensor>>& groups) {
  std::unordered_map<const c10::TensorImpl*, torch::Tensor> slots;
  for (const auto& group : groups) {
    std::vector<int64_t> shape = group[0].sizes().vec();
    shape[0] = 0;
    for (const torch::Tensor& t : group) shape[0] += t.size(0);
    torch::Tensor stacked = torch::empty(shape);  // untouched until each part is loaded into it
    int64_t row = 0;
    for (const torch::Tensor& t : group) {
      slots[t.unsafeGetTensorImpl()] = stacked.narrow(0, row, t.size(0));
      row += t.size(0);
    }
  }
  return slots;
}

// StoredTensors in the order SaveModel writes them: each stack group's members back to back, in
// the group's order, where its first member stands (the loader maps such a group as one view).
std::vector<std::pair<std::string, torch::Tensor>> InFileOrder(const BailandoModel& model) {
  const std::vector<std::pair<std::string, torch::Tensor>> stored = StoredTensors(model);
  std::unordered_map<const c10::TensorImpl*, size_t> position;
  for (size_t i = 0; i < stored.size(); ++i) position[stored[i].second.unsafeGetTensorImpl()] = i;
  const std::vector<std::vector<torch::Tensor>> groups = StackGroups(*model.gpt);
  std::unordered_map<size_t, const std::vector<torch::Tensor>*> group_at;  // by first member
  for (const auto& group : groups) {
    bool all_stored = true;
    for (const torch::Tensor& t : group)
      all_stored = all_stored && position.count(t.unsafeGetTensorImpl());
    if (!all_stored) continue;
    size_t first = stored.size();
    for (const torch::Tensor& t : group) first = std::min(first, position[t.unsafeGetTensorImpl()]);
    group_at[first] = &group;
  }
  std::vector<bool> placed(stored.size(), false);
  std::vector<std::pair<std::string, torch::Tensor>> out;
  for (size_t i = 0; i < stored.size(); ++i) {
    if (auto it = group_at.find(i); it != group_at.end()) {
      for (const torch::Tensor& t : *it->second) {
        const size_t j = position[t.unsafeGetTensorImpl()];
        out.push_back(stored[j]);
        placed[j] = true;
      }
    }
    if (!placed[i]) {
      out.push_back(stored[i]);
      placed[i] = true;
    }
  }
  return out;
}

std::mutex& InitMutex() {
  static std::mutex mutex;
  return mutex;
}

}  // namespace

int64_t BailandoModel::num_parameters() const {
  int64_t n = 0;
  for (const auto& item : StoredTensors(*this)) n += item.second.numel();
  return n;
}

std::vector<std::pair<std::string, torch::Tensor>> StoredTensors(const BailandoModel& model) {
  return Collect(model, /*with_masks=*/false);
}

std::vector<std::pair<std::string, torch::Tensor>> StateDict(const BailandoModel& model) {
  return Collect(model, /*with_masks=*/true);
}

absl::StatusOr<BailandoModel> BuildModel(const ModelConfig& config) {
  RETURN_IF_ERROR(config.Validate());
  BailandoModel model;
  model.config = config;
  try {
    model.vqvae = SepVQVAER(config.up_half, config.down_half);
    model.gpt = CrossCondGPT2(config.gpt);
  } catch (const c10::Error& e) {
    return absl::InternalError(
        absl::StrCat("building the model failed: ", e.what_without_backtrace()));
  }
  model.vqvae->eval();
  model.gpt->eval();
  return model;
}

absl::StatusOr<BailandoModel> InitModel(const ModelConfig& config, uint64_t seed) {
  std::lock_guard<std::mutex> lock(InitMutex());
  torch::manual_seed(seed);
  ASSIGN_OR_RETURN(BailandoModel model, BuildModel(config));
  torch::NoGradGuard no_grad;
  InitGptWeightsLikeOriginal(*model.gpt);
  for (auto* vqvae : {&model.vqvae->vqvae_up, &model.vqvae->vqvae_down}) {
    for (const auto& block : (*vqvae)->bottleneck->level_blocks->children()) {
      block->as<BottleneckBlock>()->k.normal_(0.0, 1.0);
    }
  }
  model.config_json = config.ToJson();
  return model;
}

absl::StatusOr<BailandoModel> LoadModel(const std::string& dir) {
  const std::string config_path = (std::filesystem::path(dir) / kConfigFileName).string();
  const std::string weights_path = (std::filesystem::path(dir) / kWeightsFileName).string();
  std::error_code ec;
  if (!std::filesystem::is_directory(dir, ec)) {
    return absl::NotFoundError(absl::StrCat(dir, ": not a model directory (no such directory)"));
  }
  ASSIGN_OR_RETURN(std::string config_text, ReadFile(config_path));
  auto config = ModelConfig::Parse(config_text);
  if (!config.ok()) {
    return absl::Status(config.status().code(),
                        absl::StrCat(config_path, ": ", config.status().message()));
  }
  absl::StatusOr<BailandoModel> built;
  {
    // Every stored tensor is overwritten below: skip LibTorch's random initialisation (most of a
    // load's time before). The lock keeps InitModel's seeded draws out while the scope saves and
    // restores the global generator.
    std::lock_guard<std::mutex> lock(InitMutex());
    UninitializedParametersScope uninitialized;
    built = BuildModel(*config);
  }
  ASSIGN_OR_RETURN(BailandoModel model, std::move(built));
  model.config_json = config_text;
  ASSIGN_OR_RETURN(std::shared_ptr<SafetensorsFile> weights, SafetensorsFile::Open(weights_path));

  torch::NoGradGuard no_grad;
  std::set<std::string> used;
  try {
    const std::vector<std::pair<std::string, torch::Tensor>> stored = StoredTensors(model);
    std::unordered_map<const c10::TensorImpl*, const SafetensorsEntry*> entry_of;
    for (const auto& [name, target] : stored) {
      entry_of[target.unsafeGetTensorImpl()] = weights->Find(name);
    }
    std::vector<std::vector<torch::Tensor>> copied_groups;
    for (auto& group : StackGroups(*model.gpt)) {
      std::vector<const SafetensorsEntry*> entries;
      for (const torch::Tensor& t : group) entries.push_back(entry_of[t.unsafeGetTensorImpl()]);
      if (!BackToBack(*weights, entries)) copied_groups.push_back(std::move(group));
    }
    const auto slots = StackedSlots(copied_groups);
    const torch::Tensor mapped = MappedFloats(weights);
    weights->Prefault();  // every byte is read below (validation)
    for (const auto& [name, target] : stored) {
      const SafetensorsEntry* entry = weights->Find(name);
      if (entry == nullptr) {
        return absl::InvalidArgumentError(absl::StrCat(weights_path, ": missing tensor '", name,
                                                       "' (shape ", ShapeString(target.sizes()),
                                                       ")"));
      }
      if (c10::IntArrayRef(entry->shape) != target.sizes()) {
        return absl::InvalidArgumentError(
            absl::StrCat(weights_path, ": tensor '", name, "' has shape ", entry->ShapeString(),
                         ", the config needs ", ShapeString(target.sizes())));
      }
      ASSIGN_OR_RETURN(torch::Tensor value, EntryAsFloat(*weights, mapped, *entry));
      if (!AllFinite(value)) {
        return absl::InvalidArgumentError(absl::StrCat(weights_path, ": tensor '", name,
                                                       "' (file byte ", entry->offset,
                                                       ") contains NaN or Inf"));
      }
      bool maps_file = value.data_ptr() == static_cast<const void*>(weights->data(*entry));
      if (auto slot = slots.find(target.unsafeGetTensorImpl()); slot != slots.end()) {
        slot->second.copy_(value);
        value = slot->second;
        maps_file = false;
      }
      target.set_data(value);
      // Copied (stacked, widened or realigned): the file's pages of it are not needed resident.
      if (!maps_file) weights->Release(*entry);
      used.insert(name);
    }
    std::set<std::string> masks;
    for (const auto& item : StateDict(model)) {
      if (absl::EndsWith(item.first, kMaskSuffix)) masks.insert(item.first);
    }
    for (const SafetensorsEntry& entry : weights->entries()) {
      if (used.count(entry.name)) continue;
      if (!masks.count(entry.name)) {
        return absl::InvalidArgumentError(
            absl::StrCat(weights_path, ": unexpected tensor '", entry.name, "' (the config '",
                         model.config.name, "' has no such parameter)"));
      }
      // Optional: masks written by other tools must be the causal mask the model rebuilds.
      const int64_t block = model.config.gpt.block_size;
      ASSIGN_OR_RETURN(torch::Tensor mask, EntryAsFloat(*weights, mapped, entry));
      torch::Tensor expected = torch::tril(torch::ones({block, block})).view({1, 1, block, block});
      if (mask.sizes() != expected.sizes() || !torch::equal(mask, expected)) {
        return absl::InvalidArgumentError(absl::StrCat(weights_path, ": tensor '", entry.name,
                                                       "' is not tril(ones(", block, ", ", block,
                                                       "))"));
      }
    }
  } catch (const c10::Error& e) {
    return absl::InternalError(absl::StrCat(weights_path, ": ", e.what_without_backtrace()));
  }
  model.weights_file = std::move(weights);
  return model;
}

absl::Status SaveModel(const BailandoModel& model, const std::string& dir, TensorDtype storage) {
  torch::ScalarType dtype;
  switch (storage) {
    case TensorDtype::kF32:
      dtype = torch::kFloat;
      break;
    case TensorDtype::kF16:
      dtype = torch::kHalf;
      break;
    case TensorDtype::kBF16:
      dtype = torch::kBFloat16;
      break;
    default:
      return absl::InvalidArgumentError(absl::StrCat(
          "SaveModel: storage dtype ", TensorDtypeName(storage), " is not F32, F16 or BF16"));
  }
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec)
    return absl::PermissionDeniedError(absl::StrCat("cannot create ", dir, ": ", ec.message()));

  std::vector<torch::Tensor> keep_alive;
  std::vector<SafetensorsTensor> tensors;
  try {
    torch::NoGradGuard no_grad;
    for (const auto& [name, tensor] : InFileOrder(model)) {
      torch::Tensor stored = tensor.detach().to(torch::kCPU).to(dtype).contiguous();
      if (!torch::isfinite(stored.to(torch::kFloat)).all().item<bool>()) {
        return absl::InvalidArgumentError(absl::StrCat(
            "SaveModel: tensor '", name, "' has NaN/Inf values in ", TensorDtypeName(storage)));
      }
      keep_alive.push_back(stored);
      SafetensorsTensor t;
      t.name = name;
      t.dtype = storage;
      t.shape.assign(stored.sizes().begin(), stored.sizes().end());
      t.bytes =
          absl::MakeConstSpan(static_cast<const uint8_t*>(stored.data_ptr()), stored.nbytes());
      tensors.push_back(std::move(t));
    }
  } catch (const c10::Error& e) {
    return absl::InternalError(absl::StrCat("SaveModel: ", e.what_without_backtrace()));
  }
  const std::filesystem::path base(dir);
  RETURN_IF_ERROR(
      WriteSafetensors((base / kWeightsFileName).string(), tensors,
                       {{"format", kModelFormatName}, {"writer", "bailando SaveModel"}}));
  const std::string config_path = (base / kConfigFileName).string();
  return WriteFileAtomically(config_path, model.config.ToJson());
}

}  // namespace bailando::model
