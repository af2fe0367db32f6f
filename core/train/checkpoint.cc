// Checkpoint writing (atomic directory swap) and restoring.
#include "core/train/checkpoint.h"

#include <cstring>
#include <filesystem>

#include "absl/strings/str_cat.h"
#include "core/common/file_io.h"
#include "core/common/status_macros.h"
#include "core/model/safetensors.h"
#include "core/train/training_model.h"

namespace bailando::train {
namespace fs = std::filesystem;
namespace {

constexpr char kCheckpointName[] = "checkpoint";
constexpr char kStateJson[] = "state.json";
constexpr char kStateTensors[] = "state.safetensors";

std::string OptimizerFile(const std::string& name) {
  return absl::StrCat("optimizer-", name, ".pt");
}

absl::Status WriteTensors(const std::string& path, const NamedTensors& tensors) {
  std::vector<torch::Tensor> keep;
  std::vector<model::SafetensorsTensor> out;
  for (const auto& [name, tensor] : tensors) {
    torch::Tensor t = tensor.detach().cpu().contiguous();
    model::SafetensorsTensor st;
    st.name = name;
    if (t.scalar_type() == torch::kLong) {
      st.dtype = model::TensorDtype::kI64;
    } else {
      t = t.to(torch::kFloat);
      st.dtype = model::TensorDtype::kF32;
    }
    keep.push_back(t);
    st.shape.assign(t.sizes().begin(), t.sizes().end());
    st.bytes = absl::Span<const uint8_t>(static_cast<const uint8_t*>(t.data_ptr()), t.nbytes());
    out.push_back(std::move(st));
  }
  return model::WriteSafetensors(path, out, {{"format", "bailando-training-state"}});
}

absl::StatusOr<std::map<std::string, torch::Tensor>> ReadTensors(const std::string& path) {
  ASSIGN_OR_RETURN(std::shared_ptr<model::SafetensorsFile> file,
                   model::SafetensorsFile::Open(path));
  std::map<std::string, torch::Tensor> out;
  for (const model::SafetensorsEntry& e : file->entries()) {
    torch::ScalarType type;
    if (e.dtype == model::TensorDtype::kF32) {
      type = torch::kFloat;
    } else if (e.dtype == model::TensorDtype::kI64) {
      type = torch::kLong;
    } else {
      return absl::InvalidArgumentError(absl::StrCat(path, ": tensor '", e.name, "' has dtype ",
                                                     model::TensorDtypeName(e.dtype),
                                                     "; expected F32 or I64"));
    }
    torch::Tensor t = torch::empty(e.shape, torch::TensorOptions().dtype(type));
    std::memcpy(t.data_ptr(), file->data(e), e.byte_size);
    out.emplace(e.name, t);
  }
  return out;
}

}  // namespace

std::string CheckpointDir(const std::string& run_dir) {
  return (fs::path(run_dir) / kCheckpointName).string();
}

bool HasCheckpoint(const std::string& run_dir) {
  std::error_code ec;
  return fs::exists(fs::path(CheckpointDir(run_dir)) / kStateJson, ec);
}

absl::Status PrepareRunDir(const std::string& run_dir, bool resume) {
  std::error_code ec;
  fs::create_directories(run_dir, ec);
  if (ec || !fs::is_directory(run_dir, ec)) {
    return absl::FailedPreconditionError(
        absl::StrCat(run_dir, ": cannot create the run directory"));
  }
  if (!resume) {
    fs::remove_all(CheckpointDir(run_dir), ec);
    fs::remove(TrainLogPath(run_dir), ec);
  }
  return absl::OkStatus();
}

std::string TrainLogPath(const std::string& run_dir) {
  return (fs::path(run_dir) / "train_log.jsonl").string();
}

std::string DataFingerprint(const std::vector<std::pair<std::string, int64_t>>& clips) {
  std::string out = absl::StrCat(clips.size(), " clips:");
  for (const auto& [name, frames] : clips) absl::StrAppend(&out, " ", name, ":", frames);
  return out;
}

absl::Status SaveCheckpoint(const std::string& run_dir, const model::BailandoModel& model,
                            const NamedOptimizers& optimizers, const NamedTensors& tensors,
                            const CheckpointState& state) {
  const fs::path final_dir = CheckpointDir(run_dir);
  const fs::path tmp_dir = final_dir.string() + ".tmp";
  const fs::path old_dir = final_dir.string() + ".old";
  std::error_code ec;
  fs::remove_all(tmp_dir, ec);
  fs::create_directories(tmp_dir, ec);
  if (ec) return absl::InternalError(absl::StrCat(tmp_dir.string(), ": ", ec.message()));
  RETURN_IF_ERROR(model::SaveModel(model, (tmp_dir / "model").string(), model::TensorDtype::kF32));
  try {
    for (const auto& [name, optimizer] : optimizers) {
      torch::save(*optimizer, (tmp_dir / OptimizerFile(name)).string());
    }
  } catch (const c10::Error& e) {
    return absl::InternalError(
        absl::StrCat("saving the optimizer state: ", e.what_without_backtrace()));
  }
  RETURN_IF_ERROR(WriteTensors((tmp_dir / kStateTensors).string(), tensors));
  nlohmann::json j = {{"stage", state.stage},
                      {"step", state.step},
                      {"total_steps", state.total_steps},
                      {"seed", state.seed},
                      {"training_config", nlohmann::json::parse(state.training_config_json)},
                      {"data", state.data_fingerprint},
                      {"extra", state.extra}};
  RETURN_IF_ERROR(WriteFileAtomically((tmp_dir / kStateJson).string(), j.dump(2) + "\n"));
  fs::remove_all(old_dir, ec);
  if (fs::exists(final_dir, ec)) {
    fs::rename(final_dir, old_dir, ec);
    if (ec)
      return absl::InternalError(
          absl::StrCat("replacing ", final_dir.string(), ": ", ec.message()));
  }
  fs::rename(tmp_dir, final_dir, ec);
  if (ec)
    return absl::InternalError(absl::StrCat("renaming ", tmp_dir.string(), ": ", ec.message()));
  fs::remove_all(old_dir, ec);
  return absl::OkStatus();
}

absl::StatusOr<LoadedCheckpoint> LoadCheckpoint(const std::string& run_dir,
                                                model::BailandoModel* model,
                                                const NamedOptimizers& optimizers,
                                                const CheckpointState& expected) {
  const fs::path dir = CheckpointDir(run_dir);
  ASSIGN_OR_RETURN(std::string text, ReadFile((dir / kStateJson).string()));
  nlohmann::json j = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded() || !j.is_object()) {
    return absl::InvalidArgumentError(
        absl::StrCat((dir / kStateJson).string(), ": not valid JSON"));
  }
  LoadedCheckpoint out;
  try {
    out.state.stage = j.at("stage").get<std::string>();
    out.state.step = j.at("step").get<int64_t>();
    out.state.total_steps = j.at("total_steps").get<int64_t>();
    out.state.seed = j.at("seed").get<uint64_t>();
    out.state.training_config_json = j.at("training_config").dump(2);
    out.state.data_fingerprint = j.at("data").get<std::string>();
    out.state.extra = j.at("extra");
  } catch (const nlohmann::json::exception& e) {
    return absl::InvalidArgumentError(absl::StrCat((dir / kStateJson).string(), ": ", e.what()));
  }
  auto mismatch = [&](const std::string& what) {
    return absl::FailedPreconditionError(absl::StrCat(
        dir.string(), ": cannot resume, the checkpoint has another ", what,
        " (start a new run in another --out directory, or drop --resume to overwrite)"));
  };
  if (out.state.stage != expected.stage)
    return mismatch(absl::StrCat("stage (", out.state.stage, ")"));
  if (out.state.seed != expected.seed) return mismatch(absl::StrCat("seed (", out.state.seed, ")"));
  // Only the seed and this stage's own section matter: another stage's schedule (say, more GPT
  // iterations) must not invalidate a VQ-VAE checkpoint.
  {
    const nlohmann::json want = nlohmann::json::parse(expected.training_config_json);
    const nlohmann::json& have = j.at("training_config");
    for (const char* key : {"seed", expected.stage.c_str()}) {
      if (want.value(key, nlohmann::json()) != have.value(key, nlohmann::json())) {
        return mismatch(absl::StrCat("training config (\"", key, "\")"));
      }
    }
  }
  if (out.state.data_fingerprint != expected.data_fingerprint) return mismatch("training data");
  if (out.state.step < 0 || out.state.step > out.state.total_steps) {
    return absl::InvalidArgumentError(absl::StrCat((dir / kStateJson).string(), ": step ",
                                                   out.state.step, " of ", out.state.total_steps));
  }

  ASSIGN_OR_RETURN(model::BailandoModel saved, model::LoadModel((dir / "model").string()));
  if (saved.config.ToJson() != model->config.ToJson()) return mismatch("model config");
  RETURN_IF_ERROR(CopyTensors(saved, model, "").status());
  try {
    for (const auto& [name, optimizer] : optimizers) {
      const fs::path path = dir / OptimizerFile(name);
      if (fs::exists(path)) torch::load(*optimizer, path.string());
    }
  } catch (const c10::Error& e) {
    return absl::InvalidArgumentError(absl::StrCat(
        dir.string(), ": restoring the optimizer state: ", e.what_without_backtrace()));
  }
  ASSIGN_OR_RETURN(out.tensors, ReadTensors((dir / kStateTensors).string()));
  return out;
}

}  // namespace bailando::train
