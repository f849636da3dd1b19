// Physics invariants of the guidance model (the paper's vehicle).
#include <gtest/gtest.h>

#include <cmath>

#include "skyforge/sim/guidance_model.h"
#include "test_util.h"

namespace skyforge::sim {
namespace {

using testing::experiment;
using testing::kNoDrag;

constexpr double kG = 9.81;

struct Fixture {
  config::Experiment cfg = experiment({kNoDrag});
  GuidanceModel model{cfg.sim()};
  double m = cfg.sim().airframe().mass();
  VehicleState s;
  StepInputs in;
  Fixture() {
    in.mass = m;
    model.reset(Vec3(0, 0, 2), 0.0, m, s);
  }
  void run(const AttitudeCommand& c, double seconds) {
    const int n = static_cast<int>(std::lround(seconds / model.dt()));
    for (int i = 0; i < n; ++i) model.step(c, in, s);
  }
};

TEST(GuidanceModel, HoverHoldsPosition) {
  Fixture f;
  AttitudeCommand c;
  c.thrust = f.m * kG;
  f.run(c, 10.0);
  EXPECT_LT((f.s.position - Vec3(0, 0, 2)).norm(), 1e-9);
  EXPECT_LT(f.s.velocity.norm(), 1e-9);
  EXPECT_LT(f.s.acceleration.norm(), 1e-9);
  EXPECT_NEAR(f.s.thrust, f.m * kG, 1e-12);
}

TEST(GuidanceModel, ZeroThrustFreeFallsAtG) {
  Fixture f;
  AttitudeCommand c;  // thrust 0
  f.run(c, 0.5);
  // Thrust decays from m g with time constant 1/3900 s: it adds g/3900 m/s of velocity once.
  const double t = 0.5, extra_v = kG / 3900.0;
  EXPECT_NEAR(f.s.acceleration.z(), -kG, 1e-9);
  EXPECT_NEAR(f.s.velocity.z(), -kG * t + extra_v, 1e-6);
  EXPECT_NEAR(f.s.position.z(), 2.0 - 0.5 * kG * t * t + extra_v * t, 1e-5);
  EXPECT_NEAR(f.s.position.x(), 0.0, 1e-12);
}

TEST(GuidanceModel, SteadyTiltGivesExpectedHorizontalAcceleration) {
  for (double pitch : {0.1, 0.3, -0.2}) {
    Fixture f;
    AttitudeCommand c;
    c.pitch = pitch;
    c.thrust = f.m * kG / std::cos(pitch);
    f.run(c, 0.5);  // attitude settles in ~0.1 s
    EXPECT_NEAR(f.s.acceleration.x(), kG * std::tan(pitch), 1e-6) << pitch;
    EXPECT_NEAR(f.s.acceleration.y(), 0.0, 1e-9);
    EXPECT_NEAR(f.s.acceleration.z(), 0.0, 1e-6);
  }
  Fixture f;
  AttitudeCommand c;
  c.roll = 0.2;
  c.thrust = f.m * kG / std::cos(0.2);
  f.run(c, 0.5);
  EXPECT_NEAR(f.s.acceleration.y(), -kG * std::tan(0.2), 1e-6);  // positive roll pushes towards -y
}

TEST(GuidanceModel, DepositionForceShiftsHoverThrustByF) {
  Fixture f;
  const double force = 2.135e-2;
  f.in.external_force = Vec3(0, 0, -force);
  AttitudeCommand c;
  c.thrust = f.m * kG;
  f.run(c, 0.2);
  EXPECT_NEAR(f.s.acceleration.z(), -force / f.m, 1e-9);  // a = F / m, as the paper states
  Fixture g;
  g.in.external_force = Vec3(0, 0, -force);
  c.thrust = g.m * kG + force;
  g.run(c, 2.0);
  // Thrust reaches m g + F after its 1/3900 s lag, losing F / (m 3900) m/s once; then it holds.
  const double lost_v = force / g.m / 3900.0;
  EXPECT_NEAR(g.s.velocity.z(), -lost_v, 1e-8);
  EXPECT_NEAR(g.s.position.z(), 2.0 - lost_v * 2.0, 1e-6);
  EXPECT_NEAR(g.s.acceleration.z(), 0.0, 1e-9);
}

TEST(GuidanceModel, AttitudeStepSettlesWithoutOvershoot) {
  for (bool roll : {true, false}) {
    Fixture f;
    AttitudeCommand c;
    c.thrust = f.m * kG;
    (roll ? c.roll : c.pitch) = 0.3;
    double settle = -1, peak = 0;
    for (int i = 1; i <= 100; ++i) {
      f.model.step(c, f.in, f.s);
      const double a = roll ? f.s.euler[0] : f.s.euler[1];
      peak = std::max(peak, a);
      if (std::abs(a - 0.3) > 0.02 * 0.3) settle = -1;
      else if (settle < 0) settle = i * f.model.dt();
    }
    // PD with kp = 3402.97, kd = 116.67 is critically damped at 58.3 rad/s: 2 % settling
    // in 5.8 / 58.3 = 0.10 s.
    EXPECT_GT(settle, 0.05);
    EXPECT_LE(settle, 0.12);
    EXPECT_LT(peak, 0.3 * 1.001);
  }
}

// Flies `steps` sample times from rest at (0, 0, 1) with `substeps` integration substeps,
// taking the command for step i from cmd(i).
template <typename CommandOf>
VehicleState fly_with_substeps(int substeps, int steps, CommandOf cmd) {
  auto cfg = experiment({kNoDrag, "sim { substeps: " + std::to_string(substeps) + " }"});
  GuidanceModel model(cfg.sim());
  VehicleState s;
  StepInputs in;
  in.mass = 0.1;
  model.reset(Vec3(0, 0, 1), 0.0, 0.1, s);
  for (int i = 0; i < steps; ++i) model.step(cmd(i), in, s);
  return s;
}

TEST(GuidanceModel, InnerLoopsExactIndependentOfSubsteps) {
  auto run = [](int substeps) {
    return fly_with_substeps(substeps, 7, [](int) { return AttitudeCommand{0.4, -0.3, 0.5, 2.0}; });
  };
  const VehicleState a = run(1), b = run(50);
  EXPECT_NEAR(a.euler[0], b.euler[0], 1e-12);
  EXPECT_NEAR(a.euler[1], b.euler[1], 1e-12);
  EXPECT_NEAR(a.euler[2], b.euler[2], 1e-12);
  EXPECT_NEAR(a.thrust, b.thrust, 1e-12);
  // Yaw under a yaw-rate command: yaw(t) = r t - r (1 - exp(-k t)) / k.
  const double t = 0.07, k = 1950, r = 0.5;
  EXPECT_NEAR(b.euler[2], r * t - r * (1 - std::exp(-k * t)) / k, 1e-12);
}

TEST(GuidanceModel, Rk4ConvergesAtFourthOrder) {
  auto run = [](int substeps) {
    return fly_with_substeps(substeps, 100, [](int i) {
             return AttitudeCommand{0.3 * std::sin(0.1 * i), 0.2 * std::cos(0.07 * i), 0.0, 1.2};
           }).position;
  };
  const Vec3 ref = run(256);
  const double e1 = (run(1) - ref).norm(), e2 = (run(2) - ref).norm();
  EXPECT_GT(e1, 0.0);
  EXPECT_GT(e1 / e2, 8.0) << e1 << " " << e2;  // 16 for a clean fourth-order method
  // At the default 10 substeps the position after 1 s of manoeuvring is within 0.1 um of the
  // converged answer (what remains is the closed-form thrust transient's tiny approximation).
  EXPECT_LT((run(10) - ref).norm(), 1e-7);
}

TEST(GuidanceModel, WorkEnergyOnVerticalClimb) {
  Fixture f;
  AttitudeCommand c;
  c.thrust = 2.0 * f.m * kG;
  f.model.step(c, f.in, f.s);  // let the thrust lag settle (0.26 ms time constant)
  const double z0 = f.s.position.z(), v0 = f.s.velocity.z();
  f.run(c, 1.0);
  const double work = (c.thrust - f.m * kG) * (f.s.position.z() - z0);
  const double dke = 0.5 * f.m * (f.s.velocity.z() * f.s.velocity.z() - v0 * v0);
  EXPECT_NEAR(work / dke, 1.0, 1e-6);
}

TEST(GuidanceModel, DragOpposesAirRelativeVelocity) {
  auto cfg = experiment({"sim { airframe { drag_linear: 0.01 drag_quadratic: 0.002 } }"});
  GuidanceModel model(cfg.sim());
  VehicleState s;
  StepInputs in;
  in.mass = 0.1;
  in.wind = Vec3(3, 0, 0);
  model.reset(Vec3(0, 0, 2), 0.0, 0.1, s);
  AttitudeCommand c;
  c.thrust = 0.1 * kG;
  for (int i = 0; i < 1000; ++i) model.step(c, in, s);
  // The drone is blown downwind and approaches the wind speed.
  EXPECT_GT(s.velocity.x(), 1.5);
  EXPECT_LT(s.velocity.x(), 3.0);
  EXPECT_GT(s.acceleration.x(), 0.0);
}

TEST(GuidanceModel, ThrustSaturatesAtMaxThrust) {
  Fixture f;
  AttitudeCommand c;
  c.thrust = 1000;
  f.run(c, 0.05);
  EXPECT_NEAR(f.s.thrust, f.model.max_thrust(), 1e-9);
}

TEST(GuidanceModel, DeterministicBitForBit) {
  Fixture a, b;
  for (int i = 0; i < 500; ++i) {
    AttitudeCommand c{0.3 * std::sin(0.01 * i), 0.1, 0.0, 1.1};
    a.model.step(c, a.in, a.s);
    b.model.step(c, b.in, b.s);
  }
  EXPECT_EQ(a.s.position, b.s.position);
  EXPECT_EQ(a.s.velocity, b.s.velocity);
  EXPECT_EQ(a.s.euler, b.s.euler);
}

}  // namespace
}  // namespace skyforge::sim
