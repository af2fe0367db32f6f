// The served models' versions and their states.
#include "service/models/model_registry.h"

#include <chrono>
#include <set>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "core/model/precision.h"
#include "service/observability/logging.h"

namespace bailando::service {
namespace {

std::string VersionName(const std::string& name, int64_t version) {
  return absl::StrCat(name, ":", version);
}

}  // namespace

const char* ModelVersionStateName(ModelVersionState state) {
  switch (state) {
    case ModelVersionState::kLoading:
      return "loading";
    case ModelVersionState::kReady:
      return "ready";
    case ModelVersionState::kFailed:
      return "failed";
    case ModelVersionState::kUnloading:
      return "unloading";
  }
  return "unknown";
}

ModelRegistry::ModelRegistry(Options options, Loader loader, CounterFamily* load_failures)
    : options_(std::move(options)), loader_(std::move(loader)), load_failures_(load_failures) {}

bool ModelRegistry::Gone(const Version& v) {
  return v.state == ModelVersionState::kUnloading && v.in_use.expired();
}

void ModelRegistry::Update(const std::vector<ModelVersionDir>& found) {
  std::vector<ModelVersionDir> to_load;
  {
    std::lock_guard<std::mutex> lock(mu_);
    to_load = PlanLocked(found);
  }
  for (const ModelVersionDir& dir : to_load) Load(dir);
}

std::vector<ModelVersionDir> ModelRegistry::PlanLocked(const std::vector<ModelVersionDir>& found) {
  std::set<std::pair<std::string, int64_t>> present;
  for (const ModelVersionDir& dir : found) present.insert({dir.name, dir.version});
  for (auto model = models_.begin(); model != models_.end();) {
    Versions& versions = model->second;
    for (auto it = versions.begin(); it != versions.end();) {
      Version& v = it->second;
      const bool removed = present.count({v.dir.name, it->first}) == 0;
      if (removed && v.state == ModelVersionState::kReady) {
        UnloadLocked(model->first, it->first, "its folder was removed", v);
      }
      const bool forget = Gone(v) || (removed && v.state == ModelVersionState::kFailed);
      it = forget ? versions.erase(it) : std::next(it);
    }
    model = versions.empty() ? models_.erase(model) : std::next(model);
  }
  std::map<std::string, std::vector<const ModelVersionDir*>> by_model;
  for (const ModelVersionDir& dir : found) by_model[dir.name].push_back(&dir);
  std::vector<ModelVersionDir> to_load;
  for (auto& [name, dirs] : by_model) {
    if (const ModelVersionDir* next = NextToLoadLocked(dirs)) {
      Version& loading = models_[name][next->version];
      loading = Version{};
      loading.dir = *next;
      to_load.push_back(*next);
    }
  }
  return to_load;
}

const ModelVersionDir* ModelRegistry::NextToLoadLocked(
    const std::vector<const ModelVersionDir*>& dirs) const {
  // Newest first (`dirs` ascend): the first version that has not failed with these very files,
  // unless it is loaded or loading already.
  for (auto dir = dirs.rbegin(); dir != dirs.rend(); ++dir) {
    const Version* v = FindLocked((*dir)->name, (*dir)->version);
    if (v == nullptr || v->state == ModelVersionState::kUnloading) return *dir;
    if (v->state != ModelVersionState::kFailed) return nullptr;  // ready or loading
    if (v->dir.fingerprint != (*dir)->fingerprint) return *dir;  // fixed since: retried
  }
  return nullptr;
}

const ModelRegistry::Version* ModelRegistry::FindLocked(const std::string& name,
                                                        int64_t version) const {
  auto model = models_.find(name);
  if (model == models_.end()) return nullptr;
  auto it = model->second.find(version);
  return it == model->second.end() ? nullptr : &it->second;
}

void ModelRegistry::Load(const ModelVersionDir& dir) {
  const auto start = std::chrono::steady_clock::now();
  absl::StatusOr<std::shared_ptr<DanceModel>> model;
  if (dir.bytes > options_.max_model_bytes) {
    // INVALID_ARGUMENT: the project's code for a file or folder over a size limit.
    model = absl::InvalidArgumentError(
        absl::StrCat("its folder holds ", dir.bytes,
                     " bytes, over --max_model_bytes = ", options_.max_model_bytes));
  } else {
    LogInfo(
        absl::StrCat("model ", VersionName(dir.name, dir.version), ": loading from ", dir.path));
    model = loader_(dir.path);
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::lock_guard<std::mutex> lock(mu_);
  PublishLocked(dir, std::move(model), seconds);
}

void ModelRegistry::PublishLocked(const ModelVersionDir& dir,
                                  absl::StatusOr<std::shared_ptr<DanceModel>> model,
                                  double seconds) {
  std::string name = dir.name;
  Version& v = models_[name][dir.version];
  if (!model.ok()) {
    v.state = ModelVersionState::kFailed;
    v.failure_reason = std::string(model.status().message());
    const std::string what = VersionName(name, dir.version);
    LogError(absl::StrCat("model ", what, ": loading the model from ", dir.path,
                          " failed (what serves stays): ", model.status().ToString()));
    if (first_failure_.ok()) {
      first_failure_ =
          absl::Status(model.status().code(), absl::StrCat(what, ": ", v.failure_reason));
    }
    if (load_failures_ != nullptr) load_failures_->WithLabel(name).Increment();
    return;
  }
  const ModelInfo& info = (*model)->info();
  v.state = ModelVersionState::kReady;
  v.precision = model::PrecisionName(info.precision);
  // The last reference (the registry's or a stream's) logs the unload.
  std::shared_ptr<DanceModel> loaded = *std::move(model);
  DanceModel* raw = loaded.get();
  v.model = std::shared_ptr<const DanceModel>(
      raw, [loaded = std::move(loaded),
            what = VersionName(name, dir.version)](const DanceModel*) mutable {
        loaded.reset();  // now: a weak_ptr (in_use) keeps this deleter, not the model, alive
        LogInfo(absl::StrCat("model ", what, ": unloaded"));
      });
  LogInfo(absl::StrCat("model ", VersionName(name, dir.version), ": loaded from ", dir.path, " in ",
                       seconds, " s (", info.num_parameters, " parameters); new streams take it"));
  // The reason reads "bf16 requested but ...: running fp32".
  LogInfo(absl::StrCat("model ", VersionName(name, dir.version), ": precision: ", v.precision,
                       info.precision_fallback_reason.empty()
                           ? ""
                           : absl::StrCat(" (", info.precision_fallback_reason, ")")));
  Versions& versions = models_[name];
  for (auto& [number, older] : versions) {
    if (number < dir.version && older.state == ModelVersionState::kReady) {
      UnloadLocked(name, number, absl::StrCat("version ", dir.version, " is ready"), older);
    }
  }
  if (options_.name_from_config && info.name != name && ValidModelName(info.name)) {
    auto node = models_.extract(name);
    node.key() = info.name;
    models_.insert(std::move(node));
  }
}

void ModelRegistry::UnloadLocked(const std::string& name, int64_t version, absl::string_view why,
                                 Version& v) {
  LogInfo(absl::StrCat("model ", VersionName(name, version), ": unloading, as ", why,
                       " (no new streams; it goes with its last stream)"));
  v.state = ModelVersionState::kUnloading;
  v.in_use = v.model;
  v.model.reset();
}

absl::Status ModelRegistry::FixDefaultModel() {
  std::lock_guard<std::mutex> lock(mu_);
  std::vector<std::string> names;
  for (const auto& [name, versions] : models_) names.push_back(name);
  if (!options_.default_model.empty()) {
    if (models_.count(options_.default_model) == 0) {
      return absl::InvalidArgumentError(absl::StrCat(
          "--default_model '", options_.default_model,
          "' is not in the model repository (it has: ", absl::StrJoin(names, ", "), ")"));
    }
    default_model_ = options_.default_model;
    return absl::OkStatus();
  }
  if (names.size() > 1) {
    return absl::InvalidArgumentError(
        absl::StrCat("the model repository has several models (", absl::StrJoin(names, ", "),
                     "): name the one GenerateOptions.model = \"\" takes with --default_model"));
  }
  if (names.size() == 1) default_model_ = names[0];
  return absl::OkStatus();
}

std::string ModelRegistry::default_model() const {
  std::lock_guard<std::mutex> lock(mu_);
  return default_model_;
}

std::string ModelRegistry::AvailableLocked() const {
  std::vector<std::string> served;
  for (const auto& [name, versions] : models_) {
    for (const auto& [number, v] : versions) {
      if (v.state == ModelVersionState::kReady) served.push_back(VersionName(name, number));
    }
  }
  return served.empty() ? "none yet" : absl::StrJoin(served, ", ");
}

const ModelRegistry::Version* ModelRegistry::Choose(const Versions& versions,
                                                    std::optional<int64_t> version,
                                                    int64_t* number) {
  if (version) {
    auto it = versions.find(*version);
    if (it == versions.end() || it->second.state == ModelVersionState::kUnloading) return nullptr;
    *number = it->first;
    return &it->second;
  }
  // The newest READY version; else the newest LOADING one (retry soon); else the newest FAILED
  // one (why).
  for (ModelVersionState wanted :
       {ModelVersionState::kReady, ModelVersionState::kLoading, ModelVersionState::kFailed}) {
    for (auto it = versions.rbegin(); it != versions.rend(); ++it) {
      if (it->second.state != wanted) continue;
      *number = it->first;
      return &it->second;
    }
  }
  return nullptr;
}

absl::StatusOr<ServedModel> ModelRegistry::Pick(absl::string_view selector_text,
                                                absl::string_view field) const {
  absl::StatusOr<ModelSelector> selector = ParseModelSelector(selector_text, field);
  if (!selector.ok()) return selector.status();
  std::lock_guard<std::mutex> lock(mu_);
  const std::string name = selector->name.empty() ? default_model_ : selector->name;
  const std::string asked = selector->version ? VersionName(name, *selector->version) : name;
  auto model = models_.find(name);
  if (model == models_.end()) {
    return absl::NotFoundError(absl::StrCat(field, " = '", selector_text, "': no model '", name,
                                            "' (available: ", AvailableLocked(), ")"));
  }
  int64_t number = 0;
  const Version* chosen = Choose(model->second, selector->version, &number);
  if (chosen == nullptr) {
    return absl::NotFoundError(absl::StrCat(field, " = '", selector_text, "': ", asked,
                                            " is not served (available: ", AvailableLocked(), ")"));
  }
  switch (chosen->state) {
    case ModelVersionState::kReady:
      return ServedModel{name, number, chosen->model};
    case ModelVersionState::kLoading:
      return absl::UnavailableError(absl::StrCat(
          field, ": ", VersionName(name, number),
          " is still loading; retry in a few seconds (ListModels says when it is READY)"));
    case ModelVersionState::kFailed:
      return absl::FailedPreconditionError(absl::StrCat(field, ": ", VersionName(name, number),
                                                        " failed to load: ", chosen->failure_reason,
                                                        " (available: ", AvailableLocked(), ")"));
    case ModelVersionState::kUnloading:
      break;
  }
  return absl::InternalError("unreachable: an unloading version was chosen");
}

std::vector<ModelListing> ModelRegistry::List() const {
  std::lock_guard<std::mutex> lock(mu_);
  std::vector<ModelListing> listing;
  for (const auto& [name, versions] : models_) {
    ModelListing model{name, {}};
    for (const auto& [number, v] : versions) {
      if (Gone(v)) continue;
      model.versions.push_back(
          ModelVersionListing{number, v.state, v.failure_reason, v.precision, v.dir.bytes});
    }
    if (!model.versions.empty()) listing.push_back(std::move(model));
  }
  return listing;
}

bool ModelRegistry::ready() const { return !ready_models().empty(); }

std::vector<std::string> ModelRegistry::ready_models() const {
  std::lock_guard<std::mutex> lock(mu_);
  std::vector<std::string> names;
  for (const auto& [name, versions] : models_) {
    for (const auto& [number, v] : versions) {
      if (v.state == ModelVersionState::kReady) {
        names.push_back(name);
        break;
      }
    }
  }
  return names;
}

absl::Status ModelRegistry::first_failure() const {
  std::lock_guard<std::mutex> lock(mu_);
  return first_failure_;
}

}  // namespace bailando::service
