// The served models: every version found in the repository, its state (loading, ready, failed,
// unloading), and the version a new stream takes. Loads run on the caller's thread (the server's
// model thread) without the lock, so streams keep being served meanwhile.
//
// Reference counting: a stream holds its version's model (ServedModel::model, a shared_ptr) until
// it ends. A version that a newer READY one replaces, or whose folder was removed, drops the
// registry's own reference at once (UNLOADING: no new streams); its memory goes with the last
// stream's reference, and it leaves the list then.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "core/generation/dance_model.h"
#include "service/models/model_repository.h"
#include "service/observability/metrics.h"

namespace bailando::service {

enum class ModelVersionState { kLoading, kReady, kFailed, kUnloading };
// "loading" | "ready" | "failed" | "unloading" (logs and the metric's label).
const char* ModelVersionStateName(ModelVersionState state);

// The version a stream runs on.
struct ServedModel {
  std::string name;
  int64_t version = 0;
  std::shared_ptr<const DanceModel> model;
};

// What ListModels reports.
struct ModelVersionListing {
  int64_t version = 0;
  ModelVersionState state = ModelVersionState::kLoading;
  std::string failure_reason;  // kFailed
  std::string precision;       // kReady, kUnloading
  int64_t memory_bytes = 0;    // the folder's bytes (ModelVersionDir::bytes)
};
struct ModelListing {
  std::string name;
  std::vector<ModelVersionListing> versions;  // ascending
};

class ModelRegistry {
 public:
  // DanceModel::Load of a version folder (behind StatusFromExceptions).
  using Loader =
      std::function<absl::StatusOr<std::shared_ptr<DanceModel>>(const std::string& path)>;
  struct Options {
    std::string default_model;    // empty: the only model (FixDefaultModel)
    int64_t max_model_bytes = 0;  // a folder with more bytes fails without loading
    // --model_dir: the one model is named by its config ("name") once it has loaded. For one
    // Update only (a re-read would find the folder's name, not the config's).
    bool name_from_config = false;
  };

  // `load_failures` (bailando_model_load_failures_total{model}) may be null.
  ModelRegistry(Options options, Loader loader, CounterFamily* load_failures);

  // Makes the registry follow what the repository holds now (`found`, ScanModelRepository):
  // per model, the newest version folder that has not failed as it is loads, beside what
  // serves; once READY, the model's older versions unload. A version that fails to load leaves
  // what serves alone (FAILED, with the reason; retried when its files change). A removed folder's
  // version unloads. Blocks while it loads; one caller at a time.
  void Update(const std::vector<ModelVersionDir>& found);

  // After the first Update: the model GenerateOptions.model = "" takes. INVALID_ARGUMENT when
  // Options::default_model is not in the repository, or when it is empty and there are several
  // models.
  absl::Status FixDefaultModel();
  std::string default_model() const;

  // The version a stream (or GetModelInfo) takes for GenerateOptions.model = `selector` (`field`
  // names it in messages): the newest READY version of the model, or the version asked for.
  // INVALID_ARGUMENT (malformed), NOT_FOUND (no such model or version; the message lists what
  // is served), UNAVAILABLE (still loading), FAILED_PRECONDITION (it failed to load: why).
  absl::StatusOr<ServedModel> Pick(absl::string_view selector, absl::string_view field) const;

  std::vector<ModelListing> List() const;
  // Some model has a READY version (the server can take a stream).
  bool ready() const;
  // The names of the models with a READY version.
  std::vector<std::string> ready_models() const;
  // The first load failure, its message "name:version: reason" (start-up errors); OK if none.
  absl::Status first_failure() const;

 private:
  struct Version {
    ModelVersionState state = ModelVersionState::kLoading;
    ModelVersionDir dir;
    std::string failure_reason;
    std::string precision;
    std::shared_ptr<const DanceModel> model;  // kReady
    std::weak_ptr<const DanceModel> in_use;   // kUnloading: alive while streams hold it
  };
  using Versions = std::map<int64_t, Version>;

  // With mu_ held: unloads what `found` no longer has, and returns the versions to load (now
  // kLoading).
  std::vector<ModelVersionDir> PlanLocked(const std::vector<ModelVersionDir>& found);
  // With mu_ held: of one model's version folders (ascending), the one to load now, or null.
  const ModelVersionDir* NextToLoadLocked(const std::vector<const ModelVersionDir*>& dirs) const;
  const Version* FindLocked(const std::string& name, int64_t version) const;
  // Loads one version (without mu_) and publishes the result.
  void Load(const ModelVersionDir& dir);
  void PublishLocked(const ModelVersionDir& dir, absl::StatusOr<std::shared_ptr<DanceModel>> model,
                     double seconds);
  static void UnloadLocked(const std::string& name, int64_t version, absl::string_view why,
                           Version& v);
  // With mu_ held: "a:2, b:1" (what is served), for NOT_FOUND messages.
  std::string AvailableLocked() const;
  // The version of `versions` (one model's) a pick takes (`version`: the one asked for), or null;
  // its number in `*number`.
  static const Version* Choose(const Versions& versions, std::optional<int64_t> version,
                               int64_t* number);
  static bool Gone(const Version& v);  // kUnloading and no stream holds it any more

  const Options options_;
  const Loader loader_;
  CounterFamily* const load_failures_;
  mutable std::mutex mu_;
  std::map<std::string, Versions> models_;
  std::string default_model_;
  absl::Status first_failure_;
};

}  // namespace bailando::service
