// Mirror augmentation (learner/augment.h): a reflection is an involution that negates exactly
// the x (or y) parts of the observation and the matching tilt command, and a reflected
// transition is a transition the simulator itself produces from the reflected state.
#include "skyforge/learner/augment.h"

#include "../sim/test_util.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numeric>
#include <set>

#include "skyforge/common/config.h"

namespace skyforge::learner {
namespace {

using sim::Vec3;

std::vector<float> iota_obs(int n) {
  std::vector<float> v(static_cast<std::size_t>(n));
  std::iota(v.begin(), v.end(), 1.0f);
  return v;
}

std::set<int> negated(const std::vector<float>& before, const std::vector<float>& after) {
  std::set<int> out;
  for (std::size_t i = 0; i < before.size(); ++i) {
    if (after[i] == -before[i]) {
      out.insert(static_cast<int>(i));
    } else {
      EXPECT_EQ(after[i], before[i]) << "entry " << i << " changed but not negated";
    }
  }
  return out;
}

TEST(Mirror, NegatesExactlyTheReflectedEntries) {
  // Paper arm plus the last action: the full 16 layout [a, d, v, roll, pitch, yaw, z, last a].
  const sim::EnvModel full(resolve_experiment("arm: PAPER env { observe_last_action: true }", "t"));
  ASSERT_EQ(full.obs_dim(), 16);
  const Mirror m(full);
  ASSERT_TRUE(m.enabled());
  const auto obs = iota_obs(16);
  auto o = obs;
  std::array<float, 3> a{0.1f, 0.2f, 0.3f};
  m.reflect(o, a, true, false);
  // x: a_x, dx, v_x, pitch (tilts the thrust towards +x), yaw, last pitch command.
  EXPECT_EQ(negated(obs, o), (std::set<int>{sim::kObsAx, sim::kObsDx, sim::kObsVx, sim::kObsPitch, sim::kObsYaw,
                                            sim::kObsLastPitch}));
  EXPECT_EQ(a, (std::array<float, 3>{0.1f, -0.2f, 0.3f}));
  o = obs;
  a = {0.1f, 0.2f, 0.3f};
  m.reflect(o, a, false, true);
  // y: a_y, dy, v_y, roll (tilts the thrust towards -y), yaw, last roll command.
  EXPECT_EQ(negated(obs, o), (std::set<int>{sim::kObsAy, sim::kObsDy, sim::kObsVy, sim::kObsRoll, sim::kObsYaw,
                                            sim::kObsLastRoll}));
  EXPECT_EQ(a, (std::array<float, 3>{-0.1f, 0.2f, 0.3f}));
  o = obs;
  m.reflect(o, a, true, true);  // both: yaw twice, i.e. unchanged (a rotation by pi about z)
  EXPECT_EQ(negated(obs, o), (std::set<int>{sim::kObsAx, sim::kObsDx, sim::kObsVx, sim::kObsPitch, sim::kObsLastPitch,
                                            sim::kObsAy, sim::kObsDy, sim::kObsVy, sim::kObsRoll, sim::kObsLastRoll}));

  // Without accelerations (13 entries from dx on) the same variables at their shifted places.
  const sim::EnvModel no_acc(
      resolve_experiment("arm: PAPER env { observe_last_action: true observe_acceleration: false }", "t"));
  ASSERT_EQ(no_acc.obs_dim(), 13);
  const Mirror m13(no_acc);
  const auto obs13 = iota_obs(13);
  o = obs13;
  m13.reflect(o, a, true, false);
  EXPECT_EQ(negated(obs13, o), (std::set<int>{0, 3, 7, 8, 11}));  // dx, v_x, pitch, yaw, last pitch
  o = obs13;
  m13.reflect(o, a, false, true);
  EXPECT_EQ(negated(obs13, o), (std::set<int>{1, 4, 6, 8, 10}));  // dy, v_y, roll, yaw, last roll

  // With the fine-scale error (tanh(d / s) per axis, after the last action) its x and y parts too.
  const sim::EnvModel fine(
      resolve_experiment("arm: PAPER env { observe_last_action: true observe_fine_error: true }", "t"));
  ASSERT_EQ(fine.obs_dim(), 19);
  const Mirror m19(fine);
  const auto obs19 = iota_obs(19);
  o = obs19;
  m19.reflect(o, a, true, false);
  EXPECT_EQ(negated(obs19, o), (std::set<int>{sim::kObsAx, sim::kObsDx, sim::kObsVx, sim::kObsPitch, sim::kObsYaw,
                                              sim::kObsLastPitch, sim::kObsFineDx}));
  o = obs19;
  m19.reflect(o, a, false, true);
  EXPECT_EQ(negated(obs19, o), (std::set<int>{sim::kObsAy, sim::kObsDy, sim::kObsVy, sim::kObsRoll, sim::kObsYaw,
                                              sim::kObsLastRoll, sim::kObsFineDy}));

  // The printing task's reference slots (its velocity and look-ahead) reflect with the rest: a
  // mirrored part is as likely as the part (the reference and the slots of the shipped config).
  const sim::EnvModel printing(load_experiment(SKYFORGE_SOURCE_DIR "/deploy/configs/print.pbtxt"));
  const Mirror mp(printing);
  const auto obs_p = iota_obs(printing.obs_dim());
  o = obs_p;
  mp.reflect(o, a, true, false);
  const auto neg_x = negated(obs_p, o);
  o = obs_p;
  mp.reflect(o, a, false, true);
  const auto neg_y = negated(obs_p, o);
  for (int slot : {sim::kObsRefVx, sim::kObsAhead1X, sim::kObsAhead2X, sim::kObsDx, sim::kObsVx})
    EXPECT_TRUE(neg_x.count(printing.obs_index(slot))) << "slot " << slot << " not reflected in x";
  for (int slot : {sim::kObsRefVy, sim::kObsAhead1Y, sim::kObsAhead2Y, sim::kObsDy, sim::kObsVy})
    EXPECT_TRUE(neg_y.count(printing.obs_index(slot))) << "slot " << slot << " not reflected in y";
  for (int slot : {sim::kObsRefVz, sim::kObsAhead1Z, sim::kObsAhead2Z}) {
    EXPECT_FALSE(neg_x.count(printing.obs_index(slot)));
    EXPECT_FALSE(neg_y.count(printing.obs_index(slot)));
  }

  // A default Mirror (augmentation off) is disabled and leaves batches alone.
  Mirror off;
  EXPECT_FALSE(off.enabled());
  replay::Batch b;
  b.resize(2, 16, 3);
  std::fill(b.obs.begin(), b.obs.end(), 1.0f);
  Rng rng(1);
  off.apply(b, rng);
  for (float x : b.obs) EXPECT_EQ(x, 1.0f);
}

TEST(Mirror, ReflectingTwiceIsTheIdentity) {
  const sim::EnvModel model(resolve_experiment("", "t"));  // the Skyforge arm's layout
  const Mirror m(model);
  Rng rng(2);
  for (int trial = 0; trial < 50; ++trial) {
    std::vector<float> obs(static_cast<std::size_t>(model.obs_dim()));
    for (float& x : obs) x = static_cast<float>(rng.uniform(-3, 3));
    std::array<float, 3> a{static_cast<float>(rng.uniform(-1, 1)), static_cast<float>(rng.uniform(-1, 1)),
                           static_cast<float>(rng.uniform(-1, 1))};
    for (const auto& [x, y] : {std::pair{true, false}, std::pair{false, true}, std::pair{true, true}}) {
      auto o = obs;
      auto b = a;
      m.reflect(o, b, x, y);
      EXPECT_NE(o, obs);
      m.reflect(o, b, x, y);
      EXPECT_EQ(o, obs);
      EXPECT_EQ(b, a);
    }
    // The two reflections commute: x then y is y then x is both at once.
    auto xy = obs, yx = obs, both = obs;
    auto axy = a, ayx = a, aboth = a;
    m.reflect(xy, axy, true, false);
    m.reflect(xy, axy, false, true);
    m.reflect(yx, ayx, false, true);
    m.reflect(yx, ayx, true, false);
    m.reflect(both, aboth, true, true);
    EXPECT_EQ(xy, yx);
    EXPECT_EQ(xy, both);
    EXPECT_EQ(axy, aboth);
  }
}

TEST(Mirror, ApplyReflectsWholeTransitionsAboutAQuarterEachWay) {
  const sim::EnvModel model(resolve_experiment("", "t"));
  const Mirror m(model);
  const int d = model.obs_dim();
  const std::size_t n = 4000;
  replay::Batch b;
  b.resize(n, d, 3);
  Rng fill(3);
  for (float& x : b.obs) x = static_cast<float>(fill.uniform(0.5, 2));  // all positive: signs tell
  for (float& x : b.next_obs) x = static_cast<float>(fill.uniform(0.5, 2));
  for (float& x : b.action) x = static_cast<float>(fill.uniform(0.1, 1));
  for (std::size_t k = 0; k < n; ++k) {
    b.reward[k] = static_cast<float>(k);
    b.done[k] = static_cast<float>(k % 2);
  }
  const replay::Batch before = b;
  Rng rng(4);
  m.apply(b, rng);
  std::array<int, 4> kinds{};
  for (std::size_t k = 0; k < n; ++k) {
    const bool x = b.action[k * 3 + 1] < 0, y = b.action[k * 3 + 0] < 0;
    ++kinds[static_cast<std::size_t>(x + 2 * y)];
    // The whole transition is reflected the same way: obs, action and next obs; reward and
    // done untouched.
    std::vector<float> o(before.obs.begin() + static_cast<std::ptrdiff_t>(k * d),
                         before.obs.begin() + static_cast<std::ptrdiff_t>((k + 1) * d));
    std::vector<float> no(before.next_obs.begin() + static_cast<std::ptrdiff_t>(k * d),
                          before.next_obs.begin() + static_cast<std::ptrdiff_t>((k + 1) * d));
    std::array<float, 3> a{before.action[k * 3], before.action[k * 3 + 1], before.action[k * 3 + 2]};
    std::array<float, 3> unused = a;
    m.reflect(o, a, x, y);
    m.reflect(no, unused, x, y);
    for (int i = 0; i < d; ++i) {
      ASSERT_EQ(b.obs[k * d + static_cast<std::size_t>(i)], o[static_cast<std::size_t>(i)]) << k << " " << i;
      ASSERT_EQ(b.next_obs[k * d + static_cast<std::size_t>(i)], no[static_cast<std::size_t>(i)]) << k << " " << i;
    }
    ASSERT_EQ(b.action[k * 3 + 2], before.action[k * 3 + 2]);
    ASSERT_EQ(b.reward[k], before.reward[k]);
    ASSERT_EQ(b.done[k], before.done[k]);
  }
  // Each of the four (none, x, y, both) with probability 1/4: 1000 +- 27 (1 sigma).
  for (int kind = 0; kind < 4; ++kind) EXPECT_NEAR(kinds[static_cast<std::size_t>(kind)], 1000, 120) << kind;
}

// The state reflected in x and/or y (world x -> -x, y -> -y). For a rotation R = Rz(yaw)
// Ry(pitch) Rx(roll), M R M with M = diag(-1, 1, 1) is Rz(-yaw) Ry(-pitch) Rx(roll); with
// M = diag(1, -1, 1) it is Rz(-yaw) Ry(pitch) Rx(-roll). The guidance model's rates are the
// Euler angle rates, reflected the same way.
sim::EnvState reflected(const sim::EnvState& s, bool x, bool y) {
  sim::EnvState m = s;
  auto flip = [&](Vec3& v) {
    if (x) v.x() = -v.x();
    if (y) v.y() = -v.y();
  };
  auto reflect_vehicle = [&](sim::VehicleState& v) {
    flip(v.position);
    flip(v.velocity);
    flip(v.acceleration);
    if (x) v.euler[1] = -v.euler[1], v.euler[2] = -v.euler[2], v.rates[1] = -v.rates[1], v.rates[2] = -v.rates[2];
    if (y) v.euler[0] = -v.euler[0], v.euler[2] = -v.euler[2], v.rates[0] = -v.rates[0], v.rates[2] = -v.rates[2];
    v.attitude = sim::quat_from_euler(v.euler[0], v.euler[1], v.euler[2]);
  };
  reflect_vehicle(m.vehicle);
  reflect_vehicle(m.measured);  // what the observation is made from
  if (x) m.last_action[1] = -m.last_action[1];
  if (y) m.last_action[0] = -m.last_action[0];
  flip(m.cond.start);
  flip(m.cond.start_velocity);
  for (Vec3& w : m.cond.waypoints) flip(w);
  flip(m.segment_start);
  flip(m.cond.steady_wind);
  flip(m.gust);
  // The controller's memory: the flown commands' tilt, the heading, the disturbance estimate.
  for (auto& h : m.flight.history) {
    if (x) h[1] = -h[1];
    if (y) h[0] = -h[0];
  }
  if (x != y) m.flight.yaw_setpoint = -m.flight.yaw_setpoint;
  if (x) m.flight.disturbance[0] = -m.flight.disturbance[0];
  if (y) m.flight.disturbance[1] = -m.flight.disturbance[1];
  return m;
}

TEST(Mirror, AReflectedTransitionIsOneTheSimulatorMakes) {
  // The Skyforge arm (drag on, tilt disc, last action observed; with the fine-scale error too,
  // to cover it), guidance model, C1: no noise, no wind. Fly a while with random actions to a tilted, moving state s; then from s with a,
  // and from the reflected s with the reflected a, 30 steps side by side: the observation of
  // the reflected run is the reflected observation of the original run at every step.
  const auto cfg = resolve_experiment("", "t", {sim::testing::legacy_mechanics(), "env { observe_fine_error: true }"});
  ASSERT_EQ(cfg.sim().model(), config::Sim::GUIDANCE);
  const sim::EnvModel model(cfg);
  const Mirror mirror(model);
  const auto d = static_cast<std::size_t>(model.obs_dim());
  sim::EnvState s;
  Rng rng(5), policy(6);
  sim::ResetOptions opt;
  opt.start = Vec3(0.3, -0.2, 1.5);
  opt.waypoints = {Vec3(1.2, 0.7, 2.0), Vec3(-0.5, 1.0, 1.2)};
  model.reset(0, opt, s, rng);
  sim::AttitudeCommand hover;
  hover.thrust = 0.1 * 9.81;
  const float hover_a = model.unscale_action(hover)[2];
  auto random_action = [&] {
    return std::array<float, 3>{static_cast<float>(policy.uniform(-0.6, 0.6)), static_cast<float>(policy.uniform(-0.6, 0.6)),
                                static_cast<float>(hover_a + policy.uniform(-0.05, 0.08))};
  };
  for (int k = 0; k < 40; ++k) {
    auto act = random_action();
    act[0] += 0.3f;  // drift off somewhere, so the state has no symmetry of its own
    act[1] -= 0.4f;
    ASSERT_FALSE(model.step(act, s, rng).done());
  }
  ASSERT_GT(s.vehicle.velocity.head<2>().norm(), 0.05);
  ASSERT_GT(std::abs(s.vehicle.euler[0]) + std::abs(s.vehicle.euler[1]), 0.05);

  for (const auto& [x, y] : {std::pair{true, false}, std::pair{false, true}, std::pair{true, true}}) {
    sim::EnvState a = s, b = reflected(s, x, y);
    std::vector<float> oa(d), ob(d);
    Rng na(9), nb(9);  // no noise: nothing is drawn
    model.observe(a, na, oa);
    model.observe(b, nb, ob);
    std::array<float, 3> unused{};
    mirror.reflect(oa, unused, x, y);
    for (std::size_t i = 0; i < d; ++i) ASSERT_NEAR(ob[i], oa[i], 1e-6) << "start, entry " << i;
    Rng ra(7), rb(7);  // no noise, no wind: nothing is drawn, but keep the streams alike
    for (int k = 0; k < 30; ++k) {
      std::array<float, 3> act = random_action(), act_m = act;
      std::vector<float> scratch(d);
      mirror.reflect(scratch, act_m, x, y);
      const sim::StepResult ra_res = model.step(act, a, ra);
      const sim::StepResult rb_res = model.step(act_m, b, rb);
      model.observe(a, na, oa);
      model.observe(b, nb, ob);
      mirror.reflect(oa, unused, x, y);
      for (std::size_t i = 0; i < d; ++i) ASSERT_NEAR(ob[i], oa[i], 1e-6) << "x " << x << " y " << y << " step " << k << " entry " << i;
      EXPECT_NEAR(rb_res.reward, ra_res.reward, 1e-9);
      EXPECT_EQ(rb_res.end, ra_res.end);
      ASSERT_FALSE(ra_res.done());
    }
    // And it was a real reflection: the x (or y) position differs in sign, not just a little.
    if (x) {
      EXPECT_NEAR(b.vehicle.position.x(), -a.vehicle.position.x(), 1e-9);
    }
    if (y) {
      EXPECT_NEAR(b.vehicle.position.y(), -a.vehicle.position.y(), 1e-9);
    }
    EXPECT_GT(std::abs(a.vehicle.position.x()) + std::abs(a.vehicle.position.y()), 0.1);
  }
}

}  // namespace
}  // namespace skyforge::learner
