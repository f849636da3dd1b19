// TD3 with the small (64-64) preset learns the simulator's C1 stage (target reaching with the
// paper's guidance model and action ranges) well enough to fly to the target and stay near it:
// untrained, the policy flies off (out of range) in the test trials; after 150k environment
// steps (~35 s here) it must crash in none, end within 1.5 m on average and gain 300 return.
// (Reaching the paper's precision takes far longer: see docs/LEARNING.md.)
#include <gtest/gtest.h>

#include <cstdio>

#include "skyforge/common/config.h"
#include "skyforge/learner/trainer.h"

namespace skyforge::learner {
namespace {

TEST(LearnC1, Td3SmallPresetFliesToTheTarget) {
  const auto cfg = resolve_experiment(
      "agent { actor_hidden: [64, 64] critic_hidden: [64, 64] } curriculum { enabled: false } "
      "trainer { total_steps: 150000 }",
      "test");
  Trainer t(cfg);
  const EvalSummary before = t.evaluate(0, 20, 7);
  while (!t.done()) t.iterate();
  const EvalSummary after = t.evaluate(0, 20, 7);
  std::printf("C1 TD3 64-64, 150k steps: before: return %.1f, error %.3f m, crashes %d, success %.0f%%\n"
              "                          after:  return %.1f, error %.3f m, crashes %d, success %.0f%%\n",
              before.mean_return, before.mean_error, before.crashes, 100 * before.success_rate, after.mean_return,
              after.mean_error, after.crashes, 100 * after.success_rate);
  EXPECT_EQ(before.success_rate, 0.0);
  EXPECT_GT(before.mean_error, 3.0);
  EXPECT_EQ(after.crashes, 0);
  EXPECT_LT(after.mean_error, 1.5);
  EXPECT_GT(after.mean_return, before.mean_return + 300);
}

}  // namespace
}  // namespace skyforge::learner
