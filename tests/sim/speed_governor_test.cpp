// The speed governor (sim/speed_governor.h): the filter's algebra against hand values, its
// envelope over random commands, and the bound it keeps in closed loop on both vehicle models
// under the commands that fly fastest (full tilt, free fall, full thrust), in calm air and in
// C4's strongest wind, against the same commands without it.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>
#include <vector>

#include "skyforge/common/config.h"
#include "skyforge/sim/env.h"
#include "skyforge/sim/speed_governor.h"
#include "test_util.h"

namespace skyforge::sim {
namespace {

using testing::model_snippet;
using testing::skyforge_experiment;

constexpr double kG = 9.81;
constexpr double kDeg = std::numbers::pi / 180.0;
constexpr double kMass = 0.1;

// The Skyforge arm's governor without drag: 2 m/s, rate 4/s over 0.04 s (gamma = 0.16).
SpeedGovernor governor() {
  SpeedGovernor g;
  g.max_speed = 2.0;
  g.rate = 4.0;
  g.dt = 0.04;
  g.gravity = kG;
  g.max_tilt = 35 * kDeg;
  g.max_thrust = 3.5;
  return g;
}

Vec3 accel(const AttitudeCommand& c, double yaw, double mass) { return thrust_vector(c, yaw) / mass - Vec3(0, 0, kG); }

double tilt_of(const AttitudeCommand& c) { return std::acos(std::cos(c.roll) * std::cos(c.pitch)); }

TEST(SpeedGovernor, ThrustVectorRoundTripsAndMatchesTheFrameConvention) {
  // Positive pitch tilts the thrust towards +x, positive roll towards -y (vehicle.h), yaw turns both.
  AttitudeCommand c;
  c.thrust = 2.0;
  c.pitch = 0.3;
  EXPECT_NEAR(thrust_vector(c, 0).x(), 2 * std::sin(0.3), 1e-15);
  c.pitch = 0;
  c.roll = 0.3;
  EXPECT_NEAR(thrust_vector(c, 0).y(), -2 * std::sin(0.3), 1e-15);
  c.roll = 0;
  c.pitch = 0.3;
  EXPECT_NEAR(thrust_vector(c, std::numbers::pi / 2).y(), 2 * std::sin(0.3), 1e-15);
  Rng rng(7);
  for (int k = 0; k < 1000; ++k) {
    AttitudeCommand in;
    in.roll = rng.uniform(-1.2, 1.2);
    in.pitch = rng.uniform(-1.2, 1.2);
    in.thrust = rng.uniform(0.01, 4.0);
    const double yaw = rng.uniform(-3.0, 3.0);
    const AttitudeCommand out = attitude_for_thrust(thrust_vector(in, yaw), yaw);
    EXPECT_NEAR(out.roll, in.roll, 1e-12);
    EXPECT_NEAR(out.pitch, in.pitch, 1e-12);
    EXPECT_NEAR(out.thrust, in.thrust, 1e-12);
  }
}

TEST(SpeedGovernor, CommandsThatMeetTheBarrierPassUnchanged) {
  const SpeedGovernor g = governor();
  // Hovering at rest, level: v_next = 0.
  AttitudeCommand hover;
  hover.thrust = kMass * kG;
  hover.yaw_rate = 0.2;
  AttitudeCommand out = g.apply(hover, Vec3::Zero(), 0.0, 0.0, 0.0, kMass);
  EXPECT_EQ(out.roll, hover.roll);
  EXPECT_EQ(out.pitch, hover.pitch);
  EXPECT_EQ(out.thrust, hover.thrust);
  EXPECT_EQ(out.yaw_rate, hover.yaw_rate);
  // At 1 m/s, tilted 20 deg forward and commanding that attitude at the height-holding thrust:
  // v_next = 1 + 0.04 g tan 20 = 1.143 m/s, inside r = sqrt(0.16 * 4 + 0.84 * 1) = 1.217 m/s.
  AttitudeCommand c;
  c.pitch = 20 * kDeg;
  c.thrust = kMass * kG / std::cos(20 * kDeg);
  out = g.apply(c, Vec3(1, 0, 0), 0.0, 20 * kDeg, 0.0, kMass);
  EXPECT_EQ(out.pitch, c.pitch);
  EXPECT_EQ(out.thrust, c.thrust);
  // Off (no max speed, or no rate): unchanged at any speed.
  SpeedGovernor off = g;
  off.max_speed = 0;
  EXPECT_EQ(off.apply(c, Vec3(9, 0, 0), 0.0, 0.0, 0.0, kMass).pitch, c.pitch);
  off = g;
  off.rate = 0;
  EXPECT_EQ(off.apply(c, Vec3(9, 0, 0), 0.0, 0.0, 0.0, kMass).pitch, c.pitch);
}

TEST(SpeedGovernor, AtTheBoundTheAccelerationAlongTheVelocityIsRemoved) {
  // Hand case: 2 m/s along +x, level, commanding full forward tilt at the height-holding thrust.
  // r = 2 (the bound); v_next = (2 + 0.04 g tan 35, 0, 0) is projected onto (2, 0, 0): level,
  // hover thrust m g.
  const SpeedGovernor g = governor();
  AttitudeCommand c;
  c.pitch = 35 * kDeg;
  c.thrust = kMass * kG / std::cos(35 * kDeg);
  const AttitudeCommand out = g.apply(c, Vec3(2, 0, 0), 0.0, 0.0, 0.0, kMass);
  EXPECT_NEAR(out.pitch, 0.0, 1e-9);
  EXPECT_NEAR(out.roll, 0.0, 1e-9);
  EXPECT_NEAR(out.thrust, kMass * kG, 1e-9);
  // Sideways to a 2 m/s velocity along (0.6, 0.8): the velocity after the step is projected back
  // onto the 2 m/s sphere (and the thrust then kept where the present level attitude does not
  // speed it up), so the command keeps turning the drone but no longer speeds it up.
  const Vec3 v(1.2, 1.6, 0);
  AttitudeCommand side;
  side.roll = 35 * kDeg;  // thrust towards -y
  side.thrust = kMass * kG / std::cos(35 * kDeg);
  const AttitudeCommand turned = g.apply(side, v, 0.0, 0.0, 0.0, kMass);
  const Vec3 v_next = v + g.dt * accel(turned, 0, kMass);
  EXPECT_LE(v_next.norm(), 2.0 + 1e-9);
  EXPECT_LT(v_next.y(), v.y());  // it still turns
}

TEST(SpeedGovernor, AboveTheBoundItBrakes) {
  // 3 m/s along +x, level, commanded level hover: r^2 = 0.16 * 4 + 0.84 * 9 = 8.2, so the step
  // must take the speed to sqrt(8.2) = 2.864 m/s. The projection tilts the command back; no
  // thrust along the present level attitude can slow the drone, so the thrust is the one that
  // keeps it slowest there: m g (v_next = (3, 0, 0) along the vertical).
  const SpeedGovernor g = governor();
  AttitudeCommand hover;
  hover.thrust = kMass * kG;
  const AttitudeCommand out = g.apply(hover, Vec3(3, 0, 0), 0.0, 0.0, 0.0, kMass);
  EXPECT_LT(out.pitch, -1 * kDeg);
  EXPECT_NEAR(out.thrust, kMass * kG, 1e-12);
  EXPECT_LT(accel(out, 0, kMass).x(), 0.0);
}

TEST(SpeedGovernor, ThePresentAttitudeBoundsTheThrust) {
  // 1 m/s along +x, still pitched 35 deg forward from the last command, now commanding level at
  // 1.5 N (a gentle climb), which meets the barrier along its own direction: v_next =
  // (1, 0, 0.208), |v_next| = 1.02 < r = sqrt(0.16 * 4 + 0.84) = 1.217. But the thrust acts at
  // once while the attitude follows, and along the present direction 1.5 N gives 1.35 m/s.
  // The thrusts inside along the present direction are [0, 0.930 N] (|c + k T b_now| = r,
  // c = v - g dt e_z, k = dt / m), and [0, 2.71 N] along the level one: the thrust is cut to
  // 0.930 N; the level command itself stays.
  const SpeedGovernor g = governor();
  AttitudeCommand climb;
  climb.thrust = 1.5;
  const Vec3 v(1.0, 0, 0);
  const double pitch_now = 35 * kDeg;
  const AttitudeCommand out = g.apply(climb, v, 0.0, pitch_now, 0.0, kMass);
  const double r = std::sqrt(0.16 * 4 + 0.84 * 1.0);
  const Vec3 b_now(std::sin(pitch_now), 0, std::cos(pitch_now));
  const Vec3 c = v + g.dt * Vec3(0, 0, -kG);
  EXPECT_NEAR((c + g.dt / kMass * out.thrust * b_now).norm(), r, 1e-9);  // the largest thrust inside
  EXPECT_NEAR(out.thrust, 0.930, 0.001);
  EXPECT_EQ(out.pitch, 0.0);
  EXPECT_EQ(out.roll, 0.0);
}

TEST(SpeedGovernor, RandomCommandsStayInTheEnvelopeAndMeetTheBarrier) {
  // Random commands, velocities, attitudes, headings and masses: the output never leaves the
  // envelope; a command that already meets the barrier (along its own attitude and the present
  // one) passes bit for bit; every other comes out meeting it along the present attitude wherever
  // some thrust can, and most (measured: 62 %) along both their own and the present attitude.
  const SpeedGovernor g = governor();
  Rng rng(11);
  int changed = 0, both = 0;
  for (int k = 0; k < 20000; ++k) {
    AttitudeCommand c;
    const double tilt = rng.uniform(0, 35 * kDeg), dir = rng.uniform(-3.2, 3.2);
    c.pitch = std::atan(std::tan(tilt) * std::cos(dir));
    c.roll = std::asin(std::sin(tilt) * std::sin(dir));
    c.thrust = rng.uniform(0.0, 3.5);
    const Vec3 v(rng.uniform(-2.5, 2.5), rng.uniform(-2.5, 2.5), rng.uniform(-1.5, 1.5));
    const double mass = rng.uniform(0.1, 0.15), yaw = rng.uniform(-3, 3);
    AttitudeCommand now;
    now.roll = rng.uniform(-0.5, 0.5);
    now.pitch = rng.uniform(-0.5, 0.5);
    now.thrust = 1.0;
    const AttitudeCommand o = g.apply(c, v, now.roll, now.pitch, yaw, mass);
    ASSERT_LE(tilt_of(o), 35 * kDeg + 1e-9) << k;
    ASSERT_LE(o.thrust, 3.5 + 1e-9) << k;
    ASSERT_GE(o.thrust, 0.0) << k;
    const double r2 = 0.16 * 4.0 + 0.84 * v.squaredNorm();
    const Vec3 cc = v + g.dt * Vec3(0, 0, -kG);
    const double k_ = g.dt / mass;
    const Vec3 b_now = thrust_vector(now, yaw);
    auto inside = [&](const Vec3& f) { return (cc + k_ * f).squaredNorm() <= r2 * (1 + 1e-9); };
    if (inside(thrust_vector(c, yaw)) && inside(c.thrust * b_now)) {
      ASSERT_EQ(o.pitch, c.pitch) << k;
      ASSERT_EQ(o.roll, c.roll) << k;
      ASSERT_EQ(o.thrust, c.thrust) << k;
      continue;
    }
    ++changed;
    // Some thrust in [0, 3.5] meets it along b_now exactly when the minimum over T does.
    const double t_best = std::clamp(-cc.dot(b_now) / k_, 0.0, 3.5);
    if (inside(t_best * b_now)) {
      ASSERT_TRUE(inside(o.thrust * b_now)) << k;
    }
    both += inside(o.thrust * b_now) && inside(thrust_vector(o, yaw));
  }
  std::printf("changed %d of 20000; %d of them meet the barrier along both directions\n", changed, both);
  EXPECT_GT(changed, 3000);
  EXPECT_GT(both, changed / 2);
}

// ---------------------------------------------------------------------------------------------
// Closed loop: the Skyforge arm's envelope and governor on a vehicle model, one command held.

struct Flight {
  double peak_speed = 0;
  double peak_tilt = 0;
  std::string model;
};

Flight fly(const std::vector<std::string>& sets, const std::array<float, 3>& action, double seconds,
           const Vec3& start = Vec3(0, 0, 50)) {
  std::vector<std::string> all{"env { task { max_distance: 100000 time_limit_per_waypoint: 1000 crash_height: -1e6 } }"};
  for (const auto& s : sets) all.push_back(s);
  const auto cfg = skyforge_experiment(all);
  EnvModel m(cfg);
  EnvState s;
  Rng rng(3);
  ResetOptions opt;
  opt.start = start;
  opt.waypoints = {start + Vec3(0, 0, 1)};
  m.reset(m.num_stages() - 1, opt, s, rng);
  Flight f;
  f.model = std::string(m.vehicle().name());
  const int steps = static_cast<int>(seconds / m.dt());
  for (int k = 0; k < steps; ++k) {
    m.step(action, s, rng);
    f.peak_speed = std::max(f.peak_speed, s.vehicle.velocity.norm());
    const Quat& q = s.vehicle.attitude;
    f.peak_tilt = std::max(f.peak_tilt, std::acos(std::clamp(1.0 - 2.0 * (q.x() * q.x() + q.y() * q.y()), -1.0, 1.0)));
  }
  return f;
}

constexpr const char* kCalm = "curriculum { stage { name: \"calm\" } }";
// C4's top: 3 m/s steady wind and gusts of 1 m/s std.
constexpr const char* kGale = "curriculum { stage { name: \"gale\" wind { steady_speed { lo: 3 hi: 3 } gust_std: 1 gust_time_constant: 1 gust_vertical_fraction: 0.3 } } }";

// Held for 30 s: full forward tilt holding height, full tilt on both axes at full thrust, free fall
// (no thrust) and full thrust straight up. Without the governor each reaches its drag-limited
// terminal speed (10-20 m/s); with it, calm air holds every one at 2 m/s exactly (the filter
// knows the drag), and C4's strongest wind (3 m/s steady with 1 m/s gusts, random heading) lets
// it overshoot by what the wind adds: 2.15 m/s at most on these flights.
TEST(SpeedGovernor, ClosedLoopBoundOnBothModelsCalmAndInTheStrongestWind) {
  const std::vector<std::array<float, 3>> commands = {{0, 1, 0.2f}, {1, 1, 1}, {0, 0, -1}, {0, 0, 1}};
  for (const std::string model : {"guidance", "rotor"}) {
    for (const auto& a : commands) {
      const Flight calm = fly({model_snippet(model), kCalm}, a, 30);
      const Flight off = fly({model_snippet(model), kCalm, "env { speed_governor_rate: 0 }"}, a, 30);
      const Flight gale = fly({model_snippet(model), kGale}, a, 30);
      const std::string what = calm.model + " (" + std::to_string(a[0]) + ", " + std::to_string(a[1]) + ", " +
                               std::to_string(a[2]) + ")";
      EXPECT_LE(calm.peak_speed, 2.0 + 1e-3) << what;
      EXPECT_GT(calm.peak_speed, 2.0 - 1e-3) << what;  // it cruises at the bound, not below it
      EXPECT_GT(off.peak_speed, 9.0) << what;
      EXPECT_LE(gale.peak_speed, 2.2) << what;
    }
  }
}

// The most adversarial controller: 2,000 s (50,000 steps) of bang-bang commands, a new corner
// of the action cube on 30 % of the steps and a random action on 10 %. The guidance model (the
// Skyforge arm's) never passes 2 m/s in calm air and 2.3 m/s in C4's strongest wind. The rotor
// model's motors lag the thrust command, which the filter takes as immediate: there it only
// halves the speed such commands reach (measured, not bounded).
double random_flight_peak(const std::string& model, const char* wind) {
  const auto cfg = skyforge_experiment(
      {"env { task { max_distance: 100000 time_limit_per_waypoint: 100000 crash_height: -1e6 } }", model_snippet(model), wind});
  EnvModel m(cfg);
  EnvState s;
  Rng rng(3);
  ResetOptions opt;
  opt.start = Vec3(0, 0, 50);
  opt.waypoints = {Vec3(0, 0, 51)};
  m.reset(m.num_stages() - 1, opt, s, rng);
  double peak = 0;
  std::array<float, 3> a{0, 0, 0};
  for (int k = 0; k < 50000; ++k) {
    if (rng.uniform01() < 0.3)
      for (auto& x : a) x = rng.uniform01() < 0.5 ? -1.f : 1.f;
    if (rng.uniform01() < 0.1)
      for (auto& x : a) x = static_cast<float>(rng.uniform(-1, 1));
    m.step(a, s, rng);
    peak = std::max(peak, s.vehicle.velocity.norm());
  }
  return peak;
}

TEST(SpeedGovernor, BangBangFlightStaysWithinTheBound) {
  const double calm = random_flight_peak("guidance", kCalm), gale = random_flight_peak("guidance", kGale);
  const double rotor = random_flight_peak("rotor", kCalm);
  std::printf("peak speed over 2000 s of bang-bang commands: guidance %.3f m/s calm, %.3f m/s in the gale; rotor %.3f m/s calm\n",
              calm, gale, rotor);
  EXPECT_LE(calm, 2.0 + 1e-3);
  EXPECT_LE(gale, 2.35);
  EXPECT_LE(rotor, 6.0);  // without the governor such flights reach 15-20 m/s (the closed-loop test)
}

}  // namespace
}  // namespace skyforge::sim
