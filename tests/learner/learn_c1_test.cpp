// The Skyforge arm's recipe (common/config/arms/skyforge.pbtxt; what deploy/configs/td3_small
// trains) learns target reaching with settled precision: from the fixed start at rest to a
// random waypoint, held within 5 cm below 0.1 m/s for 0.5 s, inside the 35 deg tilt envelope.
// Untrained, the policy reaches nothing; after 60k environment steps (~30-40 s here) it must
// succeed in at least 90 % of 50 test trials that no training episode flew, with a settled
// error of at most 3 cm. The recipe's own runs reach 100 % at about 1 cm in 50-75k steps
// (docs/LEARNING.md); a recipe without the fine-scale error, the n-step target or the
// velocity cost does not come near this within the budget.
#include <gtest/gtest.h>

#include <cstdio>

#include "skyforge/common/config.h"
#include "skyforge/learner/trainer.h"

namespace skyforge::learner {
namespace {

TEST(LearnC1, SkyforgeRecipeHoldsTheTargetWithinCentimetres) {
  const auto cfg = resolve_experiment("curriculum { enabled: false } trainer { total_steps: 60000 num_envs: 8 }", "test");
  ASSERT_EQ(cfg.arm(), config::Experiment::SKYFORGE);
  Trainer t(cfg);
  constexpr std::uint64_t kTrialSeed = 7777;  // no in-run evaluation flies these trials
  const EvalSummary before = t.evaluate(0, 50, kTrialSeed);
  while (!t.done()) t.iterate();
  const EvalSummary after = t.evaluate(0, 50, kTrialSeed);
  std::printf("C1 Skyforge recipe, 60k steps: before: success %.0f%%, settled error %.3f m\n"
              "                               after:  success %.0f%%, settled error %.4f m, crossing %.4f m, "
              "peak tilt %.2f deg, peak speed %.2f m/s, crashes %d\n",
              100 * before.success_rate, before.mean_error, 100 * after.success_rate, after.mean_error,
              after.crossing_error, after.peak_tilt_deg, after.peak_speed_mps, after.crashes);
  EXPECT_EQ(before.success_rate, 0.0);
  EXPECT_GE(after.success_rate, 0.9);
  EXPECT_LE(after.mean_error, 0.03);
  EXPECT_EQ(after.crashes, 0);
  EXPECT_LE(after.peak_tilt_deg, 35.0 + 1e-6);
}

}  // namespace
}  // namespace skyforge::learner
