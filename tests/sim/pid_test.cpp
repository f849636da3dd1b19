// The cascaded PID baseline: reaches single waypoints at nominal mass on both vehicle models,
// and degrades (measurably, printed) when the mass changes; the payload-tuned PID estimates the
// mass and holds height better with a payload it was not told about.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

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

// The payload-tuned PID with world-frame attitude actions (the paper arm's interface, here on the
// Skyforge arm's task): the thrust feed-forward uses an online mass estimate m = T cos(tilt) /
// (a_z + g). Hovering at the target with 40 g of
// payload it does not know about, the estimate moves from the dry 0.1 kg to the true 0.14 kg
// (filter time constant 0.2 s: within 1 % after 1 s) and the height sags less than with the
// nominal PID, whose feed-forward stays at the dry mass.
struct Hover {
  double m_hat_1s = 0, m_hat_2s = 0, m_hat_start = 0;
  double max_height_error = 0, final_height_error = 0;
};

Hover hover_with_payload(const config::Experiment& cfg, const config::Pid& gains, double payload) {
  Environment env(cfg, 11);
  ResetOptions opt;
  opt.start = Vec3(0, 0, 1.5);
  opt.waypoints = {Vec3(0, 0, 1.5)};
  opt.payload = payload;
  env.reset(0, opt);  // C1: no extrusion, no noise, no wind
  PidController pid(gains, env.model());
  Hover h;
  h.m_hat_start = pid.feedforward_mass();
  for (int k = 1; k <= 200; ++k) {
    const StepResult r = env.step(pid.act(env.observation()));
    EXPECT_FALSE(r.done()) << k;
    const double dz = std::abs(env.state().vehicle.position.z() - 1.5);
    h.max_height_error = std::max(h.max_height_error, dz);
    h.final_height_error = dz;
    if (k == 100) h.m_hat_1s = pid.feedforward_mass();
  }
  h.m_hat_2s = pid.feedforward_mass();
  return h;
}

TEST(PidPayload, MassEstimateConvergesAndHoldsHeightBetter) {
  // dt 0.01 s (the times below count steps of it); dwell_time 5 s: the hold at the target does
  // not end the 2 s episode.
  const auto cfg = testing::skyforge_experiment(
      {testing::legacy_mechanics(), "sim { dt: 0.01 substeps: 10 } env { task { dwell_time: 5 } }"});
  ASSERT_GT(cfg.pid_payload().mass_estimate_time_constant(), 0.0);
  ASSERT_EQ(cfg.pid().mass_estimate_time_constant(), 0.0);
  const Hover tuned = hover_with_payload(cfg, cfg.pid_payload(), 0.04);
  const Hover nominal = hover_with_payload(cfg, cfg.pid(), 0.04);
  std::printf("[pid payload] 40 g: m_hat %.4f -> %.4f (1 s) -> %.4f kg (2 s); height error max %.4f m, at 2 s %.5f m; "
              "nominal PID: max %.4f m, at 2 s %.5f m\n",
              tuned.m_hat_start, tuned.m_hat_1s, tuned.m_hat_2s, tuned.max_height_error, tuned.final_height_error,
              nominal.max_height_error, nominal.final_height_error);
  EXPECT_DOUBLE_EQ(tuned.m_hat_start, 0.1);  // starts at the dry mass
  EXPECT_NEAR(tuned.m_hat_1s, 0.14, 0.0014);
  EXPECT_NEAR(tuned.m_hat_2s, 0.14, 0.0005);
  EXPECT_DOUBLE_EQ(nominal.m_hat_2s, 0.1);  // no estimate: the dry mass throughout
  EXPECT_LT(tuned.max_height_error, nominal.max_height_error);
  EXPECT_LT(tuned.final_height_error, nominal.final_height_error);
  // Without a payload the estimate stays at the dry mass (it is bounded below by it).
  const Hover dry = hover_with_payload(cfg, cfg.pid_payload(), 0.0);
  EXPECT_NEAR(dry.m_hat_2s, 0.1, 1e-6);
  EXPECT_LT(dry.max_height_error, 1e-3);
}

TEST(PidPayload, KeepsWithinTheEnvelope) {
  // Far targets: the PID's tilt stays within min(pid.max_tilt, env.max_tilt_command), its speed
  // command within env.cruise_speed, and its thrust within env.max_thrust_command.
  // Through the arm's own flight command (acceleration actions against the disturbance estimate,
  // the rate limit, the governor), from a hover with the target far away.
  const auto cfg = testing::skyforge_experiment({testing::kNominalPlant});
  EnvModel m(cfg);
  for (const config::Pid* gains : {&cfg.pid(), &cfg.pid_payload()}) {
    PidController pid(*gains, m);
    EnvState s;
    Rng rng(1);
    ResetOptions opt;
    opt.start = Vec3(0, 0, 1);
    opt.waypoints = {Vec3(8, 0, 6)};
    m.reset(0, opt, s, rng);
    std::vector<float> obs(static_cast<std::size_t>(m.obs_dim()));
    m.observe(s, rng, obs);
    double tilt = 0, thrust = 0;
    for (int k = 0; k < 25; ++k) {
      const AttitudeCommand c = m.command(pid.act(obs), s);
      tilt = std::max(tilt, std::acos(body_z_from_euler(c.roll, c.pitch, 0.0).z()));
      thrust = std::max(thrust, c.thrust);
      m.step(pid.act(obs), s, rng);
      m.observe(s, rng, obs);
    }
    EXPECT_LE(tilt, std::min(gains->max_tilt(), cfg.env().max_tilt_command()) + 1e-6);
    EXPECT_GT(tilt, 0.2);  // it does lean towards the target
    EXPECT_LE(thrust, cfg.env().max_thrust_command() + 1e-6);
  }
}

}  // namespace
}  // namespace skyforge::sim

namespace skyforge::sim {
namespace {

// Under the Skyforge arm's speed governor the PID's speed setpoint keeps 5 % of headroom below
// the cruise speed (a setpoint at the bound itself is never reached: the governor slows the
// approach to it). On C1 on the nominal plant both PIDs reach every target without passing the
// bound; the one tuned for the plant family settles within 1 cm (measured 2.8 mm), the textbook
// gains of `pid` within 4 cm (measured 30.6 mm: too soft for the flight stack's lag).
TEST(PidUnderGovernor, SetpointHeadroomKeepsItPrecise) {
  const auto arm = testing::skyforge_experiment({testing::kNominalPlant});
  ASSERT_GT(EnvModel(arm).flight().max_speed, 0.0);
  EXPECT_DOUBLE_EQ(speed_setpoint_limit(arm.pid(), EnvModel(arm)), kGovernorHeadroom * arm.env().cruise_speed());
  auto no_governor = arm;
  no_governor.mutable_env()->set_speed_governor_rate(0);
  EXPECT_DOUBLE_EQ(speed_setpoint_limit(arm.pid(), EnvModel(no_governor)), arm.env().cruise_speed());
  EXPECT_DOUBLE_EQ(speed_setpoint_limit(arm.pid(), EnvModel(experiment())), arm.pid().max_speed());  // paper arm

  for (const config::Pid& gains : {arm.pid(), arm.pid_payload()}) {
    const bool tuned = gains.label() == arm.pid_payload().label();
    Environment env(arm, 77);
    PidController pid(gains, env.model());
    ResetOptions opt;
    opt.test_mode = true;
    double settled = 0, peak = 0;
    int successes = 0;
    constexpr int kTrials = 30;
    for (int k = 0; k < kTrials; ++k) {
      env.reset(0, opt);
      pid.reset();
      StepResult r;
      while (!r.done()) {
        r = env.step(pid.act(env.observation()));
        peak = std::max(peak, env.state().vehicle.velocity.norm());
      }
      successes += r.end == EpisodeEnd::kSuccess;
      settled += r.settled_error / kTrials;
    }
    std::printf("[pid under governor] %d/%d, settled %.4f m, peak speed %.3f m/s\n", successes, kTrials, settled, peak);
    EXPECT_EQ(successes, kTrials);
    EXPECT_LT(settled, tuned ? 0.01 : 0.04);
    EXPECT_LE(peak, arm.env().cruise_speed() + 1e-3);
  }
}

}  // namespace
}  // namespace skyforge::sim
