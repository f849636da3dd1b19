// RotorModel: 6-DOF quadrotor with motor lag, inner attitude loop, mixer and RK4 substeps.
// Every check compares against an independent expectation (closed-form solution, conservation
// law, the documented rotor layout), so a wrong sign, coefficient or integrator fails it.
#include "skyforge/sim/rotor_model.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <numbers>
#include <string>
#include <vector>

#include "skyforge/common/config.h"

namespace skyforge::sim {
namespace {

constexpr double kG = 9.81;  // the default sim.gravity

// A resolved rotor-model Sim config for `preset`, with `airframe_extra` (text-format airframe
// fields) overriding the preset.
config::Sim rotor_sim(const std::string& preset, const std::string& airframe_extra = "") {
  // The paper arm's time base (dt 0.01 s, 10 substeps), which the step counts below assume.
  return load_experiment("", {"arm: PAPER", "sim { model: ROTOR airframe { preset: \"" + preset + "\" " +
                              airframe_extra + " } }"})
      .sim();
}

// The documented PX4 quad-X layout, written out independently of the implementation:
// 0 front-right CCW, 1 back-left CCW, 2 front-left CW, 3 back-right CW.
struct Layout {
  std::array<double, 4> x, y, yaw_sign;
};
Layout layout(const config::Sim& sim) {
  const double d = sim.airframe().rotor().arm_length() / std::sqrt(2.0);
  return {{d, -d, d, -d}, {-d, d, d, -d}, {-1, -1, 1, 1}};
}

// Per-rotor thrust, N, that a PWM command produces once the motor has settled.
std::array<double, 4> rotor_thrusts(const config::Sim& sim, const std::array<double, 4>& pwm) {
  const config::RotorModel& r = sim.airframe().rotor();
  std::array<double, 4> f{};
  for (int i = 0; i < 4; ++i) {
    const double w = r.omega_min() + pwm[i] * (r.omega_max() - r.omega_min());
    f[i] = r.thrust_coeff() * w * w;
  }
  return f;
}

// [T, tau_x, tau_y, tau_z] produced by per-rotor thrusts f (body frame).
std::array<double, 4> wrench(const config::Sim& sim, const std::array<double, 4>& f) {
  const Layout l = layout(sim);
  const double c = sim.airframe().rotor().torque_coeff() / sim.airframe().rotor().thrust_coeff();
  std::array<double, 4> out{};
  for (int i = 0; i < 4; ++i) {
    out[0] += f[i];
    out[1] += l.y[i] * f[i];
    out[2] += -l.x[i] * f[i];
    out[3] += l.yaw_sign[i] * c * f[i];
  }
  return out;
}

bool bits_equal(const double* a, const double* b, int n) {
  return std::memcmp(a, b, sizeof(double) * static_cast<std::size_t>(n)) == 0;
}
bool bits_equal(const VehicleState& a, const VehicleState& b) {
  return bits_equal(a.position.data(), b.position.data(), 3) &&
         bits_equal(a.velocity.data(), b.velocity.data(), 3) &&
         bits_equal(a.acceleration.data(), b.acceleration.data(), 3) &&
         bits_equal(a.attitude.coeffs().data(), b.attitude.coeffs().data(), 4) &&
         bits_equal(a.euler.data(), b.euler.data(), 3) &&
         bits_equal(a.rates.data(), b.rates.data(), 3) && bits_equal(&a.thrust, &b.thrust, 1) &&
         bits_equal(a.motor_omega.data(), b.motor_omega.data(), 4) &&
         bits_equal(a.motor_pwm.data(), b.motor_pwm.data(), 4);
}

Vec3 body_z(const VehicleState& s) {
  return s.attitude * Vec3::UnitZ();
}

// ---------------------------------------------------------------------------------------------

TEST(RotorModel, FactoryAndPresetConsistency) {
  for (const char* preset : {"paper_100g", "crazyflie2"}) {
    SCOPED_TRACE(preset);
    const config::Sim sim = rotor_sim(preset);
    const auto model = make_vehicle(sim);
    ASSERT_EQ(sim.gravity(), kG);  // the tests below use kG
    EXPECT_EQ(model->name(), "rotor");
    EXPECT_DOUBLE_EQ(model->dt(), sim.dt());
    const config::RotorModel& r = sim.airframe().rotor();
    EXPECT_DOUBLE_EQ(model->max_thrust(), 4.0 * r.thrust_coeff() * r.omega_max() * r.omega_max());
    // The presets document max_thrust = 4 kf w_max^2 (rounded); the rotor model must agree.
    EXPECT_NEAR(model->max_thrust(), sim.airframe().max_thrust(),
                1e-3 * sim.airframe().max_thrust());
  }
}

class RotorPreset : public ::testing::TestWithParam<const char*> {
 protected:
  RotorPreset() : sim_(rotor_sim(GetParam())), model_(sim_), mass_(sim_.airframe().mass()) {
    in_.mass = mass_;
  }
  // Same preset with extra airframe overrides (e.g. drag off).
  static config::Sim with(const std::string& extra) { return rotor_sim(GetParam(), extra); }

  config::Sim sim_;
  RotorModel model_;
  double mass_;
  StepInputs in_;
};

TEST_P(RotorPreset, ResetIsHover) {
  VehicleState s;
  s.velocity = Vec3(1, 2, 3);  // must be cleared
  model_.reset(Vec3(1, -2, 3), 0.7, mass_, s);
  const config::RotorModel& r = sim_.airframe().rotor();
  const double w_hover = std::sqrt(mass_ * kG / 4.0 / r.thrust_coeff());
  EXPECT_EQ(s.position, Vec3(1, -2, 3));
  EXPECT_EQ(s.velocity, Vec3::Zero());
  EXPECT_EQ(s.acceleration, Vec3::Zero());
  EXPECT_EQ(s.rates, Vec3::Zero());
  EXPECT_TRUE(s.attitude.isApprox(quat_from_euler(0, 0, 0.7), 1e-15));
  EXPECT_NEAR(s.euler[0], 0.0, 1e-15);
  EXPECT_NEAR(s.euler[1], 0.0, 1e-15);
  EXPECT_NEAR(s.euler[2], 0.7, 1e-15);
  EXPECT_NEAR(s.thrust, mass_ * kG, 1e-12);
  double thrust = 0.0;
  for (int i = 0; i < 4; ++i) {
    EXPECT_NEAR(s.motor_omega[i], w_hover, 1e-9);
    EXPECT_NEAR(s.motor_pwm[i], (w_hover - r.omega_min()) / (r.omega_max() - r.omega_min()), 1e-12);
    thrust += r.thrust_coeff() * s.motor_omega[i] * s.motor_omega[i];
  }
  EXPECT_NEAR(thrust, mass_ * kG, 1e-12);
}

// Hover from reset: 5 s at the hover command. The only forcing left is rounding (the rotor
// speed round trip w -> pwm -> w, ~1e-16 relative), so the tolerances are far tighter than
// the 1e-6 m required and any real thrust or torque imbalance fails them.
TEST_P(RotorPreset, HoverHoldsPositionAndAttitude) {
  VehicleState s;
  const Vec3 p0(0.5, -1.0, 2.0);
  model_.reset(p0, 0.7, mass_, s);
  const AttitudeCommand hover{0.0, 0.0, 0.0, mass_ * kG};
  for (int k = 0; k < 500; ++k) model_.step(hover, in_, s);
  EXPECT_LT((s.position - p0).norm(), 1e-6);
  EXPECT_LT((s.position - p0).norm(), 1e-9);
  EXPECT_LT(s.velocity.norm(), 1e-9);
  EXPECT_LT(s.acceleration.norm(), 1e-9);
  EXPECT_NEAR(s.euler[0], 0.0, 1e-12);
  EXPECT_NEAR(s.euler[1], 0.0, 1e-12);
  EXPECT_NEAR(s.euler[2], 0.7, 1e-12);
  EXPECT_LT(s.rates.norm(), 1e-12);
  EXPECT_NEAR(s.thrust, mass_ * kG, 1e-12);
}

// Zero thrust with drag off and omega_min = 0: the rotors spin down as w_h e^{-t/tau}, so the
// thrust per unit mass is g e^{-2t/tau}, a_z = g (e^{-2t/tau} - 1), and the fall has the closed
// form (E = 1 - e^{-2t/tau})
//   v(t) = g [(tau/2) E - t]
//   z(t) = z0 + g [(tau/2) t - (tau^2/4) E - t^2/2].
// RK4 at 1 ms reproduces it to ~1e-9 m; tolerances 1e-6 leave room for rounding only.
TEST_P(RotorPreset, ZeroThrustFreeFallMatchesMotorSpinDown) {
  const config::Sim sim = with("drag_quadratic: 0 drag_linear: 0");
  ASSERT_EQ(sim.airframe().rotor().omega_min(), 0.0);
  const RotorModel model(sim);
  const double tau = sim.airframe().rotor().motor_time_constant();
  VehicleState s;
  model.reset(Vec3(0, 0, 10), 0.0, mass_, s);
  const AttitudeCommand off{0.0, 0.0, 0.0, 0.0};
  for (int k = 1; k <= 100; ++k) {
    model.step(off, in_, s);
    const double t = k * model.dt();
    const double decay = 1.0 - std::exp(-2.0 * t / tau);
    ASSERT_NEAR(s.velocity.z(), kG * (0.5 * tau * decay - t), 1e-6) << "t=" << t;
    ASSERT_NEAR(s.position.z(),
                10.0 + kG * (0.5 * tau * t - 0.25 * tau * tau * decay - 0.5 * t * t), 1e-6)
        << "t=" << t;
    ASSERT_NEAR(s.acceleration.z(), kG * (std::exp(-2.0 * t / tau) - 1.0), 1e-6) << "t=" << t;
  }
  for (const double pwm : s.motor_pwm) EXPECT_EQ(pwm, 0.0);
  // After 1 s the remaining thrust is e^{-2/tau} ~ 1e-29 of hover: pure free fall.
  EXPECT_NEAR(s.acceleration.z(), -kG, 1e-9);
  EXPECT_NEAR(s.acceleration.x(), 0.0, 1e-12);
  EXPECT_NEAR(s.acceleration.y(), 0.0, 1e-12);
  EXPECT_NEAR(s.position.x(), 0.0, 1e-12);
  EXPECT_NEAR(s.position.y(), 0.0, 1e-12);
}

// Tilt theta held with thrust m g / cos(theta): the vertical thrust balances gravity and the
// horizontal part gives g tan(theta). Drag is off (otherwise the growing speed would bend the
// result). The slowest closed-loop attitude mode (PD + motor lag, s^2 (tau_m s + 1) + kd s + kp)
// decays at 7.5 1/s for crazyflie2 and 20 1/s for paper_100g, so after 4 s the error is below
// e^{-30} and 1e-6 m/s^2 covers only rounding.
TEST_P(RotorPreset, SteadyTiltAccelerationMatchesTangent) {
  const RotorModel model(with("drag_quadratic: 0 drag_linear: 0"));
  const double theta = 0.2, a_h = kG * std::tan(theta);
  struct Case {
    double roll, pitch, yaw;
    Vec3 expected;
  };
  // Positive pitch tilts the thrust towards +x, positive roll towards -y (body axes; at yaw psi
  // the horizontal acceleration turns with Rz(psi)).
  const double cy = std::cos(0.7), sy = std::sin(0.7);
  for (const Case& c :
       {Case{0.0, theta, 0.0, Vec3(a_h, 0, 0)}, Case{theta, 0.0, 0.0, Vec3(0, -a_h, 0)},
        Case{0.0, -theta, 0.0, Vec3(-a_h, 0, 0)}, Case{-theta, 0.0, 0.0, Vec3(0, a_h, 0)},
        Case{0.0, theta, 0.7, Vec3(a_h * cy, a_h * sy, 0)},
        Case{theta, 0.0, 0.7, Vec3(a_h * sy, -a_h * cy, 0)}}) {
    SCOPED_TRACE("roll " + std::to_string(c.roll) + " pitch " + std::to_string(c.pitch) + " yaw " +
                 std::to_string(c.yaw));
    VehicleState s;
    model.reset(Vec3(0, 0, 1), c.yaw, mass_, s);
    const AttitudeCommand cmd{c.roll, c.pitch, 0.0, mass_ * kG / std::cos(theta)};
    for (int k = 0; k < 400; ++k) model.step(cmd, in_, s);
    EXPECT_NEAR(s.euler[0], c.roll, 1e-9);
    EXPECT_NEAR(s.euler[1], c.pitch, 1e-9);
    EXPECT_NEAR(s.euler[2], c.yaw, 1e-9);
    EXPECT_NEAR(s.acceleration.x(), c.expected.x(), 1e-6);
    EXPECT_NEAR(s.acceleration.y(), c.expected.y(), 1e-6);
    EXPECT_NEAR(s.acceleration.z(), 0.0, 1e-6);
    // The acceleration field is the actual kinematic one: compare with a finite difference.
    const Vec3 v0 = s.velocity;
    model.step(cmd, in_, s);
    EXPECT_LT(((s.velocity - v0) / model.dt() - c.expected).norm(), 1e-6);
  }
}

struct StepResponse {
  double settle_s;   // last sample time outside the 2% band
  double overshoot;  // (peak - target) / target
  double off_axis;   // largest |other tilt angle|
  double yaw;        // largest |yaw|
};

// Steps roll (axis 0) or pitch (axis 1) to `target` from hover, recording every 10 ms for 1 s.
StepResponse step_response(const RotorModel& model, double mass, int axis, double target) {
  VehicleState s;
  model.reset(Vec3(0, 0, 1), 0.0, mass, s);
  AttitudeCommand cmd{0.0, 0.0, 0.0, mass * kG / std::cos(target)};
  (axis == 0 ? cmd.roll : cmd.pitch) = target;
  StepInputs in;
  in.mass = mass;
  StepResponse r{0.0, -1.0, 0.0, 0.0};
  double peak = -1e9;
  for (int k = 1; k <= 100; ++k) {
    model.step(cmd, in, s);
    const double angle = s.euler[axis];
    peak = std::max(peak, angle);
    if (std::abs(angle - target) > 0.02 * std::abs(target)) r.settle_s = k * model.dt();
    r.off_axis = std::max(r.off_axis, std::abs(s.euler[1 - axis]));
    r.yaw = std::max(r.yaw, std::abs(s.euler[2]));
  }
  r.overshoot = (peak - target) / target;
  return r;
}

// A 0.3 rad roll or pitch step settles into the 2% band within 0.5 s with < 20% overshoot.
// Measured (10 ms resolution): paper_100g 0.19 s / 1.6%, crazyflie2 0.44 s / 15% with the
// preset gains. Roll-only and pitch-only steps are symmetric in the X layout, so they must not
// leak into the other tilt axis or yaw.
TEST_P(RotorPreset, AttitudeStepSettles) {
  for (int axis = 0; axis < 2; ++axis) {
    SCOPED_TRACE(axis == 0 ? "roll" : "pitch");
    const StepResponse r = step_response(model_, mass_, axis, 0.3);
    std::printf("[ %-10s ] %s step 0.3 rad: settles (2%%) in %.2f s, overshoot %.2f%%\n",
                GetParam(), axis == 0 ? "roll " : "pitch", r.settle_s, 100.0 * r.overshoot);
    RecordProperty(std::string(axis == 0 ? "roll" : "pitch") + "_settle_ms",
                   static_cast<int>(std::lround(1000 * r.settle_s)));
    EXPECT_LT(r.settle_s, 0.5);
    EXPECT_LT(r.overshoot, 0.20);
    EXPECT_LT(r.off_axis, 1e-9);
    EXPECT_LT(r.yaw, 1e-9);
  }
}

// Yaw with a combined roll + pitch step. The yaw loop controls the body rate r only (the
// z part of the attitude error is not used), so the tilt is reached by rotating about a
// body-horizontal axis. Such a rotation has no z component in its quaternion, yet its ZYX yaw is
// 2 atan(tan(phi/2) tan(theta/2)) != 0 (for roll 0.3, pitch -0.2: -0.030 rad). So the yaw
// settles near that value instead of 0 (transient w^2-vs-w drag torques add a little), then
// stays put: no drift once settled, yaw rate back to zero.
TEST_P(RotorPreset, CombinedStepHoldsYaw) {
  VehicleState s;
  model_.reset(Vec3(0, 0, 1), 0.0, mass_, s);
  const double roll = 0.3, pitch = -0.2;
  const AttitudeCommand cmd{roll, pitch, 0.0, mass_ * kG};
  double max_yaw = 0.0;
  for (int k = 0; k < 300; ++k) {
    model_.step(cmd, in_, s);
    max_yaw = std::max(max_yaw, std::abs(s.euler[2]));
  }
  const double yaw_settled = s.euler[2];
  // ZYX yaw of the horizontal-axis rotation with this roll and pitch: the z component of
  // qz(psi) qy(theta) qx(phi) vanishes for tan(psi/2) = tan(phi/2) tan(theta/2).
  const double yaw_axis = 2.0 * std::atan(std::tan(0.5 * roll) * std::tan(0.5 * pitch));
  std::printf(
      "[ %-10s ] roll 0.3 + pitch -0.2 step: yaw settles at %.4f rad (max |yaw| %.4f, "
      "horizontal-axis rotation %.4f)\n",
      GetParam(), yaw_settled, max_yaw, yaw_axis);
  for (int k = 0; k < 200; ++k) model_.step(cmd, in_, s);
  EXPECT_LT(max_yaw, 0.06);
  EXPECT_NEAR(yaw_settled, yaw_axis, 0.015);
  EXPECT_NEAR(s.euler[2], yaw_settled, 1e-6);  // no drift from 3 s to 5 s
  EXPECT_LT(std::abs(s.rates.z()), 1e-9);
  EXPECT_NEAR(s.euler[0], roll, 1e-9);
  EXPECT_NEAR(s.euler[1], pitch, 1e-9);
}

// Yaw rate command: first-order tracking with yaw_rate_kp, level attitude kept. The yaw torque
// needs a large rotor speed split (paper_100g: +-70% of hover thrust for 1 rad/s); the mixer keeps
// the commanded sum of thrusts, but the speeds lag linearly in w while thrust goes with w^2, so by
// Jensen sum w_i^2 dips during the transient: the vehicle sinks a little (paper_100g ~1 cm,
// crazyflie2 ~0.15 mm), never rises, and has no horizontal drift.
TEST_P(RotorPreset, YawRateTracks) {
  VehicleState s;
  model_.reset(Vec3(0, 0, 1), 0.0, mass_, s);
  const AttitudeCommand cmd{0.0, 0.0, 1.0, mass_ * kG};
  const double k = sim_.airframe().rotor().yaw_rate_kp();
  double z_max = -1e9;
  for (int i = 0; i < 100; ++i) {
    model_.step(cmd, in_, s);
    z_max = std::max(z_max, s.position.z());
  }
  // r(t) -> 1 - e^{-k t} (slightly slower through the motor lag); after 1 s both are ~1.
  EXPECT_NEAR(s.rates.z(), 1.0, 1e-4);
  EXPECT_NEAR(s.euler[2], 1.0 - 1.0 / k, 0.03);  // integral of 1 - e^{-k t}, minus motor lag
  EXPECT_GT(s.euler[2], 0.9);
  EXPECT_LT(std::abs(s.euler[0]) + std::abs(s.euler[1]), 1e-9);
  EXPECT_LT(s.position.head<2>().norm(), 1e-9);
  EXPECT_LE(z_max, 1.0 + 1e-12);
  EXPECT_GT(s.position.z(), 1.0 - 0.02);
  EXPECT_NEAR(s.acceleration.z(), 0.0, 1e-4);  // settled: thrust back to m g
  EXPECT_NEAR(s.thrust, mass_ * kG, 1e-5 * mass_ * kG);
}

TEST_P(RotorPreset, MixerHoverGivesEqualPwm) {
  VehicleState s;
  model_.reset(Vec3::Zero(), 0.3, mass_, s);
  const std::array<double, 4> pwm = model_.control({0.0, 0.0, 0.0, mass_ * kG}, mass_, s);
  for (int i = 0; i < 4; ++i) {
    EXPECT_NEAR(pwm[i], pwm[0], 1e-15);
    EXPECT_NEAR(pwm[i], s.motor_pwm[i], 1e-12);
  }
}

// The mixer against the documented layout: positive roll torque raises the +y (left) rotors
// 1 and 2, so the left side lifts and body z tilts towards -y; positive pitch raises the back
// rotors 1 and 3 (body z towards +x); positive yaw torque raises the CW rotors 2 and 3. The
// torque the four PWMs produce equals I * att_kp * err exactly (zero rates: no damping term).
TEST_P(RotorPreset, MixerSignsAndTorques) {
  const config::RotorModel& r = sim_.airframe().rotor();
  const double hover = mass_ * kG;
  VehicleState level;
  model_.reset(Vec3(0, 0, 1), 0.0, mass_, level);

  {  // roll
    const std::array<double, 4> pwm = model_.control({0.1, 0.0, 0.0, hover}, mass_, level);
    EXPECT_GT(pwm[1], level.motor_pwm[1]);
    EXPECT_GT(pwm[2], level.motor_pwm[2]);
    EXPECT_LT(pwm[0], level.motor_pwm[0]);
    EXPECT_LT(pwm[3], level.motor_pwm[3]);
    const std::array<double, 4> w = wrench(sim_, rotor_thrusts(sim_, pwm));
    EXPECT_NEAR(w[0], hover, 1e-12);
    EXPECT_NEAR(w[1], r.ixx() * r.att_kp() * 2.0 * std::sin(0.05), 1e-9 * r.ixx() * r.att_kp());
    EXPECT_NEAR(w[2], 0.0, 1e-12 * r.ixx() * r.att_kp());
    EXPECT_NEAR(w[3], 0.0, 1e-12 * r.ixx() * r.att_kp());
  }
  {  // pitch
    const std::array<double, 4> pwm = model_.control({0.0, 0.1, 0.0, hover}, mass_, level);
    EXPECT_GT(pwm[1], level.motor_pwm[1]);
    EXPECT_GT(pwm[3], level.motor_pwm[3]);
    EXPECT_LT(pwm[0], level.motor_pwm[0]);
    EXPECT_LT(pwm[2], level.motor_pwm[2]);
    const std::array<double, 4> w = wrench(sim_, rotor_thrusts(sim_, pwm));
    EXPECT_NEAR(w[0], hover, 1e-12);
    EXPECT_NEAR(w[1], 0.0, 1e-12 * r.iyy() * r.att_kp());
    EXPECT_NEAR(w[2], r.iyy() * r.att_kp() * 2.0 * std::sin(0.05), 1e-9 * r.iyy() * r.att_kp());
  }
  {  // yaw rate
    const std::array<double, 4> pwm = model_.control({0.0, 0.0, 0.5, hover}, mass_, level);
    EXPECT_GT(pwm[2], level.motor_pwm[2]);
    EXPECT_GT(pwm[3], level.motor_pwm[3]);
    EXPECT_LT(pwm[0], level.motor_pwm[0]);
    EXPECT_LT(pwm[1], level.motor_pwm[1]);
    const std::array<double, 4> w = wrench(sim_, rotor_thrusts(sim_, pwm));
    EXPECT_NEAR(w[0], hover, 1e-12);
    EXPECT_NEAR(w[3], r.izz() * r.yaw_rate_kp() * 0.5, 1e-9 * r.izz() * r.yaw_rate_kp());
  }
  {  // and the body follows: after 50 ms body z leans the commanded way
    VehicleState s = level;
    for (int k = 0; k < 5; ++k) model_.step({0.1, 0.0, 0.0, hover}, in_, s);
    EXPECT_LT(body_z(s).y(), -0.01);
    EXPECT_NEAR(body_z(s).x(), 0.0, 1e-12);
    s = level;
    for (int k = 0; k < 5; ++k) model_.step({0.0, 0.1, 0.0, hover}, in_, s);
    EXPECT_GT(body_z(s).x(), 0.01);
    EXPECT_NEAR(body_z(s).y(), 0.0, 1e-12);
  }
}

// Open loop, the dynamics alone: rotors held at chosen speeds (PWM matching the speeds, so
// there is no motor transient), level and at rest. Over a short substep the body rates grow by
// I^-1 tau h and the vertical speed by (T / m - g) h, with T and tau from the documented layout.
// This pins kf, km, the arm, the inertia and the torque signs independently of the mixer.
TEST_P(RotorPreset, OpenLoopWrenchFromRotorSpeeds) {
  const config::Sim sim = with("drag_quadratic: 0 drag_linear: 0");
  const RotorModel model(sim);
  const config::RotorModel& r = sim.airframe().rotor();
  VehicleState s;
  model.reset(Vec3::Zero(), 0.0, mass_, s);
  const std::array<double, 4> pwm{0.55, 0.40, 0.60, 0.45};
  for (int i = 0; i < 4; ++i)
    s.motor_omega[i] = r.omega_min() + pwm[i] * (r.omega_max() - r.omega_min());
  const std::array<double, 4> w = wrench(sim, rotor_thrusts(sim, pwm));
  const double h = 1e-5;
  model.substep(pwm, in_, h, s);
  const Vec3 alpha = s.rates / h;
  // Relative error O(h * |omega x I omega| / |tau|) and O(|alpha| h^2) through the tilt: < 1e-6.
  EXPECT_NEAR(alpha.x(), w[1] / r.ixx(), 1e-6 * std::abs(w[1] / r.ixx()));
  EXPECT_NEAR(alpha.y(), w[2] / r.iyy(), 1e-6 * std::abs(w[2] / r.iyy()));
  EXPECT_NEAR(alpha.z(), w[3] / r.izz(), 1e-6 * std::abs(w[3] / r.izz()));
  EXPECT_NEAR(s.velocity.z() / h, w[0] / mass_ - kG, 1e-6 * (w[0] / mass_));
  for (int i = 0; i < 4; ++i)
    EXPECT_NEAR(s.motor_omega[i], r.omega_min() + pwm[i] * (r.omega_max() - r.omega_min()), 1e-9);
}

// The torque the mixer asks for includes the gyroscopic term: with body rates and a level
// command, tau = I (-kd p, -kd q, -k_yaw r) + omega x I omega, delivered exactly by the PWMs.
TEST_P(RotorPreset, MixerCompensatesGyroscopicTorque) {
  const config::RotorModel& r = sim_.airframe().rotor();
  VehicleState s;
  model_.reset(Vec3(0, 0, 1), 0.0, mass_, s);
  s.rates = Vec3(0.5, -1.0, 0.2);  // small enough that no rotor saturates
  const double hover = mass_ * kG;
  const std::array<double, 4> pwm = model_.control({0.0, 0.0, 0.0, hover}, mass_, s);
  for (const double p : pwm) {
    EXPECT_GT(p, 0.0);
    EXPECT_LT(p, 1.0);
  }
  const Vec3 inertia(r.ixx(), r.iyy(), r.izz());
  const Vec3 alpha(-r.att_kd() * s.rates.x(), -r.att_kd() * s.rates.y(),
                   -r.yaw_rate_kp() * s.rates.z());
  const Vec3 tau = inertia.cwiseProduct(alpha) + s.rates.cross(inertia.cwiseProduct(s.rates));
  const std::array<double, 4> w = wrench(sim_, rotor_thrusts(sim_, pwm));
  EXPECT_NEAR(w[0], hover, 1e-12);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(w[1 + i], tau[i], 1e-9 * tau.norm()) << "axis " << i;
}

// q and -q are the same attitude: the controller must take the short way round either way.
TEST_P(RotorPreset, ControlIgnoresQuaternionSign) {
  VehicleState s;
  model_.reset(Vec3(0, 0, 1), 0.0, mass_, s);
  s.attitude = quat_from_euler(0.2, -0.1, 0.4);
  s.rates = Vec3(0.3, 0.2, -0.1);
  VehicleState flipped = s;
  flipped.attitude.coeffs() = -s.attitude.coeffs();
  const AttitudeCommand cmd{-0.1, 0.25, 0.2, mass_ * kG};
  const std::array<double, 4> a = model_.control(cmd, mass_, s),
                              b = model_.control(cmd, mass_, flipped);
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(a[i], b[i], 1e-12) << "rotor " << i;
}

// Torque-free tumble (rotors stopped, PWM 0: no thrust, no torque), drag off: the body follows
// Euler's equations, so the world angular momentum R I omega and the rotational energy stay
// constant, while the body rates change (the inertia is not spherical). Checks the gyroscopic
// term's sign, q_dot's convention (body rates, right multiplication) and the renormalisation.
TEST_P(RotorPreset, TorqueFreeTumbleConservesAngularMomentum) {
  const config::Sim sim = with("drag_quadratic: 0 drag_linear: 0");
  const RotorModel model(sim);
  const config::RotorModel& r = sim.airframe().rotor();
  const Vec3 inertia(r.ixx(), r.iyy(), r.izz());
  VehicleState s;
  model.reset(Vec3::Zero(), 0.3, mass_, s);
  s.motor_omega.fill(0.0);
  s.rates = Vec3(3.0, 1.0, 2.0);
  auto momentum = [&](const VehicleState& x) -> Vec3 {
    return x.attitude * inertia.cwiseProduct(x.rates);
  };
  auto energy = [&](const VehicleState& x) {
    return 0.5 * x.rates.dot(inertia.cwiseProduct(x.rates));
  };
  const Vec3 l0 = momentum(s);
  const double e0 = energy(s);
  const Vec3 rates0 = s.rates;
  const std::array<double, 4> off{};
  for (int k = 0; k < 2000; ++k) model.substep(off, in_, 1e-3, s);
  EXPECT_LT((momentum(s) - l0).norm(), 1e-9 * l0.norm());
  EXPECT_NEAR(energy(s), e0, 1e-9 * e0);
  EXPECT_GT((s.rates - rates0).norm(), 0.1);  // the rates did precess
  EXPECT_NEAR(s.attitude.norm(), 1.0, 1e-15);
  EXPECT_NEAR(s.velocity.z(), -kG * 2.0, 1e-9);  // and it falls freely meanwhile
}

// The attitude is renormalised after every substep, whether it starts slightly or far off
// unit length (a caller may hand in an approximate quaternion).
TEST_P(RotorPreset, SubstepRenormalisesAttitude) {
  for (const double scale : {1.0 + 1e-9, 1.0 - 3e-7, 2.0, 0.5}) {
    SCOPED_TRACE(scale);
    VehicleState s;
    model_.reset(Vec3::Zero(), 0.3, mass_, s);
    s.attitude = quat_from_euler(0.2, -0.1, 0.3);
    s.attitude.coeffs() *= scale;
    s.rates = Vec3(1.0, -0.5, 0.2);
    model_.substep(s.motor_pwm, in_, 1e-3, s);
    EXPECT_NEAR(s.attitude.norm(), 1.0, 4e-16);
  }
}

// Thrust commands outside [0, max_thrust] saturate every rotor at full or zero speed.
TEST_P(RotorPreset, SaturationAtFullAndZeroThrust) {
  VehicleState s;
  model_.reset(Vec3(0, 0, 1), 0.0, mass_, s);
  const AttitudeCommand full{0.0, 0.0, 0.0, 1e3};
  for (const double pwm : model_.control(full, mass_, s)) EXPECT_EQ(pwm, 1.0);
  for (const double pwm : model_.control({0.0, 0.0, 0.0, -5.0}, mass_, s)) EXPECT_EQ(pwm, 0.0);
  for (int k = 0; k < 100; ++k) model_.step(full, in_, s);
  for (const double pwm : s.motor_pwm) EXPECT_EQ(pwm, 1.0);
  for (const double w : s.motor_omega) EXPECT_NEAR(w, sim_.airframe().rotor().omega_max(), 1e-9);
  EXPECT_NEAR(s.thrust, model_.max_thrust(), 1e-12 * model_.max_thrust());
  // Vertical acceleration at full thrust (level, default quadratic drag on the climb speed).
  const Vec3 drag = drag_force(sim_.airframe(), s.velocity, Vec3::Zero());
  EXPECT_NEAR(s.acceleration.z(), (model_.max_thrust() + drag.z()) / mass_ - kG, 1e-9);
}

// Desaturation: at full collective a roll demand cannot raise the left rotors, so the mixer
// lowers the right ones instead; the roll torque is delivered in full and the collective drops.
TEST_P(RotorPreset, DesaturationKeepsRollTorqueAtFullThrust) {
  const config::RotorModel& r = sim_.airframe().rotor();
  VehicleState s;
  model_.reset(Vec3(0, 0, 1), 0.0, mass_, s);
  const AttitudeCommand cmd{0.1, 0.0, 0.0, 1e3};
  const std::array<double, 4> pwm = model_.control(cmd, mass_, s);
  EXPECT_NEAR(pwm[1], 1.0, 1e-12);  // at the top (up to the rounding of the offset shift)
  EXPECT_NEAR(pwm[2], 1.0, 1e-12);
  EXPECT_LT(pwm[0], 0.99);
  EXPECT_NEAR(pwm[0], pwm[3], 1e-12);
  const std::array<double, 4> w = wrench(sim_, rotor_thrusts(sim_, pwm));
  EXPECT_LT(w[0], model_.max_thrust());
  EXPECT_NEAR(w[1], r.ixx() * r.att_kp() * 2.0 * std::sin(0.05), 1e-9 * r.ixx() * r.att_kp());
  // Closed loop: the roll is reached while climbing at (almost) full thrust (2 s: the slowest
  // attitude mode, crazyflie2's 7.5 1/s, has decayed by e^{-15}).
  for (int k = 0; k < 200; ++k) model_.step(cmd, in_, s);
  EXPECT_NEAR(s.euler[0], 0.1, 1e-6);
  EXPECT_GT(s.thrust, 0.99 * model_.max_thrust());
}

// Work-energy with drag off: once the motors have settled (1 s, residual e^{-1 s/tau_m}) the
// thrust T is constant and the net vertical force (T - m g) times the climb equals the change
// of kinetic energy. RK4 keeps this to ~1e-9; the bound is 1e-3 relative as specified.
TEST_P(RotorPreset, VerticalClimbConservesWorkEnergy) {
  const RotorModel model(with("drag_quadratic: 0 drag_linear: 0"));
  VehicleState s;
  model.reset(Vec3::Zero(), 0.0, mass_, s);
  const AttitudeCommand climb{0.0, 0.0, 0.0, 1.5 * mass_ * kG};
  for (int k = 0; k < 100; ++k) model.step(climb, in_, s);
  const double z0 = s.position.z(), v0 = s.velocity.z();
  const double thrust = s.thrust;
  EXPECT_NEAR(thrust, climb.thrust, 1e-6 * climb.thrust);
  for (int k = 0; k < 100; ++k) model.step(climb, in_, s);
  EXPECT_NEAR(s.thrust, thrust, 1e-9 * thrust);
  const double work = (thrust - mass_ * kG) * (s.position.z() - z0);
  const double dke = 0.5 * mass_ * (s.velocity.z() * s.velocity.z() - v0 * v0);
  EXPECT_GT(dke, 0.0);
  EXPECT_NEAR(work / dke, 1.0, 1e-3);
  EXPECT_NEAR(work / dke, 1.0, 1e-7);
  EXPECT_NEAR(s.acceleration.z(), 0.5 * kG, 1e-6);
  EXPECT_LT(s.position.head<2>().norm() + s.velocity.head<2>().norm(), 1e-12);
}

// Wind drag, external force and a mass different from the reset mass enter v_dot as specified.
TEST_P(RotorPreset, DisturbanceInputs) {
  const double kq = sim_.airframe().drag_quadratic();
  ASSERT_GT(kq, 0.0);
  VehicleState s0;
  model_.reset(Vec3(0, 0, 1), 0.0, mass_, s0);
  const AttitudeCommand hover{0.0, 0.0, 0.0, mass_ * kG};
  {  // 2 m/s wind along +x pushes the vehicle along +x: F = kq |v_rel| (-v_rel), v_rel ~ -wind
    StepInputs in = in_;
    in.wind = Vec3(2.0, 0.0, 0.0);
    VehicleState s = s0;
    model_.step(hover, in, s);
    const Vec3 expected = drag_force(sim_.airframe(), s.velocity, in.wind) / mass_;
    EXPECT_NEAR(expected.x(), kq * 4.0 / mass_, 1e-3 * kq * 4.0 / mass_);  // ~ wind at rest
    EXPECT_NEAR(s.acceleration.x(), expected.x(), 1e-12);
    EXPECT_NEAR(s.acceleration.z(), 0.0, 1e-12);
  }
  {  // external world force
    StepInputs in = in_;
    in.external_force = Vec3(0.0, 0.01, -0.05);
    VehicleState s = s0;
    model_.step(hover, in, s);
    const Vec3 drag = drag_force(sim_.airframe(), s.velocity, Vec3::Zero());
    EXPECT_NEAR(s.acceleration.y(), (0.01 + drag.y()) / mass_, 1e-12);
    EXPECT_NEAR(s.acceleration.z(), (-0.05 + drag.z()) / mass_, 1e-12);
  }
  {  // 20% heavier than the reset mass with the same thrust: a_z = g (m0 / m - 1)
    StepInputs in = in_;
    in.mass = 1.2 * mass_;
    VehicleState s = s0;
    model_.step(hover, in, s);
    const Vec3 drag = drag_force(sim_.airframe(), s.velocity, Vec3::Zero());
    EXPECT_NEAR(s.acceleration.z(), kG * (1.0 / 1.2 - 1.0) + drag.z() / in.mass, 1e-9);
  }
}

// Same state, same inputs -> bit-identical states, also when restarted from a copied state.
TEST_P(RotorPreset, Deterministic) {
  StepInputs in = in_;
  in.wind = Vec3(1.0, -0.5, 0.2);
  in.external_force = Vec3(0.0, 0.0, -0.01);
  auto command = [&](int k) {
    return AttitudeCommand{0.3 * std::sin(0.05 * k), 0.2 * std::cos(0.03 * k),
                           0.5 * std::sin(0.02 * k), mass_ * kG * (1.0 + 0.3 * std::sin(0.07 * k))};
  };
  VehicleState a, b, mid;
  model_.reset(Vec3(0, 0, 1), 0.4, mass_, a);
  model_.reset(Vec3(0, 0, 1), 0.4, mass_, b);
  const RotorModel other(sim_);
  for (int k = 0; k < 300; ++k) {
    model_.step(command(k), in, a);
    other.step(command(k), in, b);
    if (k == 149) mid = a;
  }
  EXPECT_TRUE(bits_equal(a, b));
  for (int k = 150; k < 300; ++k) model_.step(command(k), in, mid);
  EXPECT_TRUE(bits_equal(a, mid));
  EXPECT_GT(a.velocity.norm(), 0.1);  // the manoeuvre did something
}

// RK4 order: the controller is sampled every 10 ms (held fixed, so only the integrator
// changes) and each 10 ms is integrated with n = 1, 2, 4, 8 substeps; errors against n = 128
// must fall by ~2^4 per halving. A first-order (Euler) or second-order scheme gives 2 or 4.
TEST_P(RotorPreset, Rk4FourthOrderConvergence) {
  auto run = [&](int n) {
    VehicleState s;
    model_.reset(Vec3(0, 0, 1), 0.0, mass_, s);
    for (int k = 0; k < 100; ++k) {
      const double t = 0.01 * k;
      const AttitudeCommand cmd{0.2 * std::sin(2.0 * std::numbers::pi * t),
                                0.15 * std::sin(1.4 * std::numbers::pi * t + 0.5), 0.5,
                                mass_ * kG * (1.0 + 0.2 * std::sin(3.0 * t))};
      const std::array<double, 4> pwm = model_.control(cmd, mass_, s);
      for (int i = 0; i < n; ++i) model_.substep(pwm, in_, 0.01 / n, s);
    }
    return s;
  };
  const VehicleState ref = run(128);
  auto error = [&](const VehicleState& s) {
    return (s.position - ref.position).norm() + 0.1 * (s.velocity - ref.velocity).norm() +
           s.attitude.angularDistance(ref.attitude);
  };
  std::vector<double> err;
  for (const int n : {1, 2, 4, 8}) err.push_back(error(run(n)));
  std::printf("[ %-10s ] RK4 error n=1,2,4,8: %.2e %.2e %.2e %.2e, ratios %.1f %.1f %.1f\n",
              GetParam(), err[0], err[1], err[2], err[3], err[0] / err[1], err[1] / err[2],
              err[2] / err[3]);
  EXPECT_GT(ref.velocity.norm(), 0.1);
  for (size_t i = 0; i + 1 < err.size(); ++i) {
    EXPECT_GT(err[i] / err[i + 1], 8.0) << "halving " << i;
    EXPECT_LT(err[i] / err[i + 1], 32.0) << "halving " << i;
  }
}

INSTANTIATE_TEST_SUITE_P(Presets, RotorPreset, ::testing::Values("paper_100g", "crazyflie2"),
                         [](const ::testing::TestParamInfo<const char*>& p) {
                           return std::string(p.param);
                         });

}  // namespace
}  // namespace skyforge::sim
