// The shared training cadence (learner/cadence.h) on given steps and times: step tasks on the
// grid of multiples (a resumed run keeps it, a jump fires once), 0 = never, wall-time snapshots
// on multiples of their period, the progress line's rates, percentage and ETA, the limits.
#include <gtest/gtest.h>

#include "skyforge/learner/cadence.h"

namespace skyforge::learner {
namespace {

config::Trainer trainer_config() {
  config::Trainer tc;
  tc.set_total_steps(10000);
  tc.set_metrics_interval_steps(1000);
  tc.set_eval_interval_steps(2500);
  tc.set_checkpoint_interval_steps(0);
  tc.set_snapshot_interval_s(10);
  tc.set_progress_interval_s(2);
  return tc;
}

TEST(Cadence, StepTasksOnTheGridAndAJumpFiresOnce) {
  Cadence c(trainer_config(), 0, 0, 0.0);
  EXPECT_FALSE(c.poll(999, 0.1).metrics);
  auto d = c.poll(1000, 0.2);
  EXPECT_TRUE(d.metrics);
  EXPECT_FALSE(d.eval);
  EXPECT_FALSE(d.checkpoint);
  EXPECT_FALSE(c.poll(1500, 0.3).metrics);
  d = c.poll(3700, 0.4);  // past 2000 and 3000: one metrics row; past 2500: one evaluation
  EXPECT_TRUE(d.metrics);
  EXPECT_TRUE(d.eval);
  EXPECT_FALSE(c.poll(3999, 0.5).metrics);
  EXPECT_TRUE(c.poll(4000, 0.6).metrics);
  EXPECT_TRUE(c.poll(5000, 0.7).eval);
  for (std::uint64_t s = 0; s <= 10000; s += 100) EXPECT_FALSE(c.poll(s, 1.0).checkpoint);  // interval 0: never
}

TEST(Cadence, AResumedRunKeepsTheGrid) {
  Cadence c(trainer_config(), 2600, 0, 50.0);
  EXPECT_FALSE(c.poll(2900, 50.1).metrics);
  EXPECT_TRUE(c.poll(3000, 50.2).metrics);
  EXPECT_FALSE(c.poll(4999, 50.3).eval);
  EXPECT_TRUE(c.poll(5000, 50.4).eval);
}

TEST(Cadence, SnapshotsOnMultiplesOfWallTime) {
  Cadence c(trainer_config(), 0, 0, 3.0);
  EXPECT_FALSE(c.poll(10, 9.9).snapshot);
  EXPECT_TRUE(c.poll(20, 10.2).snapshot);
  EXPECT_FALSE(c.poll(30, 19.9).snapshot);
  EXPECT_TRUE(c.poll(40, 35.0).snapshot);  // late: once, then the next multiple (40)
  EXPECT_FALSE(c.poll(50, 39.0).snapshot);
  EXPECT_TRUE(c.poll(60, 40.0).snapshot);
  EXPECT_EQ(Cadence::snapshot_tag(12.3456), "w12346");
}

TEST(Cadence, ProgressRatesPercentAndEta) {
  Cadence c(trainer_config(), 0, 0, 0.0);
  EXPECT_FALSE(c.poll(100, 1.9).progress);
  ASSERT_TRUE(c.poll(2000, 2.0).progress);
  const auto p = c.progress(2000, 500, 2.0);
  EXPECT_DOUBLE_EQ(p.steps_per_s, 1000.0);
  EXPECT_DOUBLE_EQ(p.updates_per_s, 250.0);
  EXPECT_DOUBLE_EQ(p.percent, 20.0);
  EXPECT_DOUBLE_EQ(p.eta_s, 8.0);  // 8000 steps left at 1000/s
  EXPECT_FALSE(c.poll(2500, 3.9).progress);
  ASSERT_TRUE(c.poll(3000, 4.0).progress);
  const auto q = c.progress(3000, 600, 4.0);
  EXPECT_DOUBLE_EQ(q.steps_per_s, 500.0);  // since the previous line
  EXPECT_DOUBLE_EQ(q.updates_per_s, 50.0);
  EXPECT_DOUBLE_EQ(q.eta_s, 7000.0 / 750.0);  // at the run's mean rate
}

TEST(Cadence, LimitsEndTheRun) {
  auto tc = trainer_config();
  tc.set_max_wall_time_s(60);
  Cadence c(tc, 0, 0, 0.0);
  EXPECT_FALSE(c.steps_done(9999));
  EXPECT_TRUE(c.steps_done(10000));
  EXPECT_FALSE(c.out_of_time(59.9));
  EXPECT_TRUE(c.out_of_time(60.0));
  ASSERT_TRUE(c.poll(100, 2.0).progress);
  EXPECT_DOUBLE_EQ(c.progress(100, 0, 2.0).eta_s, 58.0);  // the time limit comes before the steps
  tc.set_max_wall_time_s(0);
  EXPECT_FALSE(Cadence(tc, 0, 0, 0.0).out_of_time(1e9));
}

}  // namespace
}  // namespace skyforge::learner
