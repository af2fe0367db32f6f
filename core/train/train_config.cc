// Parsing, validation and canonical form of the training configuration.
#include "core/train/train_config.h"

#include <algorithm>
#include <cmath>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "core/common/file_io.h"
#include "core/common/json_reader.h"
#include "core/common/status_macros.h"
#include "nlohmann/json.hpp"

namespace bailando::train {
namespace {

using Json = nlohmann::json;

absl::Status KeyError(const std::string& path, const std::string& what) {
  return absl::InvalidArgumentError(absl::StrCat("config: 'training.", path, "' ", what));
}

absl::Status ReadSchedule(JsonObjectReader& r, const std::string& prefix, ScheduleConfig* s) {
  RETURN_IF_ERROR(r.ReadOptional(prefix + "iterations", &s->iterations));
  RETURN_IF_ERROR(r.ReadOptional(prefix + "epochs", &s->epochs));
  RETURN_IF_ERROR(r.ReadOptional(prefix + "log_every", &s->log_every));
  RETURN_IF_ERROR(r.ReadOptional(prefix + "checkpoint_every", &s->checkpoint_every));
  return absl::OkStatus();
}

absl::Status ReadOptimizer(JsonObjectReader& r, const std::string& prefix, OptimizerConfig* o) {
  RETURN_IF_ERROR(r.ReadOptional(prefix + "lr", &o->lr));
  std::vector<double> betas(o->betas.begin(), o->betas.end());
  RETURN_IF_ERROR(r.ReadOptional(prefix + "betas", &betas));
  if (betas.size() != 2) return r.Error(prefix + "betas", "must be [beta1, beta2]");
  o->betas = {betas[0], betas[1]};
  RETURN_IF_ERROR(r.ReadOptional(prefix + "weight_decay", &o->weight_decay));
  RETURN_IF_ERROR(r.ReadOptional(prefix + "lr_milestones", &o->lr_milestones));
  RETURN_IF_ERROR(r.ReadOptional(prefix + "lr_milestone_epochs", &o->lr_milestone_epochs));
  // Milestones given in iterations replace the (default) epoch milestones.
  if (!o->lr_milestones.empty()) o->lr_milestone_epochs.clear();
  RETURN_IF_ERROR(r.ReadOptional(prefix + "lr_gamma", &o->lr_gamma));
  return absl::OkStatus();
}

Json ScheduleJson(const ScheduleConfig& s) {
  return {{"iterations", s.iterations},
          {"epochs", s.epochs},
          {"log_every", s.log_every},
          {"checkpoint_every", s.checkpoint_every}};
}

Json OptimizerJson(const OptimizerConfig& o) {
  return {{"lr", o.lr},
          {"betas", o.betas},
          {"weight_decay", o.weight_decay},
          {"lr_milestones", o.lr_milestones},
          {"lr_milestone_epochs", o.lr_milestone_epochs},
          {"lr_gamma", o.lr_gamma}};
}

absl::Status CheckSchedule(const ScheduleConfig& s, const std::string& path) {
  if (s.iterations < 0) return KeyError(path + "iterations", "must be >= 0");
  if (s.epochs < 0) return KeyError(path + "epochs", "must be >= 0");
  if (s.log_every < 1) return KeyError(path + "log_every", "must be >= 1");
  if (s.checkpoint_every < 1) return KeyError(path + "checkpoint_every", "must be >= 1");
  return absl::OkStatus();
}

absl::Status CheckRuns(const ScheduleConfig& s, const std::string& path) {
  if (s.iterations == 0 && s.epochs == 0)
    return KeyError(path + "iterations", "or epochs must be > 0");
  return absl::OkStatus();
}

absl::Status CheckOptimizer(const OptimizerConfig& o, const std::string& path) {
  if (!(o.lr > 0) || o.lr > 1) return KeyError(path + "lr", "must be in (0, 1]");
  for (double b : o.betas) {
    if (!(b >= 0 && b < 1)) return KeyError(path + "betas", "must be in [0, 1)");
  }
  if (o.weight_decay < 0) return KeyError(path + "weight_decay", "must be >= 0");
  if (!(o.lr_gamma > 0)) return KeyError(path + "lr_gamma", "must be > 0");
  for (int64_t m : o.lr_milestones) {
    if (m < 0) return KeyError(path + "lr_milestones", "must be >= 0");
  }
  for (double m : o.lr_milestone_epochs) {
    if (m < 0) return KeyError(path + "lr_milestone_epochs", "must be >= 0");
  }
  return absl::OkStatus();
}

}  // namespace

absl::Status TrainingConfig::Validate() const {
  RETURN_IF_ERROR(CheckSchedule(vqvae.schedule, "vqvae."));
  RETURN_IF_ERROR(CheckRuns(vqvae.schedule, "vqvae."));
  RETURN_IF_ERROR(CheckRuns(gpt.schedule, "gpt."));
  RETURN_IF_ERROR(CheckRuns(actor_critic.schedule, "actor_critic."));
  RETURN_IF_ERROR(CheckOptimizer(vqvae.optimizer, "vqvae."));
  RETURN_IF_ERROR(CheckSchedule(vqvae.root_schedule, "vqvae.root_"));
  RETURN_IF_ERROR(CheckOptimizer(vqvae.root_optimizer, "vqvae.root_"));
  if (vqvae.batch_size < 1 || vqvae.root_batch_size < 1)
    return KeyError("vqvae.batch_size", "must be >= 1");
  if (vqvae.window < 16 || vqvae.window % 8 != 0)
    return KeyError("vqvae.window", "must be a multiple of 8, >= 16");
  if (vqvae.move < 1 || vqvae.root_move < 1) return KeyError("vqvae.move", "must be >= 1");
  if (vqvae.vel < 0 || vqvae.acc < 0 || vqvae.root_acc < 0)
    return KeyError("vqvae.vel/acc", "must be >= 0");
  RETURN_IF_ERROR(CheckSchedule(gpt.schedule, "gpt."));
  RETURN_IF_ERROR(CheckOptimizer(gpt.optimizer, "gpt."));
  if (gpt.batch_size < 1) return KeyError("gpt.batch_size", "must be >= 1");
  if (gpt.move < 8 || gpt.move % 8 != 0)
    return KeyError("gpt.move", "must be a positive multiple of 8 frames");
  const ActorCriticStageConfig& ac = actor_critic;
  RETURN_IF_ERROR(CheckSchedule(ac.schedule, "actor_critic."));
  RETURN_IF_ERROR(CheckOptimizer(ac.optimizer, "actor_critic."));
  if (ac.batch_size < 1) return KeyError("actor_critic.batch_size", "must be >= 1");
  if (ac.windows_per_epoch < 0) return KeyError("actor_critic.windows_per_epoch", "must be >= 0");
  if (!(ac.gamma >= 0 && ac.gamma <= 1)) return KeyError("actor_critic.gamma", "must be in [0, 1]");
  if (ac.critic_iter < 0 || ac.actor_iter < 0 || ac.critic_iter + ac.actor_iter < 1) {
    return KeyError("actor_critic.critic_iter", "and actor_iter must be >= 0 with a positive sum");
  }
  if (ac.pretrain_critic_epochs < 0)
    return KeyError("actor_critic.pretrain_critic_epochs", "must be >= 0");
  if (!(ac.critic_lr_scale > 0)) return KeyError("actor_critic.critic_lr_scale", "must be > 0");
  if (!(ac.rollout_temperature >= 0 && ac.rollout_temperature <= 10)) {
    return KeyError("actor_critic.rollout_temperature", "must be in [0, 10]");
  }
  if (ac.reward_rate < 0) return KeyError("actor_critic.reward_rate", "must be >= 0");
  if (!(ac.speed_reward_weight >= 0)) {
    return KeyError("actor_critic.speed_reward_weight", "must be >= 0");
  }
  if (!(ac.speed_floor > 0 && ac.speed_floor <= 2)) {
    return KeyError("actor_critic.speed_floor", "must be in (0, 2]");
  }
  if (!(ac.kl_weight >= 0)) return KeyError("actor_critic.kl_weight", "must be >= 0");
  if (ac.start_codes != "data" && ac.start_codes != "config") {
    return KeyError("actor_critic.start_codes", "must be \"data\" or \"config\"");
  }
  return absl::OkStatus();
}

std::string TrainingConfig::ToJson() const {
  Json v = ScheduleJson(vqvae.schedule);
  v.update(OptimizerJson(vqvae.optimizer));
  v["batch_size"] = vqvae.batch_size;
  v["window"] = vqvae.window;
  v["move"] = vqvae.move;
  v["vel"] = vqvae.vel;
  v["acc"] = vqvae.acc;
  // Named locals: iterating items() of a temporary would dangle (the proxy does not extend its
  // life).
  const Json root_schedule = ScheduleJson(vqvae.root_schedule);
  const Json root_optimizer = OptimizerJson(vqvae.root_optimizer);
  for (const auto& item : root_schedule.items()) v["root_" + item.key()] = item.value();
  for (const auto& item : root_optimizer.items()) v["root_" + item.key()] = item.value();
  v["root_batch_size"] = vqvae.root_batch_size;
  v["root_move"] = vqvae.root_move;
  v["root_acc"] = vqvae.root_acc;

  Json g = ScheduleJson(gpt.schedule);
  g.update(OptimizerJson(gpt.optimizer));
  g["batch_size"] = gpt.batch_size;
  g["move"] = gpt.move;

  const ActorCriticStageConfig& ac = actor_critic;
  Json a = ScheduleJson(ac.schedule);
  a.update(OptimizerJson(ac.optimizer));
  a["batch_size"] = ac.batch_size;
  a["windows_per_epoch"] = ac.windows_per_epoch;
  a["gamma"] = ac.gamma;
  a["critic_iter"] = ac.critic_iter;
  a["actor_iter"] = ac.actor_iter;
  a["pretrain_critic_epochs"] = ac.pretrain_critic_epochs;
  a["critic_lr_scale"] = ac.critic_lr_scale;
  a["rollout_temperature"] = ac.rollout_temperature;
  a["reward_rate"] = ac.reward_rate;
  a["speed_reward_weight"] = ac.speed_reward_weight;
  a["speed_floor"] = ac.speed_floor;
  a["kl_weight"] = ac.kl_weight;
  a["epoch_snapshots"] = ac.epoch_snapshots;
  a["start_codes"] = ac.start_codes;
  Json root = {{"seed", seed}, {"vqvae", v}, {"gpt", g}, {"actor_critic", a}};
  return root.dump(2);
}

absl::StatusOr<TrainingConfig> TrainingConfig::Parse(const std::string& config_json_text) {
  ASSIGN_OR_RETURN(const Json root, ParseJson(config_json_text, "config"));
  if (!root.is_object()) return absl::InvalidArgumentError("config: not a JSON object");
  TrainingConfig c;
  auto it = root.find("training");
  if (it == root.end() || it->is_null()) {
    RETURN_IF_ERROR(c.Validate());
    return c;
  }
  ASSIGN_OR_RETURN(JsonObjectReader top, JsonObjectReader::Of(*it, "config", "training"));
  int64_t seed = static_cast<int64_t>(c.seed);
  RETURN_IF_ERROR(top.ReadOptional("seed", &seed));
  if (seed < 0) return KeyError("seed", "must be >= 0");
  c.seed = static_cast<uint64_t>(seed);

  ASSIGN_OR_RETURN(std::optional<JsonObjectReader> vq, top.OptionalObject("vqvae"));
  if (vq) {
    JsonObjectReader& r = *vq;
    RETURN_IF_ERROR(ReadSchedule(r, "", &c.vqvae.schedule));
    RETURN_IF_ERROR(ReadOptimizer(r, "", &c.vqvae.optimizer));
    RETURN_IF_ERROR(r.ReadOptional("batch_size", &c.vqvae.batch_size));
    RETURN_IF_ERROR(r.ReadOptional("window", &c.vqvae.window));
    RETURN_IF_ERROR(r.ReadOptional("move", &c.vqvae.move));
    RETURN_IF_ERROR(r.ReadOptional("vel", &c.vqvae.vel));
    RETURN_IF_ERROR(r.ReadOptional("acc", &c.vqvae.acc));
    RETURN_IF_ERROR(ReadSchedule(r, "root_", &c.vqvae.root_schedule));
    RETURN_IF_ERROR(ReadOptimizer(r, "root_", &c.vqvae.root_optimizer));
    RETURN_IF_ERROR(r.ReadOptional("root_batch_size", &c.vqvae.root_batch_size));
    RETURN_IF_ERROR(r.ReadOptional("root_move", &c.vqvae.root_move));
    RETURN_IF_ERROR(r.ReadOptional("root_acc", &c.vqvae.root_acc));
    RETURN_IF_ERROR(r.Finish());
  }
  ASSIGN_OR_RETURN(std::optional<JsonObjectReader> gp, top.OptionalObject("gpt"));
  if (gp) {
    JsonObjectReader& r = *gp;
    RETURN_IF_ERROR(ReadSchedule(r, "", &c.gpt.schedule));
    RETURN_IF_ERROR(ReadOptimizer(r, "", &c.gpt.optimizer));
    RETURN_IF_ERROR(r.ReadOptional("batch_size", &c.gpt.batch_size));
    RETURN_IF_ERROR(r.ReadOptional("move", &c.gpt.move));
    RETURN_IF_ERROR(r.Finish());
  }
  ASSIGN_OR_RETURN(std::optional<JsonObjectReader> acj, top.OptionalObject("actor_critic"));
  if (acj) {
    JsonObjectReader& r = *acj;
    ActorCriticStageConfig& ac = c.actor_critic;
    RETURN_IF_ERROR(ReadSchedule(r, "", &ac.schedule));
    RETURN_IF_ERROR(ReadOptimizer(r, "", &ac.optimizer));
    RETURN_IF_ERROR(r.ReadOptional("batch_size", &ac.batch_size));
    RETURN_IF_ERROR(r.ReadOptional("windows_per_epoch", &ac.windows_per_epoch));
    RETURN_IF_ERROR(r.ReadOptional("gamma", &ac.gamma));
    RETURN_IF_ERROR(r.ReadOptional("critic_iter", &ac.critic_iter));
    RETURN_IF_ERROR(r.ReadOptional("actor_iter", &ac.actor_iter));
    RETURN_IF_ERROR(r.ReadOptional("pretrain_critic_epochs", &ac.pretrain_critic_epochs));
    RETURN_IF_ERROR(r.ReadOptional("critic_lr_scale", &ac.critic_lr_scale));
    RETURN_IF_ERROR(r.ReadOptional("rollout_temperature", &ac.rollout_temperature));
    RETURN_IF_ERROR(r.ReadOptional("reward_rate", &ac.reward_rate));
    RETURN_IF_ERROR(r.ReadOptional("speed_reward_weight", &ac.speed_reward_weight));
    RETURN_IF_ERROR(r.ReadOptional("speed_floor", &ac.speed_floor));
    RETURN_IF_ERROR(r.ReadOptional("kl_weight", &ac.kl_weight));
    RETURN_IF_ERROR(r.ReadOptional("epoch_snapshots", &ac.epoch_snapshots));
    RETURN_IF_ERROR(r.ReadOptional("start_codes", &ac.start_codes));
    RETURN_IF_ERROR(r.Finish());
  }
  RETURN_IF_ERROR(top.Finish());
  RETURN_IF_ERROR(c.Validate());
  return c;
}

absl::StatusOr<TrainingConfig> TrainingConfig::ReadFile(const std::string& path) {
  ASSIGN_OR_RETURN(const std::string text, bailando::ReadFile(path));
  auto config = Parse(text);
  if (!config.ok())
    return absl::Status(config.status().code(),
                        absl::StrCat(path, ": ", config.status().message()));
  return config;
}

int64_t ResolveIterations(const ScheduleConfig& schedule, int64_t steps_per_epoch) {
  if (schedule.iterations > 0) return schedule.iterations;
  return static_cast<int64_t>(std::ceil(schedule.epochs * static_cast<double>(steps_per_epoch)));
}

std::vector<int64_t> ResolveMilestones(const OptimizerConfig& optimizer, int64_t steps_per_epoch) {
  std::vector<int64_t> out = optimizer.lr_milestones;
  if (out.empty()) {
    for (double e : optimizer.lr_milestone_epochs) {
      out.push_back(static_cast<int64_t>(std::llround(e * static_cast<double>(steps_per_epoch))));
    }
  }
  std::sort(out.begin(), out.end());
  return out;
}

double LearningRateAt(const OptimizerConfig& optimizer, const std::vector<int64_t>& milestones,
                      int64_t step) {
  double lr = optimizer.lr;
  for (int64_t m : milestones) {
    if (step >= m) lr *= optimizer.lr_gamma;
  }
  return lr;
}

}  // namespace bailando::train
