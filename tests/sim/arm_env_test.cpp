// The Skyforge arm's terms of the MDP (docs/SIMULATOR.md, "Two arms"), each against values
// worked out by hand: settled arrival (dwell), success that does not terminate, the tilt disc,
// the hover-centred thrust map, rotor + body drag and anisotropic gusts, extrusion from the first
// waypoint, payload inertia, start velocity, the earlier-stage mix, holding after success and the
// fine-scale error observation. Guidance model throughout (its roll/pitch loop is critically
// damped: no overshoot), unless said otherwise.
//
// These tests are about the mechanisms, so each pins what its hand values depend on (arm() below:
// the time base and the arrival criterion; the envelope where it matters) rather than take
// whatever the arm is tuned to today.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <vector>

#include "skyforge/sim/batch_env.h"
#include "skyforge/sim/env.h"
#include "skyforge/sim/rotor_model.h"
#include "test_util.h"

namespace skyforge::sim {
namespace {

using testing::kNoDrag;
using testing::skyforge_experiment;

// The Skyforge arm's task on its earlier mechanics (testing::legacy_mechanics: guidance model,
// world-frame attitude actions) at dt 0.01 s (10 substeps), arrival = 0.5 s held within 0.05 m
// below 0.1 m/s, success not terminal and not held on to, then `sets`.
config::Experiment arm(std::vector<std::string> sets = {}) {
  std::vector<std::string> all{
      testing::legacy_mechanics(),
      "sim { dt: 0.01 substeps: 10 } env { task { success_tolerance: 0.05 success_speed: 0.1 dwell_time: 0.5 "
      "success_terminates: false hold_after_success: false } }"};
  for (auto& x : sets) all.push_back(std::move(x));
  return skyforge_experiment(all);
}

// The envelope the tilt tests are about: the disc of 35 deg.
constexpr const char* kDisc35 = "env { tilt_limit: DISC max_tilt_command: 0.6108652381980153 }";

constexpr double kG = 9.81;
constexpr double kDeg = std::numbers::pi / 180.0;

std::array<float, 3> hover_action(const EnvModel& m, double mass) {
  AttitudeCommand c;
  c.thrust = mass * kG;
  return m.unscale_action(c);
}

// ---------------------------------------------------------------------------------------------
// Settled arrival: task.dwell_time 0.5 s (50 steps of 0.01 s) inside 0.05 m below 0.1 m/s.
// With drag off, level attitude and the hover thrust, the vehicle coasts at exactly the velocity
// it is given (the float hover action is off by < 1e-7 N: < 1 um over the runs below).

struct Coast {
  EnvModel m;
  EnvState s;
  Rng rng{1};
  Vec3 target{0.0, 0.0, 1.5};
  explicit Coast(const config::Experiment& cfg) : m(cfg) {}
  void start(const Vec3& offset, const Vec3& velocity, std::vector<Vec3> waypoints = {}, bool test_mode = false) {
    ResetOptions opt;
    opt.test_mode = test_mode;
    opt.start = target + offset;
    opt.waypoints = waypoints.empty() ? std::vector<Vec3>{target} : waypoints;
    m.reset(0, opt, s, rng);
    s.vehicle.velocity = velocity;
  }
  StepResult step() { return m.step(hover_action(m, s.mass), s, rng); }
};

TEST(Dwell, StepsFromTheConfig) {
  EXPECT_EQ(EnvModel(arm()).dwell_steps(), 50);  // 0.5 s / 0.01 s
  EXPECT_EQ(EnvModel(arm({"env { task { dwell_time: 0 } }"})).dwell_steps(), 1);
  EXPECT_EQ(EnvModel(arm({"env { task { dwell_time: 0.123 } }"})).dwell_steps(), 13);  // ceil
  EXPECT_EQ(EnvModel(testing::experiment()).dwell_steps(), 1);  // the paper: the first step inside
}

TEST(Dwell, PassThroughAtSpeedIsNotReached) {
  Coast c(arm({kNoDrag}));
  c.start(Vec3(-0.3, 0, 0), Vec3(0.5, 0, 0));  // straight through the centre at 0.5 m/s
  double closest = 1e9;
  for (int k = 1; k <= 120; ++k) {
    const StepResult r = c.step();
    closest = std::min(closest, r.distance);
    ASSERT_FALSE(r.waypoint_reached) << k;
    ASSERT_EQ(c.s.hold_steps, 0) << k;
    ASSERT_EQ(r.end, EpisodeEnd::kNone) << k;
  }
  EXPECT_LT(closest, 1e-6);  // it was at the target (step 60)
}

TEST(Dwell, SlowButBriefPassIsNotReachedWhereThePapersCriterionWouldCount) {
  // 0.08 m/s (below success_speed) along x, 0.048 m off the centre line: inside the 0.05 m ball
  // while |x| <= sqrt(0.05^2 - 0.048^2) = 0.014 m. From x = -0.1 m at 0.0008 m per step that is
  // steps 108 (x = -0.0136) to 142 (x = +0.0136): 35 steps, short of 50.
  const Vec3 offset(-0.1, 0.048, 0), v(0.08, 0, 0);
  Coast c(arm({kNoDrag}));
  c.start(offset, v);
  int max_hold = 0, first_inside = -1;
  for (int k = 1; k <= 250; ++k) {
    const StepResult r = c.step();
    ASSERT_FALSE(r.waypoint_reached) << k;
    if (c.s.hold_steps > 0 && first_inside < 0) first_inside = k;
    max_hold = std::max(max_hold, c.s.hold_steps);
  }
  EXPECT_EQ(first_inside, 108);
  EXPECT_EQ(max_hold, 35);
  EXPECT_EQ(c.s.hold_steps, 0);  // left the ball: the hold is gone
  EXPECT_EQ(c.s.end, EpisodeEnd::kNone);

  // dwell_time 0 (the paper's criterion at this tolerance): the first step inside counts, and
  // the settled and crossing errors are that step's distance, sqrt(0.0136^2 + 0.048^2).
  Coast p(arm({kNoDrag, "env { task { dwell_time: 0 } }"}));
  p.start(offset, v);
  for (int k = 1; k <= 108; ++k) {
    const StepResult r = p.step();
    if (k < 108) {
      ASSERT_FALSE(r.waypoint_reached) << k;
      continue;
    }
    ASSERT_TRUE(r.waypoint_reached);
    EXPECT_NEAR(r.settled_error, std::hypot(0.0136, 0.048), 1e-6);
    EXPECT_EQ(r.settled_error, r.crossing_error);
    EXPECT_EQ(r.end, EpisodeEnd::kSuccess);
  }
}

TEST(Dwell, HoldOfFiftyStepsIsReachedWithSettledAndCrossingErrors) {
  // From 0.04 m out, drifting in at 0.05 m/s: d_k = 0.04 - 0.0005 k after step k. The hold
  // starts at step 1 (d = 0.0395: the crossing error) and completes at step 50; the settled
  // error is the mean over the hold, 0.04 - 0.0005 * 25.5 = 0.02725 m.
  Coast c(arm({kNoDrag}));
  c.start(Vec3(0.04, 0, 0), Vec3(-0.05, 0, 0));
  for (int k = 1; k < 50; ++k) {
    const StepResult r = c.step();
    ASSERT_FALSE(r.waypoint_reached) << k;
    ASSERT_EQ(c.s.hold_steps, k);
    ASSERT_NEAR(r.distance, 0.04 - 0.0005 * k, 1e-6);
  }
  const StepResult r = c.step();
  ASSERT_TRUE(r.waypoint_reached);
  EXPECT_NEAR(r.crossing_error, 0.0395, 1e-6);
  EXPECT_NEAR(r.settled_error, 0.02725, 1e-6);
  EXPECT_NEAR(r.distance, 0.015, 1e-6);
  EXPECT_EQ(r.end, EpisodeEnd::kSuccess);
}

TEST(Dwell, LeavingTheBallOrSpeedingUpResetsTheHold) {
  Coast c(arm({kNoDrag}));
  c.start(Vec3(0.03, 0, 0), Vec3::Zero());  // at rest 3 cm from the target
  for (int k = 1; k <= 30; ++k) ASSERT_FALSE(c.step().waypoint_reached);
  EXPECT_EQ(c.s.hold_steps, 30);
  c.s.vehicle.position = c.target + Vec3(0.06, 0, 0);  // out of the ball for one step
  EXPECT_FALSE(c.step().waypoint_reached);
  EXPECT_EQ(c.s.hold_steps, 0);
  c.s.vehicle.position = c.target + Vec3(0.03, 0, 0);
  for (int k = 1; k <= 20; ++k) ASSERT_FALSE(c.step().waypoint_reached);
  EXPECT_EQ(c.s.hold_steps, 20);
  c.s.vehicle.velocity = Vec3(0.15, 0, 0);  // inside (3.15 cm after the step) but too fast
  EXPECT_FALSE(c.step().waypoint_reached);
  EXPECT_EQ(c.s.hold_steps, 0);
  c.s.vehicle.velocity = Vec3::Zero();
  c.s.vehicle.position = c.target + Vec3(0.03, 0, 0);
  // A fresh hold needs all 50 steps again (20 + 30 before the breaks do not add up).
  for (int k = 1; k < 50; ++k) ASSERT_FALSE(c.step().waypoint_reached) << k;
  const StepResult r = c.step();
  ASSERT_TRUE(r.waypoint_reached);
  EXPECT_EQ(c.s.steps, 30 + 1 + 20 + 1 + 50);
  EXPECT_NEAR(r.settled_error, 0.03, 1e-6);
  EXPECT_NEAR(r.crossing_error, 0.03, 1e-6);
}

TEST(Dwell, EachWaypointNeedsItsOwnHold) {
  // Two waypoints 2 cm apart, the drone at rest between them (1 cm from each): the first is
  // reached after 50 steps, the second after 50 more (the hold restarts at the new target).
  Coast c(arm({kNoDrag}));
  const Vec3 w0 = c.target, w1 = c.target + Vec3(0.02, 0, 0);
  c.start(Vec3(0.01, 0, 0), Vec3::Zero(), {w0, w1});
  int reached = 0;
  std::vector<int> at;
  for (int k = 1; k <= 100; ++k) {
    const StepResult r = c.step();
    if (r.waypoint_reached) {
      ++reached;
      at.push_back(k);
      EXPECT_NEAR(r.settled_error, 0.01, 1e-6);
    }
  }
  EXPECT_EQ(reached, 2);
  EXPECT_EQ(at, (std::vector<int>{50, 100}));
  EXPECT_EQ(c.s.end, EpisodeEnd::kSuccess);
}

// ---------------------------------------------------------------------------------------------
// task.success_terminates false: the episode still ends at the last waypoint, but as a
// truncation (the learner bootstraps), not a terminal state.

TEST(SuccessTerminates, FalseEndsTheEpisodeAsATruncation) {
  for (const bool terminates : {false, true}) {
    Coast c(arm({kNoDrag, terminates ? "env { task { success_terminates: true } }" : ""}));
    c.start(Vec3(0.03, 0, 0), Vec3::Zero());
    StepResult r;
    for (int k = 1; k <= 50; ++k) r = c.step();
    EXPECT_EQ(r.end, EpisodeEnd::kSuccess) << terminates;
    EXPECT_EQ(c.s.end, EpisodeEnd::kSuccess);
    EXPECT_TRUE(r.done());
    EXPECT_EQ(r.terminated, terminates);
    EXPECT_EQ(r.truncated, !terminates);
    EXPECT_THROW(c.step(), std::logic_error);  // ended: reset first
  }
  // Crashes stay terminal under the arm.
  Coast c(arm({kNoDrag}));
  c.start(Vec3(0, 0, -1.35), Vec3(0, 0, -1));  // 0.15 m above the ground, falling at 1 m/s
  StepResult r;
  while (!r.done()) r = c.step();
  EXPECT_EQ(r.end, EpisodeEnd::kCrash);
  EXPECT_TRUE(r.terminated);
  EXPECT_FALSE(r.truncated);
}

TEST(SuccessTerminates, BatchEnvReportsTheTruncationAndTheSettledError) {
  const auto cfg = arm({kNoDrag});
  BatchEnv batch(cfg, 1, 3);
  ResetOptions opt;
  opt.start = Vec3(0.03, 0, 1.5);
  opt.waypoints = {Vec3(0, 0, 1.5)};
  batch.set_reset_options(opt);
  batch.reset_all();
  const auto h = hover_action(batch.model(), 0.1);
  BatchStep out;
  for (int k = 1; k <= 50; ++k) batch.step(h, out);
  ASSERT_EQ(out.finished.size(), 1u);
  EXPECT_EQ(out.finished[0].end, EpisodeEnd::kSuccess);
  EXPECT_NEAR(out.finished[0].settled_error, 0.03, 1e-6);
  EXPECT_EQ(out.truncated[0], 1);
  EXPECT_EQ(out.terminated[0], 0);
}

// task.hold_after_success: training episodes go on holding the last waypoint to the time limit
// and then count as a success (with the settled error of the hold that reached it); the test
// protocol still ends at the success.

TEST(HoldAfterSuccess, TrainingEpisodesHoldToTheTimeLimit) {
  Coast c(arm({kNoDrag, "env { task { hold_after_success: true time_limit_per_waypoint: 1 } }"}));
  c.start(Vec3(0.03, 0, 0), Vec3::Zero());
  int reached = 0;
  StepResult r;
  for (int k = 1; k <= 99; ++k) {
    r = c.step();
    reached += r.waypoint_reached;
    ASSERT_EQ(r.end, EpisodeEnd::kNone) << k;  // reached at step 50, held on
  }
  EXPECT_EQ(reached, 1);  // the last waypoint counts once
  c.s.vehicle.position = c.target + Vec3(0.02, 0, 0);  // the hold's error is what is reported, not the last step's
  r = c.step();  // step 100: the 1 s time limit
  EXPECT_EQ(r.end, EpisodeEnd::kSuccess);
  EXPECT_TRUE(r.truncated);  // the state still has value: bootstrap
  EXPECT_FALSE(r.terminated);
  EXPECT_NEAR(r.settled_error, 0.03, 1e-6);
  // Even where success is terminal, holding on to the time limit is a truncation.
  Coast t(arm({kNoDrag, "env { task { hold_after_success: true success_terminates: true time_limit_per_waypoint: 1 } }"}));
  t.start(Vec3(0.03, 0, 0), Vec3::Zero());
  for (int k = 1; k <= 100; ++k) r = t.step();
  EXPECT_EQ(r.end, EpisodeEnd::kSuccess);
  EXPECT_TRUE(r.truncated);
  EXPECT_FALSE(r.terminated);
  // The test protocol ends at the success (step 50).
  Coast p(arm({kNoDrag, "env { task { hold_after_success: true time_limit_per_waypoint: 1 } }"}));
  p.start(Vec3(0.03, 0, 0), Vec3::Zero(), {}, /*test_mode=*/true);
  for (int k = 1; k <= 50; ++k) r = p.step();
  EXPECT_EQ(r.end, EpisodeEnd::kSuccess);
  EXPECT_EQ(p.s.steps, 50);
}

// ---------------------------------------------------------------------------------------------
// env.observe_fine_error: tanh(d / fine_error_scale) per axis after the other entries.

TEST(FineError, ObservedAfterTheLastActionAsTanhOfTheScaledError) {
  EnvModel m(arm({"env { observe_fine_error: true fine_error_scale: 0.05 observe_last_action: true }"}));
  const int base = EnvModel(arm({"env { observe_fine_error: false observe_last_action: true }"})).obs_dim();
  ASSERT_EQ(m.obs_dim(), base + 3);
  const auto layout = m.observation_layout();
  ASSERT_EQ(layout.size(), static_cast<std::size_t>(m.obs_dim()));
  EXPECT_EQ(layout[layout.size() - 3], kObsFineDx);
  EXPECT_EQ(layout.back(), kObsFineDz);
  EnvState s;
  Rng rng(1);
  ResetOptions opt;
  opt.start = Vec3(1, 1, 1);
  opt.waypoints = {Vec3(1.03, 0.98, 1.1)};  // d = (0.03, -0.02, 0.1)
  m.reset(0, opt, s, rng);
  std::vector<float> o(static_cast<std::size_t>(m.obs_dim()));
  m.observe_true(s, o);
  const std::size_t f = static_cast<std::size_t>(m.obs_dim()) - 3;
  EXPECT_NEAR(o[f], std::tanh(0.6), 1e-6);
  EXPECT_NEAR(o[f + 1], std::tanh(-0.4), 1e-6);
  EXPECT_NEAR(o[f + 2], std::tanh(2.0), 1e-6);
  // And d itself where it always was.
  const auto dx = static_cast<std::size_t>(std::find(layout.begin(), layout.end(), kObsDx) - layout.begin());
  EXPECT_NEAR(o[dx], 0.03, 1e-6);
}

// ---------------------------------------------------------------------------------------------
// Envelope: env.tilt_limit DISC with max_tilt_command 35 deg.

TEST(TiltDisc, CommandedTiltNeverExceedsTheLimitAndTheMapIsOneToOne) {
  EnvModel m(arm({kDisc35}));
  const double limit = m.config().env().max_tilt_command();
  ASSERT_NEAR(limit, 35 * kDeg, 1e-15);
  const int n = 40;  // grid step 0.05, edges and corners included
  std::vector<std::array<double, 2>> images;
  double max_tilt = 0;
  for (int i = 0; i <= n; ++i)
    for (int j = 0; j <= n; ++j) {
      const std::array<float, 3> a{static_cast<float>(-1.0 + 2.0 * i / n), static_cast<float>(-1.0 + 2.0 * j / n), 0.0f};
      const auto c = m.clamp_action(a);
      const AttitudeCommand cmd = m.scale_action(a);
      EXPECT_NEAR(cmd.roll, limit * c[0], 1e-15);
      EXPECT_NEAR(cmd.pitch, limit * c[1], 1e-15);
      EXPECT_LE(std::hypot(c[0], c[1]), 1.0 + 1e-12);
      // Tilt of the thrust axis for ZYX roll, pitch (yaw 0): acos(cos roll cos pitch).
      const double tilt = std::acos(std::cos(cmd.roll) * std::cos(cmd.pitch));
      EXPECT_LE(tilt, limit + 1e-9) << a[0] << " " << a[1];
      EXPECT_NEAR(tilt, std::acos(body_z_from_euler(cmd.roll, cmd.pitch, 0).z()), 1e-7);
      max_tilt = std::max(max_tilt, tilt);
      // tilt_to_square inverts the disc map.
      const auto back = m.tilt_to_square(c[0], c[1]);
      EXPECT_NEAR(back[0], a[0], 1e-12);
      EXPECT_NEAR(back[1], a[1], 1e-12);
      images.push_back({c[0], c[1]});
    }
  EXPECT_NEAR(max_tilt, limit, 1e-12);  // reached on the axes: (1, 0) -> roll 35 deg
  // One to one: distinct grid points have distinct commands (no plateau where the square is
  // cut off). Along a ray the map shrinks by at most 1/sqrt(2) (at the diagonal), so no two
  // images of the 0.05 grid come closer than a few centimetres of the unit disc.
  double closest = 1e9;
  for (std::size_t p = 0; p < images.size(); ++p)
    for (std::size_t q = p + 1; q < images.size(); ++q)
      closest = std::min(closest, std::hypot(images[p][0] - images[q][0], images[p][1] - images[q][1]));
  EXPECT_GT(closest, 0.02);
  // Hand values: a corner goes to the disc's diagonal; (1, 0.5) along its ray to radius 1.
  const std::array<float, 3> corner{1, 1, 0}, ray{1, 0.5f, 0}, beyond{5, -5, 0};
  EXPECT_NEAR(m.clamp_action(corner)[0], 1 / std::sqrt(2.0), 1e-12);
  EXPECT_NEAR(m.clamp_action(corner)[1], 1 / std::sqrt(2.0), 1e-12);
  EXPECT_NEAR(m.clamp_action(ray)[0], 1 / std::sqrt(1.25), 1e-7);
  EXPECT_NEAR(m.clamp_action(ray)[1], 0.5 / std::sqrt(1.25), 1e-7);
  EXPECT_NEAR(m.clamp_action(beyond)[1], -1 / std::sqrt(2.0), 1e-12);  // clamped, then mapped
  // The corner command tilts acos(cos^2(35 deg / sqrt 2)) = 34.43 deg.
  const AttitudeCommand cc = m.scale_action(corner);
  EXPECT_NEAR(std::acos(std::cos(cc.roll) * std::cos(cc.pitch)), std::acos(std::pow(std::cos(limit / std::sqrt(2.0)), 2)),
              1e-12);
  // Wanted tilts outside the disc are scaled onto its edge; inside they round-trip.
  const auto out = m.tilt_to_square(3.0, 4.0);  // -> (0.6, 0.8) on the disc
  EXPECT_NEAR(m.clamp_action(std::array<float, 3>{static_cast<float>(out[0]), static_cast<float>(out[1]), 0})[0], 0.6, 1e-6);
  const auto in = m.tilt_to_square(0.3, -0.2);
  const auto rt = m.clamp_action(std::array<float, 3>{static_cast<float>(in[0]), static_cast<float>(in[1]), 0});
  EXPECT_NEAR(rt[0], 0.3, 1e-6);
  EXPECT_NEAR(rt[1], -0.2, 1e-6);
  // The paper's per-axis bound, for contrast: the corner tilts the thrust axis 90 deg.
  EnvModel paper(testing::experiment());
  const AttitudeCommand pc = paper.scale_action(corner);
  EXPECT_NEAR(std::acos(std::cos(pc.roll) * std::cos(pc.pitch)), 90 * kDeg, 1e-9);
}

TEST(TiltDisc, SaturatedActionsKeepTheActualTiltWithinTheLimit) {
  // Saturated roll/pitch (corners and edges of the square, switched every 0.25 s, through the
  // origin too) for 2 s; thrust near what holds height at 34 deg. The guidance model's roll and
  // pitch loops are PD with kp = 3402.97, kd = 116.67: damping ratio kd / (2 sqrt(kp)) =
  // 1.0000003 >= 1, so each angle approaches its command without overshoot, and while both
  // move from one bounded command to another the pair stays inside the disc (convexity), so
  // the thrust axis stays within the limit. The tolerance 1e-9 rad covers rounding only.
  const auto cfg = arm({kDisc35, "env { task { max_distance: 1000 time_limit_per_waypoint: 100 } }"});
  EnvModel m(cfg);
  const double limit = cfg.env().max_tilt_command();
  const auto& g = cfg.sim().airframe().guidance();
  ASSERT_GE(g.roll_kd() / (2 * std::sqrt(g.roll_kp())), 1.0);
  ASSERT_GE(g.pitch_kd() / (2 * std::sqrt(g.pitch_kp())), 1.0);
  EnvState s;
  Rng rng(5);
  ResetOptions opt;
  opt.start = Vec3(0, 0, 50);
  opt.waypoints = {Vec3(0, 0, 50)};
  m.reset(0, opt, s, rng);
  AttitudeCommand hold;
  hold.thrust = 0.1 * kG / std::cos(34 * kDeg);
  const float t = m.unscale_action(hold)[2];
  const std::vector<std::array<float, 3>> sequence = {{1, 1, t},  {-1, 1, t}, {-1, -1, t}, {1, -1, t},
                                                      {-1, 1, t}, {1, 0, t},  {0, 1, t},   {-1, -1, t}};
  double peak = 0;
  for (int k = 0; k < 200; ++k) {
    const StepResult r = m.step(sequence[static_cast<std::size_t>(k / 25)], s, rng);
    ASSERT_EQ(r.end, EpisodeEnd::kNone) << k;
    const Quat& q = s.vehicle.attitude;
    const double tilt = std::acos(std::clamp(1.0 - 2.0 * (q.x() * q.x() + q.y() * q.y()), -1.0, 1.0));
    EXPECT_LE(tilt, limit + 1e-9) << "step " << k;
    peak = std::max(peak, tilt);
  }
  EXPECT_GT(peak, limit - 0.1 * kDeg);  // it did fly at the envelope (the (1, 0) edge)
}

// ---------------------------------------------------------------------------------------------
// env.thrust_map HOVER_CENTERED: 0 is the dry airframe's hover thrust m g.

TEST(ThrustMap, HoverCenteredIsLinearOnEachSideOfTheHoverThrust) {
  EnvModel m(arm({"env { max_thrust_command: 3.5 thrust_map: HOVER_CENTERED }"}));
  const double hover = 0.1 * kG, t_max = 3.5;
  EXPECT_NEAR(m.thrust_of(0.0), hover, 1e-12);
  EXPECT_NEAR(m.thrust_of(-1.0), 0.0, 1e-12);
  EXPECT_NEAR(m.thrust_of(1.0), t_max, 1e-12);
  EXPECT_NEAR(m.thrust_of(-0.5), 0.5 * hover, 1e-12);
  EXPECT_NEAR(m.thrust_of(0.5), hover + 0.5 * (t_max - hover), 1e-12);
  for (int i = 0; i <= 40; ++i) {
    const double a = -1.0 + i / 20.0;
    EXPECT_NEAR(m.thrust_action(m.thrust_of(a)), a, 1e-12) << a;
  }
  EXPECT_EQ(m.thrust_action(10.0), 1.0);  // clamped
  EXPECT_EQ(m.thrust_action(-1.0), -1.0);
  EXPECT_NEAR(m.scale_action(std::array<float, 3>{0, 0, 0}).thrust, hover, 1e-12);
  // With 50 g of payload the hover command is (1.4715 - 0.981) / (3.5 - 0.981) = 0.19472.
  AttitudeCommand heavy;
  heavy.thrust = 0.15 * kG;
  EXPECT_NEAR(m.unscale_action(heavy)[2], (0.15 * kG - hover) / (t_max - hover), 1e-7);
  // An untrained (zero) policy hovers: no vertical acceleration at the dry mass.
  EnvState s;
  Rng rng(1);
  ResetOptions opt;
  opt.start = Vec3(0, 0, 1);
  opt.waypoints = {Vec3(1, 0, 1)};
  m.reset(0, opt, s, rng);
  EXPECT_NEAR(s.last_action[2], 0.0, 1e-12);  // the starting "last action" is the hover command
  for (int k = 0; k < 10; ++k) m.step(std::array<float, 3>{0, 0, 0}, s, rng);
  EXPECT_NEAR(s.vehicle.acceleration.z(), 0.0, 1e-9);
  // The paper's linear map, for contrast: a = 0 is half of max_thrust_command.
  EnvModel linear(arm({"env { max_thrust_command: 3.5 thrust_map: LINEAR }"}));
  EXPECT_NEAR(linear.thrust_of(0.0), 1.75, 1e-12);
  EXPECT_NEAR(linear.thrust_of(-1.0), 0.0, 1e-12);
  EXPECT_NEAR(linear.thrust_of(1.0), 3.5, 1e-12);
}

// ---------------------------------------------------------------------------------------------
// Drag and gusts of the printer_100g airframe (drag_linear 0.02 N s/m, drag_quadratic
// 0.006 N s^2/m^2).

TEST(Drag, PrinterAirframeRotorAndBodyDrag) {
  const auto cfg = arm();
  const config::Airframe& af = cfg.sim().airframe();
  ASSERT_DOUBLE_EQ(af.drag_linear(), 0.02);
  ASSERT_DOUBLE_EQ(af.drag_quadratic(), 0.006);
  // 4 m/s of air speed: 0.02 * 4 + 0.006 * 16 = 0.176 N against the air-relative velocity.
  const Vec3 f = drag_force(af, Vec3(4, 0, 0), Vec3::Zero());
  EXPECT_NEAR(f.x(), -0.176, 1e-12);
  EXPECT_NEAR(f.y(), 0.0, 1e-15);
  const Vec3 downwind = drag_force(af, Vec3(1, 0, 0), Vec3(-3, 0, 0));  // 1 m/s into a 3 m/s headwind
  EXPECT_NEAR(downwind.x(), -0.176, 1e-12);
  const Vec3 slanted = drag_force(af, Vec3(0, 2.4, 3.2), Vec3::Zero());  // |v| = 4
  EXPECT_NEAR(slanted.y(), -0.176 * 0.6, 1e-12);
  EXPECT_NEAR(slanted.z(), -0.176 * 0.8, 1e-12);
  EXPECT_EQ(drag_force(af, Vec3(2, 1, 0), Vec3(2, 1, 0)), Vec3::Zero());  // moving with the air

  // The environment applies it to the air-relative velocity: a level drone hovering in a steady
  // 4 m/s wind is accelerated downwind by drag / m (~1.75 m/s^2 after one step).
  const auto windy = arm({R"(curriculum { stage { name: "w" wind { steady_speed { lo: 4 hi: 4 } } } })"});
  EnvModel m(windy);
  EnvState s;
  Rng rng(2);
  ResetOptions opt;
  opt.start = Vec3(0, 0, 2);
  opt.waypoints = {Vec3(1, 1, 2)};
  m.reset(0, opt, s, rng);
  m.step(hover_action(m, 0.1), s, rng);
  const Vec3 expected = drag_force(af, s.vehicle.velocity, s.cond.steady_wind) / 0.1;
  EXPECT_NEAR((s.vehicle.acceleration.head<2>() - expected.head<2>()).norm(), 0.0, 1e-9);
  EXPECT_NEAR(s.vehicle.acceleration.head<2>().norm(), 1.76, 0.02);
  EXPECT_GT(s.vehicle.acceleration.head<2>().dot(s.cond.steady_wind.head<2>()), 0.0);
}

TEST(Drag, TopOfC4IsTenToThirtyPercentOfTheWeight) {
  const auto cfg = arm();
  const config::Airframe& af = cfg.sim().airframe();
  // Hand value: steady 3 m/s plus a 2-sigma gust of 1 m/s: 5 m/s -> 0.1 + 0.15 = 0.25 N.
  EXPECT_NEAR(drag_force(af, Vec3::Zero(), Vec3(5, 0, 0)).norm(), 0.25, 1e-12);
  // The config's C4: the same claim from its own numbers (SPEC "Two arms": 10-30 % of the weight).
  const config::Stage& c4 = cfg.curriculum().stage(3);
  const double air = c4.wind().steady_speed().hi() + 2 * c4.wind().gust_std();
  const double share = drag_force(af, Vec3::Zero(), Vec3(air, 0, 0)).norm() / (af.mass() * cfg.sim().gravity());
  EXPECT_GE(share, 0.10) << "air speed " << air;
  EXPECT_LE(share, 0.30) << "air speed " << air;
}

TEST(Gusts, VerticalFractionScalesTheStationaryStd) {
  // gust_std 1 m/s, time constant 1 s, vertical fraction 0.3: stationary std 1 (x, y) and 0.3
  // (z), lag-1 correlation exp(-0.01 / 1) = 0.99005. 3000 s of gusts (episodes of 10 s, each
  // starting from a fresh stationary draw): ~1500 independent samples per axis, a relative
  // standard error of ~2 % on each std; the tolerances are ~4 of those.
  // One integration substep: the gust process does not depend on the vehicle's accuracy.
  const auto cfg = arm(
      {"sim { substeps: 1 }",
       R"(curriculum { stage { name: "g" wind { gust_std: 1 gust_time_constant: 1 gust_vertical_fraction: 0.3 } } })"});
  EnvModel m(cfg);
  EnvState s;
  Rng rng(12);
  ResetOptions opt;
  opt.start = Vec3(0, 0, 5);
  opt.waypoints = {Vec3(1, 0, 5)};  // never reached: hovering 1 m away
  double h2 = 0, v2 = 0, lag = 0, lag0 = 0;
  long n = 0;
  while (n < 300000) {
    m.reset(0, opt, s, rng);
    Vec3 prev = s.gust;
    StepResult r;
    while (!r.done()) {
      r = m.step(hover_action(m, 0.1), s, rng);
      h2 += s.gust.x() * s.gust.x() + s.gust.y() * s.gust.y();
      v2 += s.gust.z() * s.gust.z();
      lag += s.gust.x() * prev.x();
      lag0 += prev.x() * prev.x();
      prev = s.gust;
      ++n;
    }
  }
  EXPECT_NEAR(std::sqrt(h2 / (2.0 * n)), 1.0, 0.06);
  EXPECT_NEAR(std::sqrt(v2 / n), 0.3, 0.025);
  EXPECT_NEAR(lag / lag0, std::exp(-0.01), 0.002);
}

// ---------------------------------------------------------------------------------------------
// Extrusion with stage.extrude_from_first_waypoint (the arm's C3): mdot = rho pi d^2 / 4 v_exit
// = 1700 * pi * 0.008^2 / 4 * 0.5 = 0.0427257 kg/s, reaction force mdot * v_exit = 0.0213628 N.

TEST(Extrusion, StartsAtTheFirstWaypoint) {
  const auto cfg = arm({kNoDrag});
  EnvModel m(cfg);
  const config::Stage& c3 = m.stage(2);
  ASSERT_TRUE(c3.extrude_from_first_waypoint());
  ASSERT_EQ(c3.extrude_probability(), 1.0);
  ASSERT_EQ(c3.extrude_start().hi(), 0.0);  // the time-based start would have been at once
  const double mdot = 1700 * std::numbers::pi * 0.008 * 0.008 / 4 * 0.5, dt = 0.01;
  EXPECT_NEAR(m.mass_flow(), mdot, 1e-15);
  EXPECT_NEAR(m.deposition_force(), 2.135e-2, 5e-5);

  // Two waypoints; the drone at rest 3 cm from the first: reached at step 50 (the dwell).
  EnvState s;
  Rng rng(4);
  ResetOptions opt;
  const Vec3 w0(0, 0, 2), w1(0, 0, 3);
  opt.start = w0 + Vec3(0.03, 0, 0);
  opt.waypoints = {w0, w1};
  opt.payload = 0.04;
  m.reset(2, opt, s, rng);
  ASSERT_TRUE(s.cond.extrude);
  for (int k = 1; k <= 50; ++k) {
    const StepResult r = m.step(hover_action(m, s.mass), s, rng);
    ASSERT_FALSE(s.extruding) << k;
    ASSERT_EQ(s.payload, 0.04) << k;  // not a gram before the print path begins
    ASSERT_EQ(s.last_force, Vec3::Zero()) << k;
    ASSERT_EQ(r.waypoint_reached, k == 50) << k;
  }
  ASSERT_EQ(s.waypoint_index, 1u);
  for (int k = 1; k <= 21; ++k) {
    m.step(hover_action(m, s.mass), s, rng);
    ASSERT_TRUE(s.extruding) << k;
    ASSERT_NEAR(s.payload, 0.04 - k * mdot * dt, 1e-15) << k;
    ASSERT_NEAR(s.mass, 0.1 + 0.04 - k * mdot * dt, 1e-15) << k;
    ASSERT_NEAR(s.last_force.z(), -mdot * 0.5, 1e-15) << k;
    EXPECT_NEAR(s.last_force.z(), -2.135e-2, 5e-5);
    EXPECT_EQ(s.last_force.head<2>(), Eigen::Vector2d::Zero());
  }
  // 0.2 s of extrusion (steps 2..21 after the first waypoint) used mdot * 0.2 s.
  EXPECT_NEAR((0.04 - mdot * dt - s.payload) / 0.2, mdot, 1e-12);

  // One waypoint: the print path starts at once (step 1).
  EnvState one;
  opt.waypoints = {w1};
  m.reset(2, opt, one, rng);
  m.step(hover_action(m, one.mass), one, rng);
  EXPECT_TRUE(one.extruding);
  EXPECT_NEAR(one.payload, 0.04 - mdot * dt, 1e-15);
  EXPECT_NEAR(one.last_force.z(), -mdot * 0.5, 1e-15);
}

// ---------------------------------------------------------------------------------------------
// Payload inertia: a uniform solid cylinder on the body z axis.

TEST(PayloadInertia, HandValuesAndASlowerRollResponse) {
  auto cfg = arm({"sim { model: ROTOR }"});
  const config::Airframe& af = cfg.sim().airframe();
  ASSERT_DOUBLE_EQ(af.payload_radius(), 0.02);
  ASSERT_DOUBLE_EQ(af.payload_height(), 0.023);
  // m (3 r^2 + h^2) / 12 = 0.05 (0.0012 + 0.000529) / 12 = 7.2041667e-6; m r^2 / 2 = 1e-5.
  const Vec3 ip = payload_inertia(af, 0.05);
  EXPECT_NEAR(ip.x(), 0.05 * (3 * 0.0004 + 0.000529) / 12, 1e-18);
  EXPECT_NEAR(ip.x(), 7.2041667e-6, 1e-12);
  EXPECT_EQ(ip.y(), ip.x());
  EXPECT_NEAR(ip.z(), 1e-5, 1e-18);
  EXPECT_EQ(payload_inertia(af, 0.0), Vec3::Zero());

  // Same total mass (0.15 kg) and command; one body carries the 50 g as a payload (its inertia
  // adds 2.4 % to Ixx = 3e-4), the other does not: the loaded one rolls slower. Early on, when
  // both have the same torques, the rates are in the ratio of the inertias.
  RotorModel rotor(cfg.sim());
  ASSERT_NEAR(rotor.inertia().x(), 3.0e-4, 1e-15);
  AttitudeCommand cmd;
  cmd.roll = 0.3;
  cmd.thrust = 0.15 * kG;
  auto roll_rate_after = [&](double payload, int steps) {
    VehicleState s;
    rotor.reset(Vec3(0, 0, 2), 0.0, 0.15, s);
    StepInputs in;
    in.mass = 0.15;
    in.payload = payload;
    for (int k = 0; k < steps; ++k) rotor.step(cmd, in, s);
    return s.rates.x();
  };
  const double ratio_expected = 3.0e-4 / (3.0e-4 + ip.x());
  for (int steps : {1, 3}) {
    const double dry = roll_rate_after(0.0, steps), loaded = roll_rate_after(0.05, steps);
    EXPECT_GT(std::abs(dry), 0.1) << steps;
    EXPECT_LT(std::abs(loaded), std::abs(dry)) << steps;
    if (steps == 1) {
      EXPECT_NEAR(loaded / dry, ratio_expected, 0.005);
    }
  }

  // The environment passes its payload to the vehicle: the same env with a payload of zero
  // size (no inertia) rolls faster at the same mass.
  auto env_roll_rate = [&](const config::Experiment& c) {
    EnvModel m(c);
    EnvState s;
    Rng rng(1);
    ResetOptions opt;
    opt.start = Vec3(0, 0, 2);
    opt.waypoints = {Vec3(0, 0, 3)};
    opt.payload = 0.05;
    m.reset(0, opt, s, rng);
    AttitudeCommand c2 = cmd;
    m.step(m.unscale_action(c2), s, rng);
    return s.vehicle.rates.x();
  };
  const double with_inertia = env_roll_rate(cfg);
  const double without = env_roll_rate(arm({"sim { model: ROTOR airframe { payload_radius: 0 payload_height: 0 } }"}));
  EXPECT_LT(std::abs(with_inertia), std::abs(without));
  EXPECT_NEAR(with_inertia / without, ratio_expected, 0.005);
}

// ---------------------------------------------------------------------------------------------
// stage.start_speed (the arm's C2-C4: 0-1 m/s in a uniformly random direction).

TEST(StartSpeed, TrainingResetsMoveTestResetsRest) {
  EnvModel m(arm({"curriculum { stage { name: \"c1\" } stage { name: \"c2\" random_start: true start_speed { lo: 0 hi: 1 } } }"}));
  ASSERT_EQ(m.num_stages(), 2);
  // The arm's own C2 asks for a start speed too.
  EXPECT_GT(EnvModel(arm()).stage(1).start_speed().hi(), 0.0);
  Rng rng(21);
  EnvState s;
  const int n = 400;
  double sum = 0, lo = 1e9, hi = 0;
  Vec3 dir_sum = Vec3::Zero();
  int up = 0;
  for (int i = 0; i < n; ++i) {
    m.reset(1, {}, s, rng);
    const double v = s.cond.start_velocity.norm();
    ASSERT_EQ(s.vehicle.velocity, s.cond.start_velocity);  // the vehicle starts with it
    ASSERT_LE(v, 1.0 + 1e-12);
    sum += v;
    lo = std::min(lo, v);
    hi = std::max(hi, v);
    if (v > 0) dir_sum += s.cond.start_velocity / v;
    up += s.cond.start_velocity.z() > 0;
  }
  // Uniform speed on [0, 1]: mean 0.5, std of the mean 0.289 / sqrt(400) = 0.014.
  EXPECT_NEAR(sum / n, 0.5, 0.06);
  EXPECT_LT(lo, 0.05);
  EXPECT_GT(hi, 0.95);
  // Uniform directions: the mean unit vector is near 0 (each component's std 0.029).
  EXPECT_LT((dir_sum / n).norm(), 0.15);
  EXPECT_GT(up, n / 4);
  EXPECT_LT(up, 3 * n / 4);
  // A reset moves: after one step the drone has travelled about v dt.
  m.reset(1, {}, s, rng);
  const Vec3 p0 = s.vehicle.position, v0 = s.vehicle.velocity;
  m.step(hover_action(m, s.mass), s, rng);
  EXPECT_NEAR((s.vehicle.position - p0 - v0 * m.dt()).norm(), 0.0, 1e-4);

  // The test protocol starts at rest, in every stage; C1 (no start_speed) too.
  ResetOptions test;
  test.test_mode = true;
  for (int i = 0; i < 100; ++i) {
    for (int stage = 0; stage < m.num_stages(); ++stage) {
      m.reset(stage, test, s, rng);
      ASSERT_EQ(s.vehicle.velocity, Vec3::Zero());
      ASSERT_EQ(s.cond.start_velocity, Vec3::Zero());
    }
    m.reset(0, {}, s, rng);
    ASSERT_EQ(s.vehicle.velocity, Vec3::Zero());
  }
  const EnvModel own(arm());
  for (int stage = 0; stage < own.num_stages(); ++stage) {
    own.reset(stage, test, s, rng);
    ASSERT_EQ(s.vehicle.velocity, Vec3::Zero()) << stage;
  }
}

// ---------------------------------------------------------------------------------------------
// curriculum.earlier_stage_fraction: a share of training episodes runs an earlier stage.

TEST(EarlierStages, AboutTheFractionOfTrainingResetsRunAnEarlierStage) {
  const std::size_t n = 2000;
  BatchEnv batch(arm({"curriculum { start_stage: 2 earlier_stage_fraction: 0.5 }"}), n, 31);
  auto count = [&](int stage) {
    std::size_t c = 0;
    for (std::size_t i = 0; i < n; ++i) c += batch.state(i).stage == stage;
    return static_cast<double>(c);
  };
  // Binomial(2000, 0.5) for "earlier": 1000 +- 22 (1 sigma); each of the two earlier stages
  // Binomial(2000, 0.25): 500 +- 19. Tolerances ~4 sigma.
  EXPECT_NEAR(count(0) + count(1), 1000, 90);
  EXPECT_NEAR(count(0), 500, 80);
  EXPECT_NEAR(count(1), 500, 80);
  EXPECT_EQ(count(3), 0);
  EXPECT_EQ(count(0) + count(1) + count(2), static_cast<double>(n));
  // The stage of each episode is what its reset sampled: C1 episodes have one waypoint.
  for (std::size_t i = 0; i < n; ++i)
    if (batch.state(i).stage == 0) {
      ASSERT_EQ(batch.state(i).cond.waypoints.size(), 1u);
    }
  // Test mode: never an earlier stage.
  ResetOptions test;
  test.test_mode = true;
  batch.set_reset_options(test);
  batch.reset_all();
  EXPECT_EQ(count(2), static_cast<double>(n));
  // Training again, at the first stage: nothing earlier to choose.
  batch.set_reset_options({});
  batch.set_stage(0);
  batch.reset_all();
  EXPECT_EQ(count(0), static_cast<double>(n));
  // At stage 3 the earlier share spreads over 0, 1 and 2.
  batch.set_stage(3);
  batch.reset_all();
  EXPECT_NEAR(count(3), 1000, 90);
  for (int st = 0; st < 3; ++st) EXPECT_NEAR(count(st), 1000.0 / 3, 75) << st;
}

}  // namespace
}  // namespace skyforge::sim
