// The training config: defaults are the original's, parsing is strict, schedules resolve.
#include "core/train/train_config.h"

#include <gtest/gtest.h>

namespace bailando::train {
namespace {

TEST(TrainingConfig, DefaultsAreTheOriginalYamlValues) {
  auto c = TrainingConfig::Parse(R"({"name": "x"})");
  ASSERT_TRUE(c.ok()) << c.status();
  EXPECT_EQ(c->seed, 42u);
  EXPECT_DOUBLE_EQ(c->vqvae.optimizer.lr, 3e-5);
  EXPECT_DOUBLE_EQ(c->vqvae.vel, 1.0);
  EXPECT_EQ(c->vqvae.window, 240);
  EXPECT_DOUBLE_EQ(c->gpt.optimizer.lr, 3e-4);
  EXPECT_EQ(c->gpt.optimizer.betas[0], 0.5);
  EXPECT_DOUBLE_EQ(c->actor_critic.optimizer.lr, 1e-5);
  EXPECT_EQ(c->actor_critic.batch_size, 128);
  EXPECT_EQ(c->actor_critic.critic_iter, 5);
  EXPECT_DOUBLE_EQ(c->actor_critic.gamma, 1.0);
  EXPECT_DOUBLE_EQ(c->actor_critic.reward_rate, 0.0);
}

TEST(TrainingConfig, ParsesEveryStageAndRejectsUnknownKeys) {
  auto c = TrainingConfig::Parse(R"({"training": {"seed": 7,
      "vqvae": {"iterations": 100, "lr": 1e-3, "root_iterations": 20, "lr_milestones": [80]},
      "gpt": {"epochs": 2, "batch_size": 4},
      "actor_critic": {"iterations": 9, "gamma": 0.5, "reward_rate": 1.5, "start_codes": "config",
                       "critic_lr_scale": 10}}})");
  ASSERT_TRUE(c.ok()) << c.status();
  EXPECT_EQ(c->seed, 7u);
  EXPECT_EQ(c->vqvae.schedule.iterations, 100);
  EXPECT_EQ(c->vqvae.root_schedule.iterations, 20);
  EXPECT_EQ(ResolveMilestones(c->vqvae.optimizer, 10), (std::vector<int64_t>{80}));
  EXPECT_EQ(ResolveIterations(c->gpt.schedule, 13), 26);
  EXPECT_EQ(c->actor_critic.start_codes, "config");
  EXPECT_DOUBLE_EQ(c->actor_critic.critic_lr_scale, 10.0);

  auto typo = TrainingConfig::Parse(R"({"training": {"gpt": {"bacth_size": 4}}})");
  ASSERT_FALSE(typo.ok());
  EXPECT_NE(typo.status().message().find("training.gpt.bacth_size"), std::string::npos)
      << typo.status();
  EXPECT_FALSE(TrainingConfig::Parse(R"({"training": {"vqvae": {"lr": -1}}})").ok());
  EXPECT_FALSE(TrainingConfig::Parse(R"({"training": {"vqvae": {"window": 100}}})").ok());
  EXPECT_FALSE(TrainingConfig::Parse(R"({"training": {"actor_critic": {"gamma": 2}}})").ok());
  EXPECT_FALSE(
      TrainingConfig::Parse(R"({"training": {"actor_critic": {"critic_lr_scale": 0}}})").ok());
  EXPECT_FALSE(
      TrainingConfig::Parse(R"({"training": {"gpt": {"iterations": 0, "epochs": 0}}})").ok());
  EXPECT_FALSE(TrainingConfig::Parse(R"({"training": [1]})").ok());
}

TEST(TrainingConfig, LearningRateSchedule) {
  OptimizerConfig o;
  o.lr = 1.0;
  o.lr_gamma = 0.1;
  o.lr_milestone_epochs = {200, 100};
  std::vector<int64_t> m = ResolveMilestones(o, 10);  // epochs 100, 200 at 10 steps an epoch
  EXPECT_EQ(m, (std::vector<int64_t>{1000, 2000}));
  EXPECT_DOUBLE_EQ(LearningRateAt(o, m, 999), 1.0);
  EXPECT_DOUBLE_EQ(LearningRateAt(o, m, 1000), 0.1);
  EXPECT_NEAR(LearningRateAt(o, m, 2500), 0.01, 1e-15);
}

TEST(TrainingConfig, CanonicalJsonIsStable) {
  auto a = TrainingConfig::Parse(R"({"training": {"gpt": {"iterations": 5}}})");
  auto b = TrainingConfig::Parse(R"({"training": {"gpt": {"iterations": 5.0}}})");
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(a->ToJson(), b->ToJson());
  EXPECT_NE(a->ToJson(), TrainingConfig::Parse("{}")->ToJson());
}

}  // namespace
}  // namespace bailando::train
