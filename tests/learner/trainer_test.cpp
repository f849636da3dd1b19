// The single-process trainer: same seed, same bits; the schedule does what it says.
#include <gtest/gtest.h>

#include <cstring>
#include <memory>
#include <string>

#include "skyforge/common/config.h"
#include "skyforge/learner/trainer.h"
#include "skyforge/flight/flight_params.h"

namespace skyforge::learner {
namespace {

config::Experiment small(const std::string& extra = "") {
  // The paper arm: its per-episode schedule and 13 observations are what these tests count.
  return resolve_experiment(
      "arm: PAPER agent { actor_hidden: [32, 32] critic_hidden: [32, 32] batch_size: 64 } "
      "trainer { num_envs: 4 } replay { min_size_to_sample: 200 }", "t", {extra});
}

std::vector<float> train(const config::Experiment& cfg, int iterations) {
  Trainer t(cfg);
  for (int i = 0; i < iterations; ++i) t.iterate();
  EXPECT_GT(t.counters().updates, 0u);
  return {t.agent().actor().params().begin(), t.agent().actor().params().end()};
}

TEST(Trainer, SameSeedSameWeightsBitForBit) {
  // C4 (wind, noise, payload) and the paper's per-episode schedule, short episodes.
  const auto cfg = small("curriculum { start_stage: 3 } env { task { time_limit_per_waypoint: 0.3 } }");
  const auto a = train(cfg, 400);
  // Perturb the heap so the second run's buffers land at different addresses: results must not
  // depend on memory alignment (vectorised reductions can).
  std::vector<std::unique_ptr<char[]>> junk;
  for (int i = 1; i < 40; ++i) junk.push_back(std::make_unique<char[]>(static_cast<std::size_t>(i * 12 + 4)));
  const auto b = train(cfg, 400);
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(0, std::memcmp(a.data(), b.data(), a.size() * sizeof(float)));
  auto other = cfg;
  other.set_seed(cfg.seed() + 1);
  EXPECT_NE(train(other, 400), a);
}

TEST(Trainer, SkyforgeArmSameBitsOnOneOrTwoThreads) {
  // The Skyforge arm (last action observed, per-step schedule, settled arrival, earlier stages mixed
  // in, mirror augmentation): the twin critics updated side by side on two threads give the
  // bits of one thread, and a run repeats bit for bit.
  auto cfg_threads = [](int threads) {
    return resolve_experiment(
        "arm: SKYFORGE agent { actor_hidden: [32, 32] critic_hidden: [32, 32] batch_size: 64 mirror_augmentation: true "
        "threads: " + std::to_string(threads) + " } trainer { num_envs: 4 } replay { min_size_to_sample: 200 } "
        "curriculum { start_stage: 3 earlier_stage_fraction: 0.3 } env { task { time_limit_per_waypoint: 0.3 } }",
        "t");
  };
  auto run = [](const config::Experiment& cfg) {
    Trainer t(cfg);
    for (int i = 0; i < 300; ++i) t.iterate();
    EXPECT_GT(t.counters().updates, 0u);
    EXPECT_EQ(t.snapshot().norm_mean_size(), observation_dim(cfg.env()));
    EXPECT_GT(command_history(cfg.env()), 0);
    std::string agent;
    t.save_checkpoint(false).agent().SerializeToString(&agent);
    return agent;
  };
  const std::string one = run(cfg_threads(1)), two = run(cfg_threads(2)), again = run(cfg_threads(2));
  EXPECT_TRUE(one == two) << "two threads changed the result";
  EXPECT_TRUE(two == again) << "not repeatable";
}

TEST(Trainer, PerEpisodeScheduleRunsEpochsTimesMinibatches) {
  // Episodes of exactly 10 steps (time limit 0.1 s), 4 envs: after 10 iterations 4 episodes
  // end at once, each asking for 3 epochs x min(100, size / batch) mini-batches.
  const auto cfg = small("env { task { time_limit_per_waypoint: 0.1 } } replay { min_size_to_sample: 40 } "
                         "agent { batch_size: 8 }");
  Trainer t(cfg);
  for (int i = 0; i < 10; ++i) t.iterate();
  EXPECT_EQ(t.counters().episodes, 4u);
  EXPECT_EQ(t.counters().updates, 4u * 3u * (40u / 8u));
}

TEST(Trainer, PerStepSchedule) {
  const auto cfg = small("schedule { mode: PER_STEP updates_per_step: 0.5 } replay { min_size_to_sample: 64 }");
  Trainer t(cfg);
  for (int i = 0; i < 100; ++i) t.iterate();
  // 4 envs x 0.5 = 2 updates per iteration once 64 transitions are stored (from iteration 16).
  EXPECT_EQ(t.counters().updates, 2u * (100u - 15u));
  EXPECT_EQ(t.counters().env_steps, 400u);
}

TEST(Trainer, SamplesPerInsertLimitCouplesActingAndLearning) {
  // The per-episode schedule would update rarely; the limiter (4 samples per insert) forces the
  // learner to keep pace: sampled / inserted stays near 4 once past the minimum size.
  const auto cfg = small("replay { min_size_to_sample: 200 samples_per_insert: 4 error_buffer: 512 } "
                         "agent { batch_size: 32 }");
  Trainer t(cfg);
  for (int i = 0; i < 300; ++i) t.iterate();
  const double inserted = static_cast<double>(t.counters().env_steps) - 200.0;
  const double sampled = static_cast<double>(t.counters().updates) * 32.0;
  EXPECT_NEAR(sampled / inserted, 4.0, 0.6);
}

TEST(Trainer, EvaluationIsDeterministicAndUsesTheTestProtocol) {
  const auto cfg = small();
  Trainer t(cfg);
  const EvalSummary a = t.evaluate(0, 5, 42), b = t.evaluate(0, 5, 42);
  EXPECT_EQ(a.mean_return, b.mean_return);
  EXPECT_EQ(a.mean_error, b.mean_error);
  EXPECT_EQ(a.trials, 5);
}

TEST(Trainer, SnapshotCarriesPolicyAndNormaliser) {
  Trainer t(small());
  for (int i = 0; i < 50; ++i) t.iterate();
  const auto s = t.snapshot();
  EXPECT_EQ(s.algorithm(), "TD3");
  EXPECT_EQ(s.env_steps(), 200u);
  EXPECT_EQ(s.norm_mean_size(), 13);
  EXPECT_EQ(static_cast<std::size_t>(s.params_size()), t.agent().actor().num_params());
  // The running normaliser has moved away from its prior with data.
  EXPECT_GT(t.normalizer().count(), 1000.0);
}

}  // namespace
}  // namespace skyforge::learner
