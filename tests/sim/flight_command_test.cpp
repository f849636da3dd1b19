// The flight command (skyforge/flight/flight_command.h), the one code the simulator and every
// exported controller share: the observation layout, the heading frame's yaw invariance, the
// action maps, the disturbance estimate, the speed governor and the rate limit against hand
// values; then in closed loop on the Skyforge arm's plant family: the speed bound under the
// most adversarial commands in calm air and in wind, and a zero action holding still.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <set>
#include <string>
#include <vector>

#include "skyforge/common/config.h"
#include "skyforge/flight/flight_params.h"
#include "skyforge/sim/env.h"
#include "test_util.h"

namespace skyforge::sim {
namespace {

using testing::experiment;
using testing::skyforge_experiment;

constexpr double kG = 9.81;
constexpr double kDeg = std::numbers::pi / 180.0;

skyforge_fc_params arm_params() { return flight_params(skyforge_experiment()); }

// Every combination of the layout's flags: indices 0..n-1 each used once, in the documented
// order, and the size the config layer reports.
TEST(FlightCommand, LayoutIsDenseOrderedAndMatchesTheConfig) {
  for (int frame = 0; frame < 2; ++frame)
    for (int accel = 0; accel < 2; ++accel)
      for (int hist = 0; hist <= SKYFORGE_FC_MAX_HISTORY; ++hist)
        for (int fine = 0; fine < 2; ++fine)
          for (int dist = 0; dist < 2; ++dist) {
            skyforge_fc_params p{};
            p.frame = frame;
            p.observe_acceleration = accel;
            p.history = hist;
            p.observe_fine_error = fine;
            p.observe_disturbance = dist;
            int index[SKYFORGE_FC_NUM_SLOTS];
            const int n = skyforge_fc_layout(&p, index);
            std::set<int> used;
            int last = -1;
            for (int k = 0; k < SKYFORGE_FC_NUM_SLOTS; ++k) {
              if (index[k] < 0) continue;
              used.insert(index[k]);
            }
            EXPECT_EQ(static_cast<int>(used.size()), n);
            EXPECT_EQ(*used.rbegin(), n - 1);
            // Order: a, d, v, roll, pitch, (yaw), z, h1.., fine, e.
            for (int slot : {SKYFORGE_FC_AX, SKYFORGE_FC_AY, SKYFORGE_FC_AZ, SKYFORGE_FC_DX, SKYFORGE_FC_DY,
                             SKYFORGE_FC_DZ, SKYFORGE_FC_VX, SKYFORGE_FC_VY, SKYFORGE_FC_VZ, SKYFORGE_FC_ROLL,
                             SKYFORGE_FC_PITCH, SKYFORGE_FC_YAW, SKYFORGE_FC_Z, SKYFORGE_FC_H1_ROLL,
                             SKYFORGE_FC_H1_PITCH, SKYFORGE_FC_H1_THRUST, SKYFORGE_FC_H2_ROLL, SKYFORGE_FC_H2_PITCH,
                             SKYFORGE_FC_H2_THRUST, SKYFORGE_FC_H3_ROLL, SKYFORGE_FC_H3_PITCH, SKYFORGE_FC_H3_THRUST,
                             SKYFORGE_FC_FINE_DX, SKYFORGE_FC_FINE_DY, SKYFORGE_FC_FINE_DZ, SKYFORGE_FC_DIST_X,
                             SKYFORGE_FC_DIST_Y, SKYFORGE_FC_DIST_Z}) {
              if (index[slot] < 0) continue;
              EXPECT_EQ(index[slot], last + 1) << "slot " << slot;
              last = index[slot];
            }
            EXPECT_EQ(index[SKYFORGE_FC_YAW] >= 0, frame == SKYFORGE_FC_WORLD);
            EXPECT_EQ(index[SKYFORGE_FC_DIST_X] >= 0, dist && accel);
          }
  // The paper's 13 inputs (10 without accelerations) and the Skyforge arm's 25.
  EXPECT_EQ(observation_dim(experiment().env()), 13);
  EXPECT_EQ(observation_dim(experiment({"env { observe_acceleration: false }"}).env()), 10);
  const skyforge_fc_params arm = arm_params();
  EXPECT_EQ(skyforge_fc_obs_dim(&arm), 3 + 3 + 3 + 2 + 1 + 6 + 3 + 3);
  EXPECT_EQ(observation_dim(skyforge_experiment().env()), skyforge_fc_obs_dim(&arm));
}

// The proto mirror lists every field of the struct, by name, and round-trips it.
TEST(FlightCommand, ParamsRoundTripThroughTheSnapshotMessage) {
  const skyforge_fc_params p = arm_params();
  const config::FlightCommand m = to_proto(p);
  EXPECT_EQ(m.GetDescriptor()->field_count(), static_cast<int>(flight_fields().size()));
  const skyforge_fc_params q = from_proto(m);
  EXPECT_EQ(first_difference(p, q), "");
  skyforge_fc_params r = q;
  r.governor_lead += 0.1;
  EXPECT_EQ(first_difference(p, r), "governor_lead");
}

// A random measured state in the world.
struct State {
  double pos[3], vel[3], acc[3], rpy[3], target[3];
};
State random_state(Rng& rng) {
  State s;
  for (int i = 0; i < 3; ++i) {
    s.pos[i] = rng.uniform(-2, 2) + (i == 2 ? 2.0 : 0.0);
    s.vel[i] = rng.uniform(-1.5, 1.5);
    s.acc[i] = rng.uniform(-3, 3);
    s.target[i] = rng.uniform(-2, 2) + (i == 2 ? 2.0 : 0.0);
  }
  s.rpy[0] = rng.uniform(-0.5, 0.5);
  s.rpy[1] = rng.uniform(-0.5, 0.5);
  s.rpy[2] = rng.uniform(-3.1, 3.1);
  return s;
}

// The same state with the world turned about z by theta (positions, velocities, accelerations
// and targets rotated, the yaw increased).
State rotated(const State& s, double theta) {
  State r = s;
  const double c = std::cos(theta), sn = std::sin(theta);
  auto rot = [&](const double in[3], double out[3]) {
    out[0] = c * in[0] - sn * in[1];
    out[1] = sn * in[0] + c * in[1];
    out[2] = in[2];
  };
  rot(s.pos, r.pos);
  rot(s.vel, r.vel);
  rot(s.acc, r.acc);
  rot(s.target, r.target);
  r.rpy[2] = s.rpy[2] + theta;
  return r;
}

// Rotating the world about z changes nothing the policy sees in the HEADING frame (the heading
// is taken from the first observation), and the command's roll, pitch are the same while its
// yaw setpoint turns with the world. In the WORLD frame the observation does change.
TEST(FlightCommand, HeadingFrameIsYawInvariant) {
  const skyforge_fc_params p = arm_params();
  const int n = skyforge_fc_obs_dim(&p);
  Rng rng(11);
  double worst = 0.0;
  for (int k = 0; k < 2000; ++k) {
    const State s = random_state(rng);
    const double theta = rng.uniform(-3.14, 3.14);
    const State r = rotated(s, theta);
    skyforge_fc_state a, b;
    skyforge_fc_reset(&p, &a, 0.12);
    skyforge_fc_reset(&p, &b, 0.12);
    std::vector<float> oa(static_cast<std::size_t>(n)), ob(static_cast<std::size_t>(n));
    // Two observations each: the first takes the heading and starts the estimate.
    for (int rep = 0; rep < 2; ++rep) {
      skyforge_fc_observe(&p, &a, s.pos, s.vel, s.acc, s.rpy, s.target, 0.12, oa.data());
      skyforge_fc_observe(&p, &b, r.pos, r.vel, r.acc, r.rpy, r.target, 0.12, ob.data());
    }
    for (int i = 0; i < n; ++i) worst = std::max(worst, static_cast<double>(std::abs(oa[static_cast<std::size_t>(i)] - ob[static_cast<std::size_t>(i)])));
    const float action[3] = {static_cast<float>(rng.uniform(-1, 1)), static_cast<float>(rng.uniform(-1, 1)),
                             static_cast<float>(rng.uniform(-1, 1))};
    double ca[4], cb[4];
    skyforge_fc_command(&p, oa.data(), action, 0.12, ca);
    skyforge_fc_command(&p, ob.data(), action, 0.12, cb);
    for (int i = 0; i < 4; ++i) ASSERT_NEAR(ca[i], cb[i], 2e-4) << k << " " << i;
    EXPECT_NEAR(std::remainder(b.yaw_setpoint - a.yaw_setpoint - theta, 2 * std::numbers::pi), 0.0, 1e-9);
  }
  EXPECT_LT(worst, 2e-5);  // float rounding of the rotated inputs only
  skyforge_fc_params world = p;
  world.frame = SKYFORGE_FC_WORLD;
  skyforge_fc_state a, b;
  skyforge_fc_reset(&world, &a, 0.1);
  skyforge_fc_reset(&world, &b, 0.1);
  const State s = random_state(rng), r = rotated(s, 1.0);
  std::vector<float> oa(static_cast<std::size_t>(skyforge_fc_obs_dim(&world))), ob(oa.size());
  skyforge_fc_observe(&world, &a, s.pos, s.vel, s.acc, s.rpy, s.target, 0.1, oa.data());
  skyforge_fc_observe(&world, &b, r.pos, r.vel, r.acc, r.rpy, r.target, 0.1, ob.data());
  EXPECT_NE(oa, ob);
}

// In the HEADING frame the tilt observed is the thrust axis's, as the roll and pitch that give it
// at the held heading: for a level heading-aligned vehicle the Euler angles themselves.
TEST(FlightCommand, HeadingFrameObservesTheThrustAxisTilt) {
  const skyforge_fc_params p = arm_params();
  int index[SKYFORGE_FC_NUM_SLOTS];
  const int n = skyforge_fc_layout(&p, index);
  std::vector<float> o(static_cast<std::size_t>(n));
  skyforge_fc_state s;
  skyforge_fc_reset(&p, &s, 0.1);
  const double z[3] = {0, 0, 1}, rpy[3] = {0.1, -0.2, 0.7};
  skyforge_fc_observe(&p, &s, z, z, z, rpy, z, 0.1, o.data());
  EXPECT_NEAR(o[static_cast<std::size_t>(index[SKYFORGE_FC_ROLL])], 0.1, 1e-6);
  EXPECT_NEAR(o[static_cast<std::size_t>(index[SKYFORGE_FC_PITCH])], -0.2, 1e-6);
  EXPECT_DOUBLE_EQ(s.yaw_setpoint, 0.7);
  // The heading stays; a yaw that wandered by 0.3 rad leaves the tilt's direction in the world.
  const double wandered[3] = {0.1, -0.2, 1.0};
  double b[3];
  skyforge_fc_axis(0.1, -0.2, 0.3, b);  // the body z axis relative to the heading
  double want_roll, want_pitch;
  skyforge_fc_attitude_for(b, 0.0, &want_roll, &want_pitch);
  skyforge_fc_observe(&p, &s, z, z, z, wandered, z, 0.1, o.data());
  EXPECT_NEAR(o[static_cast<std::size_t>(index[SKYFORGE_FC_ROLL])], want_roll, 1e-6);
  EXPECT_NEAR(o[static_cast<std::size_t>(index[SKYFORGE_FC_PITCH])], want_pitch, 1e-6);
}

// The disturbance estimate: the first observation after a reset sets it to acc - T b / m, each
// later one moves it a fraction dt / disturbance_time of the way to the new residual.
TEST(FlightCommand, DisturbanceEstimateIsAFirstOrderFilterOfTheResidual) {
  const skyforge_fc_params p = arm_params();
  int index[SKYFORGE_FC_NUM_SLOTS];
  const int n = skyforge_fc_layout(&p, index);
  std::vector<float> o(static_cast<std::size_t>(n));
  const double m = 0.12, hover = m * kG;
  skyforge_fc_state s;
  skyforge_fc_reset(&p, &s, m);
  EXPECT_NEAR(skyforge_fc_thrust_of(&p, s.history[0][2], m), hover, 1e-12);
  const double pos[3] = {0, 0, 1}, level[3] = {0, 0, 0};
  const double acc[3] = {0.5, 0.0, -1.0};  // level at hover thrust, pushed +x and sinking
  skyforge_fc_observe(&p, &s, pos, level, acc, level, pos, m, o.data());
  EXPECT_NEAR(s.disturbance[0], 0.5, 1e-12);
  EXPECT_NEAR(s.disturbance[2], -1.0 - kG, 1e-12);
  const double calm[3] = {0, 0, 0};
  skyforge_fc_observe(&p, &s, pos, level, calm, level, pos, m, o.data());
  const double beta = p.dt / p.disturbance_time;
  EXPECT_NEAR(s.disturbance[0], 0.5 * (1 - beta), 1e-12);
  EXPECT_NEAR(s.disturbance[2], -kG - 1.0 * (1 - beta), 1e-12);
  EXPECT_NEAR(o[static_cast<std::size_t>(index[SKYFORGE_FC_DIST_Z])], s.disturbance[2], 1e-5);
}

// The acceleration action against hand values: 0 with the estimate of gravity alone is a level
// hover at m g; a forward push of the full bound tilts at atan(max_accel_xy / g) (35 deg at
// 6.868 m/s^2); an estimated headwind of 1 m/s^2 is leaned into with f = m (a - e).
TEST(FlightCommand, AccelerationActionAgainstTheEstimate) {
  const skyforge_fc_params p = arm_params();
  int index[SKYFORGE_FC_NUM_SLOTS];
  const int n = skyforge_fc_layout(&p, index);
  std::vector<float> o(static_cast<std::size_t>(n), 0.0f);
  const double m = 0.1;
  o[static_cast<std::size_t>(index[SKYFORGE_FC_DIST_Z])] = static_cast<float>(-kG);
  for (int h = 0; h < 2; ++h)  // the history at hover
    o[static_cast<std::size_t>(index[h == 0 ? SKYFORGE_FC_H1_THRUST : SKYFORGE_FC_H2_THRUST])] = 0.0f;
  double c[4];
  const float zero[3] = {0, 0, 0};
  skyforge_fc_command(&p, o.data(), zero, m, c);
  EXPECT_NEAR(c[0], 0.0, 1e-12);
  EXPECT_NEAR(c[1], 0.0, 1e-12);
  EXPECT_NEAR(c[3], m * static_cast<double>(static_cast<float>(kG)), 1e-9);
  // Forward at the bound: roll 0, pitch = atan(6.868 / 9.81), beyond the rate limit from level
  // (one period allows 220 deg/s * 0.04 s = 8.8 deg).
  const float forward[3] = {0, 1, 0};
  skyforge_fc_params free_rate = p;
  free_rate.max_tilt_rate = 0;
  free_rate.max_thrust_rate = 0;
  free_rate.max_speed = 0;
  skyforge_fc_command(&free_rate, o.data(), forward, m, c);
  EXPECT_NEAR(c[1], std::atan(p.max_accel_xy / static_cast<double>(static_cast<float>(kG))), 1e-6);
  EXPECT_NEAR(c[1], 35 * kDeg, 0.01 * kDeg);
  skyforge_fc_command(&p, o.data(), forward, m, c);
  EXPECT_NEAR(c[1], p.max_tilt_rate * p.dt, 1e-9);  // rate-limited
  // A headwind estimate of -1 m/s^2 along x: f = m (0 - e) = (0.1, 0, m g): pitch atan(1 / g).
  o[static_cast<std::size_t>(index[SKYFORGE_FC_DIST_X])] = -1.0f;
  skyforge_fc_command(&free_rate, o.data(), zero, m, c);
  EXPECT_NEAR(c[1], std::atan2(1.0, static_cast<double>(static_cast<float>(kG))), 1e-6);
  EXPECT_NEAR(c[3], m * std::hypot(1.0, static_cast<double>(static_cast<float>(kG))), 1e-6);
}

// The rate limit: from any flown command the next moves its tilt by at most max_tilt_rate * dt
// (as a vector) and its thrust by at most max_thrust_rate * dt, whatever the action.
TEST(FlightCommand, RateLimitBoundsEveryStep) {
  const skyforge_fc_params p = arm_params();
  int index[SKYFORGE_FC_NUM_SLOTS];
  const int n = skyforge_fc_layout(&p, index);
  Rng rng(5);
  std::vector<float> o(static_cast<std::size_t>(n), 0.0f);
  for (int k = 0; k < 5000; ++k) {
    for (float& x : o) x = static_cast<float>(rng.uniform(-1, 1));
    o[static_cast<std::size_t>(index[SKYFORGE_FC_DIST_Z])] = static_cast<float>(rng.uniform(-12, -8));
    const float a[3] = {rng.uniform01() < 0.5f ? -1.0f : 1.0f, rng.uniform01() < 0.5f ? -1.0f : 1.0f,
                        static_cast<float>(rng.uniform(-1, 1))};
    double c[4];
    skyforge_fc_command(&p, o.data(), a, 0.12, c);
    const double r0 = p.max_tilt * o[static_cast<std::size_t>(index[SKYFORGE_FC_H1_ROLL])];
    const double p0 = p.max_tilt * o[static_cast<std::size_t>(index[SKYFORGE_FC_H1_PITCH])];
    const double t0 = skyforge_fc_thrust_of(&p, o[static_cast<std::size_t>(index[SKYFORGE_FC_H1_THRUST])], 0.12);
    ASSERT_LE(std::hypot(c[0] - r0, c[1] - p0), p.max_tilt_rate * p.dt + 1e-12) << k;
    ASSERT_LE(std::abs(c[3] - t0), p.max_thrust_rate * p.dt + 1e-12) << k;
  }
}

// The governor: a command that keeps the lead velocity inside the barrier passes bit for bit;
// at the bound, full forward acceleration is cut to the command that puts w_next on the sphere
// |w_next| = max_speed (here w = v = 2 m/s along x, so the forward push is taken out).
TEST(FlightCommand, GovernorPassesInsideAndProjectsAtTheBound) {
  skyforge_fc_params p = arm_params();
  p.max_tilt_rate = 0;
  p.max_thrust_rate = 0;
  int index[SKYFORGE_FC_NUM_SLOTS];
  const int n = skyforge_fc_layout(&p, index);
  std::vector<float> o(static_cast<std::size_t>(n), 0.0f);
  o[static_cast<std::size_t>(index[SKYFORGE_FC_DIST_Z])] = static_cast<float>(-kG);
  const double m = 0.1;
  const float forward[3] = {0, 0.5f, 0};
  double free_cmd[4], gov[4];
  skyforge_fc_params off = p;
  off.max_speed = 0;
  skyforge_fc_command(&off, o.data(), forward, m, free_cmd);
  skyforge_fc_command(&p, o.data(), forward, m, gov);  // at rest: inside
  for (int i = 0; i < 4; ++i) EXPECT_EQ(free_cmd[i], gov[i]);
  o[static_cast<std::size_t>(index[SKYFORGE_FC_VX])] = 2.0f;  // at the bound, not accelerating
  skyforge_fc_command(&p, o.data(), forward, m, gov);
  double f[3];
  skyforge_fc_axis(gov[0], gov[1], 0.0, f);
  for (double& x : f) x *= gov[3];
  const double wn[3] = {2.0 + p.dt * f[0] / m, p.dt * f[1] / m, p.dt * (f[2] / m - static_cast<double>(static_cast<float>(kG)))};
  EXPECT_NEAR(std::sqrt(wn[0] * wn[0] + wn[1] * wn[1] + wn[2] * wn[2]), 2.0, 1e-9);
  EXPECT_LT(gov[1], 0.02);  // no more forward tilt
}

// ---------------------------------------------------------------------------------------------
// Closed loop on the Skyforge arm's plant family.

constexpr const char* kCalm = "curriculum { stage { name: \"calm\" } }";
constexpr const char* kGale =
    "curriculum { stage { name: \"gale\" wind { steady_speed { lo: 3 hi: 3 } gust_std: 1.05 gust_time_constant: 1 "
    "gust_vertical_fraction: 0.3 } } }";

// The most adversarial controller: 1,000 s of bang-bang actions (a new corner of the action
// cube on 30 % of the steps, a random action on 10 %), each episode of 20 s a new vehicle from
// the family. Returns the peak speed.
double bang_bang_peak(const std::vector<std::string>& sets) {
  std::vector<std::string> all{"env { task { max_distance: 100000 time_limit_per_waypoint: 20 crash_height: -1e6 } }"};
  all.insert(all.end(), sets.begin(), sets.end());
  EnvModel m(skyforge_experiment(all));
  EnvState s;
  Rng rng(3);
  ResetOptions opt;
  opt.start = Vec3(0, 0, 500);
  opt.waypoints = {Vec3(0, 0, 501)};
  std::vector<float> obs(static_cast<std::size_t>(m.obs_dim()));
  double peak = 0;
  std::array<float, 3> a{0, 0, 0};
  for (int episode = 0; episode < 50; ++episode) {
    m.reset(m.num_stages() - 1, opt, s, rng);
    m.observe(s, rng, obs);
    while (s.end == EpisodeEnd::kNone) {
      if (rng.uniform01() < 0.3)
        for (auto& x : a) x = rng.uniform01() < 0.5 ? -1.f : 1.f;
      if (rng.uniform01() < 0.1)
        for (auto& x : a) x = static_cast<float>(rng.uniform(-1, 1));
      m.step(a, s, rng);
      m.observe(s, rng, obs);
      peak = std::max(peak, s.vehicle.velocity.norm());
    }
  }
  return peak;
}

TEST(FlightCommand, SpeedBoundHoldsOnThePlantFamilyCalmAndInWind) {
  const double calm = bang_bang_peak({kCalm}), gale = bang_bang_peak({kGale});
  const double nominal = bang_bang_peak(
      {kCalm, "sim { plant { attitude_response { lo: 0.154 hi: 0.154 } motor_time_constant { lo: 0.03 hi: 0.03 } "
              "command_latency { lo: 0 hi: 0 } mass_scale { lo: 1 hi: 1 } thrust_coeff_scale { lo: 1 hi: 1 } } }"});
  const double slow = bang_bang_peak(
      {kCalm, "sim { plant { attitude_response { lo: 0.3 hi: 0.3 } command_latency { lo: 2 hi: 2 } } }"});
  const double off = bang_bang_peak({kCalm, "env { speed_governor_rate: 0 }"});
  std::printf("peak speed over 1000 s of bang-bang actions: family %.3f m/s calm, %.3f m/s in 3 m/s wind; nominal "
              "plant %.3f; 0.3 s attitude loop with 2 periods of latency %.3f; without the governor %.2f m/s\n",
              calm, gale, nominal, slow, off);
  EXPECT_GT(off, 5.0);
  EXPECT_LE(nominal, 2.1);
  // The bound is soft where the governor's prediction is wrong: the worst calm episodes are plants
  // with two periods of command latency climbing at full thrust (measured 2.29 m/s; 2.72 in the
  // gale, whose gusts push on their own faster than the 0.3 s estimate follows).
  EXPECT_LE(calm, 2.4);
  EXPECT_LE(gale, 2.85);
  EXPECT_LE(slow, 2.4);
}

// A zero action asks for zero acceleration against the estimate: a vehicle 30 % heavier than
// the model leaving the hand at the model's hover thrust, or one in a steady 2 m/s wind, picks up
// some speed while the estimate (0.3 s) takes the difference in, then stops accelerating. (So a
// policy's hover is its own business, not the flight command's.)
TEST(FlightCommand, ZeroActionStopsAcceleratingAgainstMassErrorAndWind) {
  for (const char* extra : {"sim { plant { mass_scale { lo: 1.3 hi: 1.3 } } } curriculum { stage { name: \"calm\" } }",
                            "curriculum { stage { name: \"w\" wind { steady_speed { lo: 2 hi: 2 } } } }"}) {
    SCOPED_TRACE(extra);
    EnvModel m(skyforge_experiment({extra, "env { task { max_distance: 1000 } }"}));
    EnvState s;
    Rng rng(1);
    ResetOptions opt;
    opt.start = Vec3(0, 0, 20);
    opt.waypoints = {Vec3(0, 0, 50)};  // far: the episode does not end
    m.reset(m.num_stages() - 1, opt, s, rng);
    std::vector<float> obs(static_cast<std::size_t>(m.obs_dim()));
    m.observe(s, rng, obs);
    const std::array<float, 3> zero{0, 0, 0};
    Vec3 v3 = Vec3::Zero();
    for (int k = 1; k <= 125; ++k) {
      m.step(zero, s, rng);
      m.observe(s, rng, obs);
      if (k == 75) v3 = s.vehicle.velocity;
    }
    ASSERT_EQ(s.end, EpisodeEnd::kNone);
    std::printf("zero action: %.3f m/s after 3 s, %.3f m/s after 5 s\n", v3.norm(), s.vehicle.velocity.norm());
    EXPECT_LT(v3.norm(), 1.5);  // measured: 1.03 m/s (mass), 0.72 m/s (wind)
    EXPECT_LT((s.vehicle.velocity - v3).norm(), 0.05);
  }
}

}  // namespace
}  // namespace skyforge::sim
