// The cascaded PID baseline: reaches single waypoints at nominal mass on both vehicle models,
// and degrades (measurably, printed) when the mass changes.
#include <gtest/gtest.h>

#include <cstdio>

#include "skyforge/sim/env.h"
#include "skyforge/sim/pid.h"
#include "test_util.h"

namespace skyforge::sim {
namespace {

using testing::experiment;

struct Outcome {
  int successes = 0;
  int trials = 0;
  double mean_error = 0;
  double mean_time = 0;
};

// The paper's test protocol: fixed stationary start, a different random waypoint per trial.
Outcome fly(const config::Experiment& cfg, int stage, int trials, std::optional<double> payload) {
  Environment env(cfg, 2024);
  PidController pid(cfg.pid(), env.model());
  ResetOptions opt;
  opt.test_mode = true;
  opt.payload = payload;
  Outcome o;
  for (int k = 0; k < trials; ++k) {
    env.reset(stage, opt);
    pid.reset();
    StepResult r;
    while (!r.done()) r = env.step(pid.act(env.observation()));
    o.successes += r.end == EpisodeEnd::kSuccess;
    o.mean_error += r.distance / trials;
    o.mean_time += env.state().time / trials;
    ++o.trials;
  }
  return o;
}

class PidReaches : public ::testing::TestWithParam<const char*> {};

TEST_P(PidReaches, SingleWaypointAtNominalMass) {
  const auto cfg = experiment({testing::model_snippet(GetParam())});
  const Outcome o = fly(cfg, 0, 40, 0.0);
  std::printf("[pid %s] nominal mass: success %d/%d, mean final error %.4f m, mean time %.2f s\n", GetParam(),
              o.successes, o.trials, o.mean_error, o.mean_time);
  EXPECT_GE(o.successes, 39);
  EXPECT_LT(o.mean_error, 0.1);
}

TEST_P(PidReaches, DegradesWithHeavierMass) {
  const auto cfg = experiment({testing::model_snippet(GetParam())});
  const Outcome nominal = fly(cfg, 0, 40, 0.0);
  const Outcome heavy = fly(cfg, 0, 40, 0.05);  // +50 % mass, tuned for the dry mass
  std::printf("[pid %s] +50%% mass: success %d/%d, mean final error %.4f m, mean time %.2f s (nominal %.2f s)\n",
              GetParam(), heavy.successes, heavy.trials, heavy.mean_error, heavy.mean_time, nominal.mean_time);
  // Measured, not asserted to fail: the heavier drone is at least slower to settle.
  EXPECT_GT(heavy.mean_time, nominal.mean_time);
}

INSTANTIATE_TEST_SUITE_P(Models, PidReaches, ::testing::Values("guidance", "rotor"));

TEST(Pid, HoverCommandAtRest) {
  const auto cfg = experiment();
  EnvModel m(cfg);
  PidController pid(cfg.pid(), m);
  std::array<float, 13> obs{};
  obs[kObsZ] = 1.0f;  // at the target, at rest, level
  const auto a = pid.act(obs);
  const AttitudeCommand c = m.scale_action(a);
  EXPECT_NEAR(c.thrust, 0.1 * 9.81, 1e-5);
  EXPECT_NEAR(c.roll, 0.0, 1e-6);
  EXPECT_NEAR(c.pitch, 0.0, 1e-6);
}

TEST(Pid, TiltsTowardsTheTargetWithinLimit) {
  const auto cfg = experiment();
  EnvModel m(cfg);
  PidController pid(cfg.pid(), m);
  std::array<float, 13> obs{};
  obs[kObsDx] = 5.0f;  // target far ahead in +x
  obs[kObsDy] = -5.0f; // and to the right (-y)
  const AttitudeCommand c = m.scale_action(pid.act(obs));
  EXPECT_GT(c.pitch, 0.0);  // positive pitch accelerates +x
  EXPECT_GT(c.roll, 0.0);   // positive roll accelerates -y
  const Vec3 z = body_z_from_euler(c.roll, c.pitch, 0.0);
  EXPECT_LE(std::acos(z.z()), cfg.pid().max_tilt() + 1e-6);
}

}  // namespace
}  // namespace skyforge::sim
