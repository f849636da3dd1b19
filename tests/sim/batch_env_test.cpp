// Batched stepping equals stepping each environment alone, bit for bit, across auto-resets.
#include <gtest/gtest.h>

#include <cstring>

#include "skyforge/sim/batch_env.h"
#include "test_util.h"

namespace skyforge::sim {
namespace {

using testing::experiment;

class BatchEqualsSingle : public ::testing::TestWithParam<const char*> {};

TEST_P(BatchEqualsSingle, AcrossEpisodes) {
  // Short episodes (0.25 s per waypoint) so that many auto-resets happen.
  const auto cfg = experiment({testing::model_snippet(GetParam()), "env { task { time_limit_per_waypoint: 0.25 } }",
                               "curriculum { start_stage: 3 }"});
  constexpr std::size_t kN = 5;
  const std::uint64_t seed = 1234;
  BatchEnv batch(cfg, kN, seed);
  std::vector<std::unique_ptr<Environment>> single;
  for (std::size_t i = 0; i < kN; ++i) single.push_back(std::make_unique<Environment>(cfg, derive_seed(seed, i)));
  const int d = batch.obs_dim();
  for (std::size_t i = 0; i < kN; ++i)
    ASSERT_EQ(0, std::memcmp(batch.observations().data() + i * d, single[i]->observation().data(), d * sizeof(float)));

  Rng policy(77);
  BatchStep out;
  std::size_t episodes = 0;
  std::vector<float> actions(kN * 3);
  for (int t = 0; t < 350; ++t) {
    for (auto& a : actions) a = static_cast<float>(policy.uniform(-0.1, 0.1));
    for (std::size_t i = 0; i < kN; ++i) actions[i * 3 + 2] -= 0.75f;
    batch.step(actions, out);
    episodes += out.finished.size();
    for (std::size_t i = 0; i < kN; ++i) {
      const StepResult r = single[i]->step(std::span<const float>(actions).subspan(i * 3, 3));
      ASSERT_EQ(out.reward[i], static_cast<float>(r.reward)) << "env " << i << " t " << t;
      ASSERT_EQ(out.terminated[i], r.terminated);
      ASSERT_EQ(out.truncated[i], r.truncated);
      ASSERT_EQ(0, std::memcmp(out.next_obs.data() + i * d, single[i]->observation().data(), d * sizeof(float)));
      if (r.done()) single[i]->reset(3);
      ASSERT_EQ(0, std::memcmp(batch.observations().data() + i * d, single[i]->observation().data(), d * sizeof(float)));
      ASSERT_EQ(batch.state(i).vehicle.position, single[i]->state().vehicle.position);
    }
  }
  EXPECT_GE(episodes, kN * 3);  // at least three episodes each: resets were exercised
}

INSTANTIATE_TEST_SUITE_P(Models, BatchEqualsSingle, ::testing::Values("guidance", "rotor"));

TEST(BatchEnv, EnvironmentsAreIndependentStreams) {
  BatchEnv batch(experiment({"curriculum { start_stage: 1 }"}), 4, 1);
  // Random starts differ between environments of one batch.
  EXPECT_NE(batch.state(0).cond.start, batch.state(1).cond.start);
  EXPECT_NE(batch.state(2).cond.waypoints[0], batch.state(3).cond.waypoints[0]);
}

TEST(BatchEnv, FinishedEpisodesAreSummarised) {
  BatchEnv batch(experiment({"env { task { time_limit_per_waypoint: 0.05 } }"}), 3, 2);
  BatchStep out;
  std::vector<float> hover(9);
  for (std::size_t i = 0; i < 3; ++i) hover[i * 3 + 2] = -0.8038f;
  for (int t = 0; t < 5; ++t) batch.step(hover, out);
  ASSERT_EQ(out.finished.size(), 3u);
  for (const auto& e : out.finished) {
    EXPECT_EQ(e.end, EpisodeEnd::kTimeLimit);
    EXPECT_EQ(e.steps, 5);
    EXPECT_TRUE(out.truncated[e.env]);
    EXPECT_EQ(e.waypoints, 1u);
    EXPECT_GT(e.final_distance, 0.4);
  }
  EXPECT_EQ(batch.state(0).steps, 0);  // already reset
}

TEST(BatchEnv, RejectsWrongActionCount) {
  BatchEnv batch(experiment(), 2, 3);
  BatchStep out;
  std::vector<float> a(5);
  EXPECT_THROW(batch.step(a, out), std::invalid_argument);
  EXPECT_THROW(batch.set_stage(7), std::out_of_range);
}

}  // namespace
}  // namespace skyforge::sim
