// Model export with a reload check.
#include "core/train/model_export.h"

#include <filesystem>
#include <map>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/common/status_macros.h"
#include "core/model/model_io.h"

namespace bailando::train {

absl::StatusOr<std::string> ExportModel(const std::string& model_dir, const std::string& out_dir,
                                        model::TensorDtype storage, const std::string& name) {
  ASSIGN_OR_RETURN(model::BailandoModel m, model::LoadModel(model_dir));
  if (!name.empty()) m.config.name = name;
  if (std::filesystem::weakly_canonical(model_dir) == std::filesystem::weakly_canonical(out_dir)) {
    return absl::InvalidArgumentError(
        "export-model: --out must differ from --model (the weights are mapped)");
  }
  RETURN_IF_ERROR(model::SaveModel(m, out_dir, storage));
  ASSIGN_OR_RETURN(model::BailandoModel copy, model::LoadModel(out_dir));
  std::map<std::string, torch::Tensor> exported;
  for (auto& [n, t] : model::StoredTensors(copy)) exported.emplace(n, t);
  double worst = 0, worst_rel = 0;
  std::string worst_name;
  torch::NoGradGuard no_grad;
  for (auto& [n, t] : model::StoredTensors(m)) {
    auto it = exported.find(n);
    if (it == exported.end())
      return absl::InternalError(absl::StrCat("export-model: '", n, "' missing after export"));
    const double diff = (it->second - t).abs().max().item<double>();
    const double scale = t.abs().max().item<double>();
    if (diff > worst) {
      worst = diff;
      worst_name = n;
      worst_rel = scale > 0 ? diff / scale : 0;
    }
  }
  std::error_code ec;
  const auto bytes =
      std::filesystem::file_size(std::filesystem::path(out_dir) / model::kWeightsFileName, ec);
  return absl::StrFormat(
      "%d parameters, %s weights %.2f MB, largest rounding %.3g (%.2g of max |w|, %s)",
      m.num_parameters(), model::TensorDtypeName(storage), static_cast<double>(bytes) / 1e6, worst,
      worst_rel, worst_name.empty() ? "-" : worst_name);
}

}  // namespace bailando::train
