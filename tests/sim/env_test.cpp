// The paper's MDP: observation layout and normalisation, termination rules, reward values,
// deposition, noise, wind, curriculum stages and determinism.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "skyforge/sim/env.h"
#include "test_util.h"

namespace skyforge::sim {
namespace {

using testing::experiment;
using testing::kNoDrag;

constexpr double kG = 9.81;

std::array<float, 3> hover_action(const EnvModel& m, double mass, double extra_force = 0.0) {
  AttitudeCommand c;
  c.thrust = mass * kG + extra_force;
  return m.unscale_action(c);
}

TEST(Env, ObservationLayoutMatchesState) {
  const auto cfg = experiment({kNoDrag});
  EnvModel m(cfg);
  ASSERT_EQ(m.obs_dim(), 13);
  EnvState s;
  Rng rng(1);
  ResetOptions opt;
  opt.start = Vec3(0.5, -0.5, 1.5);
  opt.waypoints = {Vec3(1.0, 2.0, 3.0)};
  m.reset(0, opt, s, rng);
  AttitudeCommand c{0.2, -0.1, 0.0, 1.3};
  const auto a = m.unscale_action(c);
  for (int i = 0; i < 20; ++i) m.step(a, s, rng);
  std::array<float, 13> o{};
  m.observe(s, rng, o);  // C1 has no noise
  const VehicleState& v = s.vehicle;
  const float tol = 1e-6f;
  EXPECT_NEAR(o[kObsAx], v.acceleration.x(), tol);
  EXPECT_NEAR(o[kObsAz], v.acceleration.z(), tol);
  EXPECT_NEAR(o[kObsDx], 1.0 - v.position.x(), tol);  // d = target - p
  EXPECT_NEAR(o[kObsDy], 2.0 - v.position.y(), tol);
  EXPECT_NEAR(o[kObsDz], 3.0 - v.position.z(), tol);
  EXPECT_NEAR(o[kObsVy], v.velocity.y(), tol);
  EXPECT_NEAR(o[kObsRoll], v.euler[0], tol);
  EXPECT_NEAR(o[kObsPitch], v.euler[1], tol);
  EXPECT_NEAR(o[kObsYaw], v.euler[2], tol);
  EXPECT_NEAR(o[kObsZ], v.position.z(), tol);
  EXPECT_GT(o[kObsRoll], 0.1f);

  // Without accelerations: the same variables minus the first three (the paper's ablation).
  EnvModel m10(experiment({kNoDrag, "env { observe_acceleration: false }"}));
  ASSERT_EQ(m10.obs_dim(), 10);
  EnvState s10;
  Rng rng10(1);
  m10.reset(0, opt, s10, rng10);
  for (int i = 0; i < 20; ++i) m10.step(a, s10, rng10);
  std::array<float, 10> o10{};
  m10.observe(s10, rng10, o10);
  for (int i = 0; i < 10; ++i) EXPECT_EQ(o10[i], o[i + 3]) << i;
}

TEST(Env, NormalisationIsZScore) {
  std::string snippet = "env { normalizer {";
  for (int i = 0; i < 13; ++i) snippet += " mean: " + std::to_string(i) + " std: " + std::to_string(i + 1);
  snippet += " } }";
  EnvModel m(experiment({snippet}));
  std::array<float, 13> o{};
  for (int i = 0; i < 13; ++i) o[i] = static_cast<float>(3 * i + 1);
  m.normalize(o);
  for (int i = 0; i < 13; ++i) EXPECT_FLOAT_EQ(o[i], (3.0f * i + 1 - i) / (i + 1.0f));
  // Built-in normaliser: positive std everywhere, height centred on the waypoint box.
  EnvModel d(experiment());
  for (double sd : d.norm_std()) EXPECT_GT(sd, 0.0);
  EXPECT_NEAR(d.norm_mean()[kObsZ], 2.0, 1e-12);
}

TEST(Env, ActionScalingIsThePapers) {
  EnvModel m(experiment());
  const std::array<float, 3> lo{-1, -1, -1}, hi{1, 1, 1}, mid{0, 0, 0}, beyond{5, -5, 7};
  EXPECT_NEAR(m.scale_action(lo).roll, -std::numbers::pi / 2, 1e-12);
  EXPECT_NEAR(m.scale_action(hi).pitch, std::numbers::pi / 2, 1e-12);
  EXPECT_NEAR(m.scale_action(lo).thrust, 0.0, 1e-12);
  EXPECT_NEAR(m.scale_action(hi).thrust, 10.0, 1e-12);
  EXPECT_NEAR(m.scale_action(mid).thrust, 5.0, 1e-12);
  EXPECT_NEAR(m.scale_action(beyond).thrust, 10.0, 1e-12);  // clamped
  EXPECT_NEAR(m.scale_action(beyond).pitch, -std::numbers::pi / 2, 1e-12);
  AttitudeCommand c{0.3, -0.2, 0, 1.0};
  const AttitudeCommand back = m.scale_action(m.unscale_action(c));
  EXPECT_NEAR(back.roll, 0.3, 1e-6);
  EXPECT_NEAR(back.pitch, -0.2, 1e-6);
  EXPECT_NEAR(back.thrust, 1.0, 1e-6);
}

TEST(Env, SuccessWhenAtTargetAndSlow) {
  EnvModel m(experiment({kNoDrag}));
  EnvState s;
  Rng rng(2);
  ResetOptions opt;
  opt.start = Vec3(1, 1, 1);
  opt.waypoints = {Vec3(1.05, 1, 1)};  // within the 0.1 m tolerance, at rest
  m.reset(0, opt, s, rng);
  const StepResult r = m.step(hover_action(m, 0.1), s, rng);
  EXPECT_EQ(r.end, EpisodeEnd::kSuccess);
  EXPECT_TRUE(r.terminated);
  EXPECT_FALSE(r.truncated);
  const double d = 0.05;
  EXPECT_NEAR(r.reward, std::exp(-d * d) + 300.0, 1e-4);  // C1: w_exp term (no progress), success bonus
  EXPECT_THROW(m.step(hover_action(m, 0.1), s, rng), std::logic_error);
}

TEST(Env, NoSuccessWhenAtTargetButFast) {
  EnvModel m(experiment({kNoDrag}));
  EnvState s;
  Rng rng(2);
  ResetOptions opt;
  opt.start = Vec3(1, 1, 1);
  opt.waypoints = {Vec3(1, 1, 1)};
  m.reset(0, opt, s, rng);
  s.vehicle.velocity = Vec3(0.5, 0, 0);  // passing through
  const StepResult r = m.step(hover_action(m, 0.1), s, rng);
  EXPECT_EQ(r.end, EpisodeEnd::kNone);
}

TEST(Env, CrashBelowMinimumHeight) {
  EnvModel m(experiment({kNoDrag}));
  EnvState s;
  Rng rng(3);
  ResetOptions opt;
  opt.start = Vec3(0, 0, 0.5);
  opt.waypoints = {Vec3(0, 0, 2)};
  m.reset(0, opt, s, rng);
  const std::array<float, 3> cut{0, 0, -1};  // zero thrust
  StepResult r;
  int steps = 0;
  Vec3 before = s.vehicle.position;
  while (!r.done()) {
    before = s.vehicle.position;
    r = m.step(cut, s, rng);
    ++steps;
  }
  EXPECT_EQ(r.end, EpisodeEnd::kCrash);
  EXPECT_TRUE(r.terminated);
  EXPECT_LT(s.vehicle.position.z(), 0.1);
  // Free fall from 0.5 m to 0.1 m takes sqrt(2 * 0.4 / g) = 0.286 s.
  EXPECT_NEAR(steps * 0.01, std::sqrt(2 * 0.4 / kG), 0.015);
  const double d = (s.vehicle.position - Vec3(0, 0, 2)).norm(), d_prev = (before - Vec3(0, 0, 2)).norm();
  EXPECT_NEAR(r.reward, std::exp(-d * d) + 10.0 * (d_prev - d) - 100.0, 1e-6);  // progress shaping, crash penalty
  EXPECT_LT(d_prev, d);  // falling away from the target is penalised by the shaping term
}

TEST(Env, OutOfRangeBeyondMaxDistance) {
  EnvModel m(experiment({kNoDrag}));
  EnvState s;
  Rng rng(4);
  ResetOptions opt;
  opt.start = Vec3(0, 0, 1);
  opt.waypoints = {Vec3(10.2, 0, 1)};
  m.reset(0, opt, s, rng);
  const StepResult r = m.step(hover_action(m, 0.1), s, rng);
  EXPECT_EQ(r.end, EpisodeEnd::kOutOfRange);
  EXPECT_TRUE(r.terminated);
}

TEST(Env, TimeLimitTruncatesNotTerminates) {
  EnvModel m(experiment({kNoDrag}));
  EnvState s;
  Rng rng(5);
  ResetOptions opt;
  opt.start = Vec3(0, 0, 1);
  opt.waypoints = {Vec3(2, 0, 1), Vec3(2, 2, 1)};
  m.reset(0, opt, s, rng);
  EXPECT_DOUBLE_EQ(s.time_limit, 20.0);  // 10 s per waypoint
  StepResult r;
  int steps = 0;
  double ret = 0;
  while (!r.done()) {
    r = m.step(hover_action(m, 0.1), s, rng);
    ret += r.reward;
    ++steps;
  }
  EXPECT_EQ(r.end, EpisodeEnd::kTimeLimit);
  EXPECT_TRUE(r.truncated);
  EXPECT_FALSE(r.terminated);
  EXPECT_EQ(steps, 2000);
  // Hovering 2 m from the target: each step earns exp(-4) (no progress).
  EXPECT_NEAR(ret, 2000 * std::exp(-4.0), 1e-3);
  EXPECT_NEAR(s.episode_return, ret, 1e-9);
}

TEST(Env, WaypointSequenceGivesBonusesAndAdvances) {
  auto cfg = experiment({kNoDrag});
  EnvModel m(cfg);
  EnvState s;
  Rng rng(6);
  ResetOptions opt;
  opt.start = Vec3(0, 0, 1);
  opt.waypoints = {Vec3(0, 0, 1), Vec3(0, 0, 1.02), Vec3(0, 0, 3)};
  m.reset(1, opt, s, rng);  // C2: waypoint bonus 50
  StepResult r = m.step(hover_action(m, 0.1), s, rng);
  EXPECT_TRUE(r.waypoint_reached);
  EXPECT_EQ(r.end, EpisodeEnd::kNone);
  EXPECT_EQ(s.waypoint_index, 1u);
  EXPECT_NEAR(r.reward, 1.0 + 50.0, 1e-4);
  r = m.step(hover_action(m, 0.1), s, rng);  // 2 cm away: also reached
  EXPECT_TRUE(r.waypoint_reached);
  EXPECT_EQ(s.waypoint_index, 2u);
  std::array<float, 13> o{};
  m.observe_true(s, o);
  EXPECT_NEAR(o[kObsDz], 2.0, 1e-5);  // now tracking the third
  r = m.step(hover_action(m, 0.1), s, rng);
  EXPECT_FALSE(r.waypoint_reached);
  EXPECT_NEAR(r.reward, std::exp(-4.0), 1e-4);
}

TEST(Env, DeviationPenaltyUsesCrossTrackDistance) {
  EXPECT_NEAR(cross_track_distance(Vec3(1, 1, 0), Vec3(0, 0, 0), Vec3(2, 0, 0)), 1.0, 1e-12);
  EXPECT_NEAR(cross_track_distance(Vec3(-1, 0, 0), Vec3(0, 0, 0), Vec3(2, 0, 0)), 1.0, 1e-12);  // before the segment
  EXPECT_NEAR(cross_track_distance(Vec3(3, 0, 0), Vec3(1, 1, 1), Vec3(1, 1, 1)), std::sqrt(6.0), 1e-12);
  EnvModel m(experiment());
  // C4 (index 3): w_exp = 1, w_progress = 10, w_deviation = 0.5.
  const double r = m.shaping_reward(3, Vec3(1, 1, 0), Vec3(1, 1, 0), Vec3(2, 0, 0), Vec3(0, 0, 0));
  EXPECT_NEAR(r, std::exp(-2.0) - 0.5 * 1.0, 1e-12);
  // Progress: moving from 2 m to 1.5 m away earns 10 * 0.5 on top.
  const double moved = m.shaping_reward(3, Vec3(0, 0, 0), Vec3(0.5, 0, 0), Vec3(2, 0, 0), Vec3(0, 0, 0));
  EXPECT_NEAR(moved, std::exp(-2.25) + 10.0 * 0.5, 1e-12);
  // The paper's C1 term -w_dist * d, when configured.
  EnvModel paper(experiment({"curriculum { stage { name: \"p\" reward { w_exp: 1 w_dist: 1 } } }"}));
  EXPECT_NEAR(paper.shaping_reward(0, Vec3(1, 0, 0), Vec3(1, 0, 0), Vec3(2, 0, 0), Vec3(1, 0, 0)), std::exp(-1.0) - 1.0, 1e-12);
}

TEST(Env, DepositionForceFromMaterialProperties) {
  EnvModel m(experiment());
  // mdot = rho * pi d^2 / 4 * v = 1700 * pi * 0.008^2 / 4 * 0.5; F = mdot * v.
  EXPECT_NEAR(m.mass_flow(), 0.042725660, 1e-8);
  EXPECT_NEAR(m.deposition_force(), 2.135e-2, 5e-5);  // the paper's number, rounded there
}

TEST(Env, ExtrusionUsesPayloadAtFlowRateAndKeepsDryMass) {
  // A stage that always extrudes from t = 0 with 20 g of material.
  auto cfg = experiment({kNoDrag, R"(curriculum { stage { name: "x" payload { lo: 0.02 hi: 0.02 }
      extrude_probability: 1 extrude_start { lo: 0 hi: 0 } } })"});
  EnvModel m(cfg);
  EnvState s;
  Rng rng(7);
  ResetOptions opt;
  opt.start = Vec3(0, 0, 2);
  opt.waypoints = {Vec3(0, 0, 4)};
  m.reset(0, opt, s, rng);
  EXPECT_DOUBLE_EQ(s.mass, 0.12);
  const double mdot = m.mass_flow(), force = m.deposition_force();
  m.step(hover_action(m, s.mass, force), s, rng);
  EXPECT_TRUE(s.extruding);
  EXPECT_NEAR(s.payload, 0.02 - mdot * 0.01, 1e-12);
  EXPECT_NEAR(s.last_force.z(), -force, 1e-12);
  // Hover thrust shifted by F holds height while the mass is (almost) the same.
  EXPECT_NEAR(s.vehicle.acceleration.z(), 0.0, 0.05);
  int steps = 1;
  while (s.payload > 0) {
    m.step(hover_action(m, s.mass, force), s, rng);
    ++steps;
  }
  // 20 g at 42.7 g/s lasts 0.468 s.
  EXPECT_EQ(steps, static_cast<int>(std::ceil(0.02 / (mdot * 0.01))));
  EXPECT_DOUBLE_EQ(s.mass, 0.1);  // dry mass is never lost
  m.step(hover_action(m, s.mass), s, rng);
  EXPECT_FALSE(s.extruding);
  EXPECT_EQ(s.last_force.z(), 0.0);
}

TEST(Env, NoiseIsUniformBoundedAndMeasurementOnly) {
  const std::string noisy_stage = R"(curriculum { stage { name: "n" noise_position: 0.05 noise_velocity: 0.1
      noise_accel: 0.2 noise_attitude: 0.01 } })";
  const std::string quiet_stage = R"(curriculum { stage { name: "q" } })";
  EnvModel noisy(experiment({kNoDrag, noisy_stage})), quiet(experiment({kNoDrag, quiet_stage}));
  EnvState a, b;
  Rng ra(8), rb(8);
  ResetOptions opt;
  opt.start = Vec3(0, 0, 1);
  opt.waypoints = {Vec3(1, 1, 2)};
  noisy.reset(0, opt, a, ra);
  quiet.reset(0, opt, b, rb);
  std::array<float, 13> on{}, ot{};
  double sum2 = 0;
  int n = 0;
  for (int i = 0; i < 500; ++i) {
    const auto act = hover_action(noisy, 0.1);
    noisy.step(act, a, ra);
    quiet.step(act, b, rb);
    noisy.observe(a, ra, on);
    noisy.observe_true(a, ot);
    const double ez = on[kObsZ] - ot[kObsZ], edz = on[kObsDz] - ot[kObsDz];
    EXPECT_LE(std::abs(ez), 0.05 + 1e-6);
    EXPECT_NEAR(edz, -ez, 1e-5);  // dz and z share the position measurement's noise
    EXPECT_LE(std::abs(on[kObsVx] - ot[kObsVx]), 0.1 + 1e-6);
    EXPECT_LE(std::abs(on[kObsAx] - ot[kObsAx]), 0.2 + 1e-5);
    sum2 += ez * ez;
    ++n;
  }
  EXPECT_NEAR(sum2 / n, 0.05 * 0.05 / 3.0, 0.3 * 0.05 * 0.05 / 3.0);  // uniform variance w^2/3
  // No process noise: the true trajectory is unaffected by the measurement noise.
  EXPECT_EQ(a.vehicle.position, b.vehicle.position);
  EXPECT_EQ(a.vehicle.velocity, b.vehicle.velocity);
}

TEST(Env, WindBlowsAHoveringDroneDownwind) {
  const std::string windy = R"(curriculum { stage { name: "w" wind { steady_speed { lo: 2 hi: 2 } } } })";
  EnvModel m(experiment({windy}));
  EnvState s;
  Rng rng(9);
  ResetOptions opt;
  opt.start = Vec3(0, 0, 2);
  opt.waypoints = {Vec3(0, 0, 2)};
  m.reset(0, opt, s, rng);
  s.vehicle.velocity = Vec3(0.2, 0, 0);  // so that it does not "succeed" at once
  EXPECT_NEAR(s.cond.steady_wind.head<2>().norm(), 2.0, 1e-12);
  for (int i = 0; i < 200; ++i) m.step(hover_action(m, 0.1), s, rng);
  const Vec3 drift = s.vehicle.position - Vec3(0, 0, 2);
  EXPECT_GT(drift.head<2>().dot(s.cond.steady_wind.head<2>()), 0.0);
  EXPECT_GT(drift.head<2>().norm(), 0.1);
}

TEST(Env, GustsHaveTheirStationaryStd) {
  const std::string gusty = R"(curriculum { stage { name: "g" wind { gust_std: 0.5 gust_time_constant: 0.2 } } })";
  EnvModel m(experiment({gusty}));
  EnvState s;
  Rng rng(10);
  ResetOptions opt;
  opt.start = Vec3(0, 0, 5);
  opt.waypoints = {Vec3(0, 0, 5)};
  double sum2 = 0;
  int n = 0;
  for (int ep = 0; ep < 20; ++ep) {
    m.reset(0, opt, s, rng);
    s.vehicle.velocity = Vec3(0.3, 0, 0);
    for (int i = 0; i < 300 && s.end == EpisodeEnd::kNone; ++i) {
      m.step(hover_action(m, 0.1), s, rng);
      sum2 += s.gust.squaredNorm();
      n += 3;
    }
  }
  EXPECT_NEAR(std::sqrt(sum2 / n), 0.5, 0.08);
}

TEST(Env, StagesSampleTheirConditions) {
  EnvModel m(experiment());
  Rng rng(11);
  EnvState s;
  const auto& task = m.config().env().task();
  double mass_lo = 1e9, mass_hi = 0;
  bool moved_start = false;
  for (int i = 0; i < 50; ++i) {
    m.reset(0, {}, s, rng);  // C1: fixed start, one waypoint, no payload
    EXPECT_EQ(s.cond.start, Vec3(task.fixed_start().x(), task.fixed_start().y(), task.fixed_start().z()));
    EXPECT_EQ(s.cond.waypoints.size(), 1u);
    EXPECT_EQ(s.mass, 0.1);
    EXPECT_GE((s.cond.waypoints[0] - s.cond.start).norm(), task.min_waypoint_separation());
    m.reset(1, {}, s, rng);  // C2: random start, 1..6 waypoints
    moved_start |= s.cond.start != Vec3(0, 0, 1);
    EXPECT_GE(s.cond.waypoints.size(), 1u);
    EXPECT_LE(s.cond.waypoints.size(), 6u);
    for (const Vec3& w : s.cond.waypoints) {
      EXPECT_GE(w.x(), task.waypoint_box().x().lo());
      EXPECT_LE(w.z(), task.waypoint_box().z().hi());
    }
    m.reset(2, {}, s, rng);  // C3: payload in [0, 50 g]: mass changes between episodes
    mass_lo = std::min(mass_lo, s.mass);
    mass_hi = std::max(mass_hi, s.mass);
    ResetOptions test;
    test.test_mode = true;
    m.reset(3, test, s, rng);  // test mode: fixed start even in a random-start stage
    EXPECT_EQ(s.cond.start, Vec3(0, 0, 1));
  }
  EXPECT_TRUE(moved_start);
  EXPECT_LT(mass_lo, 0.11);
  EXPECT_GT(mass_hi, 0.14);
  EXPECT_THROW(m.reset(4, {}, s, rng), std::out_of_range);
}

TEST(Env, SameSeedSameTrajectoryBitForBit) {
  for (const char* model : {"guidance", "rotor"}) {
    auto run = [&](std::uint64_t seed) {
      Environment env(experiment({testing::model_snippet(model)}), seed);
      env.reset(3);  // C4: wind, gusts, noise, payload: every random source in play
      Rng policy(99);
      std::vector<float> trace;
      for (int i = 0; i < 400; ++i) {
        const std::array<float, 3> a{static_cast<float>(policy.uniform(-0.05, 0.05)),
                                     static_cast<float>(policy.uniform(-0.05, 0.05)),
                                     static_cast<float>(policy.uniform(-0.82, -0.7))};
        const StepResult r = env.step(a);
        trace.insert(trace.end(), env.observation().begin(), env.observation().end());
        trace.push_back(static_cast<float>(r.reward));
        if (r.done()) env.reset(3);
      }
      return trace;
    };
    const auto a = run(5), b = run(5), c = run(6);
    ASSERT_EQ(a.size(), b.size());
    EXPECT_EQ(0, std::memcmp(a.data(), b.data(), a.size() * sizeof(float))) << model;
    EXPECT_NE(a, c) << model;
  }
}

}  // namespace
}  // namespace skyforge::sim
