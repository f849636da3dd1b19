// The evaluator: metric computations against hand-computed cases, the condition sets it builds,
// determinism for a seed (same trials, same numbers, for every controller), and the PID
// baseline's known behaviour under the protocol.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "skyforge/common/config.h"
#include "skyforge/learner/evaluation.h"

namespace skyforge::learner {
namespace {

TrialResult trial(sim::EpisodeEnd end, double ret, double err, std::vector<double> wp_times, std::size_t wps) {
  TrialResult t;
  t.end = end;
  t.episode_return = ret;
  t.final_error = err;
  t.waypoint_times = std::move(wp_times);
  t.waypoints_reached = t.waypoint_times.size();
  t.waypoints = wps;
  t.effort = 2.0;
  t.time = 3.0;
  return t;
}

TEST(EvalMetrics, MatchHandComputedValues) {
  const std::vector<TrialResult> trials = {
      trial(sim::EpisodeEnd::kSuccess, 100, 0.05, {1.0, 3.0}, 2),
      trial(sim::EpisodeEnd::kCrash, -50, 2.0, {2.0}, 2),
      trial(sim::EpisodeEnd::kTimeLimit, 10, 0.5, {}, 2),
      trial(sim::EpisodeEnd::kSuccess, 80, 0.05, {4.0, 5.0}, 2),
  };
  const EvalSummary s = summarize(trials);
  EXPECT_EQ(s.trials, 4);
  EXPECT_DOUBLE_EQ(s.mean_return, 35.0);
  // population std of {100, -50, 10, 80}: deviations 65, -85, -25, 45 -> (4225+7225+625+2025)/4
  EXPECT_NEAR(s.std_return, std::sqrt(14100.0 / 4), 1e-12);
  EXPECT_NEAR(s.mean_error, 0.65, 1e-12);
  // deviations -0.6, 1.35, -0.15, -0.6 -> (0.36 + 1.8225 + 0.0225 + 0.36) / 4
  EXPECT_NEAR(s.precision, std::sqrt(2.565 / 4), 1e-12);
  EXPECT_DOUBLE_EQ(s.success_rate, 0.5);
  EXPECT_EQ(s.crashes, 1);
  EXPECT_EQ(s.time_limits, 1);
  // Waypoint legs: 1, 2 | 2 | - | 4, 1 -> mean 2; first waypoints 1, 2, 4 -> 7/3.
  EXPECT_DOUBLE_EQ(s.mean_waypoint_time, 2.0);
  EXPECT_NEAR(s.mean_first_waypoint_time, 7.0 / 3, 1e-12);
  EXPECT_DOUBLE_EQ(s.waypoint_completion, 5.0 / 8);
  EXPECT_DOUBLE_EQ(s.mean_effort, 2.0);
  EXPECT_EQ(summarize({}).trials, 0);
}

TEST(EvalConditions, TakeEachConditionFromTheCurriculum) {
  const auto cfg = default_experiment();
  EvalSpec spec;
  spec.waypoints = 6;
  spec.conditions = {true, true, true};
  int stage = -1;
  const auto e = evaluation_config(cfg, spec, stage);
  ASSERT_EQ(stage, cfg.curriculum().stage_size());
  const auto& st = e.curriculum().stage(stage);
  EXPECT_EQ(st.min_waypoints(), 6u);
  EXPECT_EQ(st.max_waypoints(), 6u);
  EXPECT_FALSE(st.random_start());
  EXPECT_GT(st.noise_position(), 0.0);
  EXPECT_GT(st.payload().hi(), 0.0);
  EXPECT_GT(st.wind().gust_std(), 0.0);
  EXPECT_EQ(st.name(), "EVAL_multi6_noise_mass_wind");

  spec = {};
  const auto s1 = evaluation_config(cfg, spec, stage).curriculum().stage(stage);
  EXPECT_EQ(s1.noise_position(), 0.0);
  EXPECT_FALSE(s1.has_payload());
  EXPECT_FALSE(s1.has_wind());

  // A curriculum without noise cannot evaluate "noise on": a clear error, not a silent no-op.
  auto calm = resolve_experiment("curriculum { stage { name: \"only\" } }", "test");
  spec.conditions.noise = true;
  EXPECT_THROW(evaluation_config(calm, spec, stage), std::invalid_argument);
}

TEST(Evaluation, DeterministicForASeedAndPairedAcrossControllers) {
  const auto cfg = default_experiment();
  EvalSpec spec;
  spec.trials = 12;
  spec.waypoints = 3;
  spec.conditions.noise = true;
  spec.conditions.variable_mass = true;
  PidBaseline a(cfg, cfg.pid(), 12), b(cfg, cfg.pid(), 12);
  const EvalReport r1 = run_evaluation(cfg, a, spec);
  const EvalReport r2 = run_evaluation(cfg, b, spec);
  ASSERT_EQ(r1.trials.size(), 12u);
  for (std::size_t i = 0; i < r1.trials.size(); ++i) {
    EXPECT_EQ(r1.trials[i].episode_return, r2.trials[i].episode_return);
    EXPECT_EQ(r1.trials[i].final_position, r2.trials[i].final_position);
    EXPECT_EQ(r1.trials[i].waypoints, 3u);
    EXPECT_GE(r1.trials[i].mass_start, r1.trials[i].mass_end);
  }
  ASSERT_EQ(r1.trajectories.size(), 3u);
  EXPECT_FALSE(r1.trajectories[0].empty());
  // Another seed flies other trials.
  spec.seed = 901;
  const EvalReport r3 = run_evaluation(cfg, a, spec);
  EXPECT_NE(r1.trials[0].target, r3.trials[0].target);
}

TEST(Evaluation, PidReachesTheTargetAtNominalMassAndWritesTheReport) {
  const auto cfg = default_experiment();
  EvalSpec spec;
  spec.trials = 20;
  PidBaseline pid(cfg, cfg.pid(), 20);
  const EvalReport r = run_evaluation(cfg, pid, spec);
  EXPECT_EQ(r.summary.success_rate, 1.0);  // docs/SIMULATOR.md: PID 100 % at the nominal mass
  EXPECT_LT(r.summary.mean_error, 0.1);
  const auto dir = std::filesystem::temp_directory_path() / ("skyforge_eval_test_" + std::to_string(::getpid()));
  write_report(r, dir.string());
  for (const char* f : {"summary.json", "summary.md", "trials.csv", "trajectory_0.csv"})
    EXPECT_TRUE(std::filesystem::exists(dir / f)) << f;
  std::ifstream t(dir / "trials.csv");
  std::string line;
  int rows = -1;
  while (std::getline(t, line)) ++rows;
  EXPECT_EQ(rows, 20);
  std::filesystem::remove_all(dir);
}

TEST(Evaluation, RewardSurfacePeaksAtTheTarget) {
  const auto cfg = default_experiment();
  const auto rows = reward_surface(cfg, 0, 1.0, 0.5);
  ASSERT_EQ(rows.size(), 25u);
  double best = -1e9, bx = 9, by = 9;
  for (const auto& r : rows)
    if (r[2] > best) {
      best = r[2];
      bx = r[0];
      by = r[1];
    }
  EXPECT_EQ(bx, 0.0);
  EXPECT_EQ(by, 0.0);
  EXPECT_THROW(reward_surface(cfg, 9, 1.0, 0.5), std::invalid_argument);
}

}  // namespace
}  // namespace skyforge::learner
