// RotorModel: 6-DOF quadrotor with motor lag, a PX4-shaped flight stack (tilt-first attitude P,
// rate PID with rate limits, airmode mixer), the flown vehicle's differences from the model
// (PlantInstance) and RK4 substeps.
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
  const AttitudeCommand hover{0.0, 0.0, 0.0, mass_ * kG, 0.7};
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
// result). The cascade's slowest mode (the rate loop's integral, see below) has decayed to 1e-6
// after 8 s.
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
    const AttitudeCommand cmd{c.roll, c.pitch, 0.0, mass_ * kG / std::cos(theta), c.yaw};
    for (int k = 0; k < 800; ++k) model.step(cmd, in_, s);
    // The rate loop's integral leaves a slow mode (its zero at rate_ki / rate_kp = 1.3 1/s):
    // after 8 s the attitude is within 1e-6 rad, the acceleration within 1e-5 m/s^2.
    EXPECT_NEAR(s.euler[0], c.roll, 1e-6);
    EXPECT_NEAR(s.euler[1], c.pitch, 1e-6);
    EXPECT_NEAR(s.euler[2], c.yaw, 1e-6);
    EXPECT_NEAR(s.acceleration.x(), c.expected.x(), 1e-5);
    EXPECT_NEAR(s.acceleration.y(), c.expected.y(), 1e-5);
    EXPECT_NEAR(s.acceleration.z(), 0.0, 1e-5);
    // The acceleration field is the actual kinematic one: compare with a finite difference.
    const Vec3 v0 = s.velocity;
    model.step(cmd, in_, s);
    EXPECT_LT(((s.velocity - v0) / model.dt() - c.expected).norm(), 1e-5);
  }
}

// The flight stack's gains as the preset resolves them (defaults: PX4's).
const config::RotorModel& gains(const config::Sim& sim) { return sim.airframe().rotor(); }

// Attitude loop against hand values: a pure roll error e gives the body-rate setpoint
// att_p * 2 sin(e / 2) about x (the quaternion error's vector part, times 2), nothing about y
// or z; pitch the same about y; a large error is cut at max_rate_rp; a yaw error alone gives
// yaw_p * 2 sin(e / 2) about z (PX4 rescales the gain by 1 / yaw_weight, which the mixed
// quaternion's yaw_weight cancels for a pure yaw error, up to the sine's curvature).
TEST_P(RotorPreset, AttitudeLoopRateSetpoints) {
  const config::RotorModel& g = gains(sim_);
  const Quat level = quat_from_euler(0.0, 0.0, 0.0);
  const double p = g.att_p();
  {
    const Vec3 w = model_.rate_setpoint({0.1, 0.0, 0.0, 0.0, 0.0}, level, p);
    EXPECT_NEAR(w.x(), p * 2.0 * std::sin(0.05), 1e-12);
    EXPECT_NEAR(w.y(), 0.0, 1e-12);
    EXPECT_NEAR(w.z(), 0.0, 1e-12);
  }
  {
    const Vec3 w = model_.rate_setpoint({0.0, -0.1, 0.0, 0.0, 0.0}, level, p);
    EXPECT_NEAR(w.y(), -p * 2.0 * std::sin(0.05), 1e-12);
    EXPECT_NEAR(w.x(), 0.0, 1e-12);
  }
  {  // 35 degrees: 6.5 * 0.61 = 4.0 rad/s asked, cut at 220 deg/s
    const Vec3 w = model_.rate_setpoint({0.6109, 0.0, 0.0, 0.0, 0.0}, level, p);
    EXPECT_DOUBLE_EQ(w.x(), g.max_rate_rp());
  }
  {  // yaw alone
    const double e = 0.2;
    const Vec3 w = model_.rate_setpoint({0.0, 0.0, 0.0, 0.0, e}, level, p);
    const double yw = g.yaw_weight();
    // The mixed quaternion's yaw angle is yw * e, the error vector 2 sin(yw e / 2), times yaw_p / yw.
    EXPECT_NEAR(w.z(), g.yaw_p() / yw * 2.0 * std::sin(0.5 * yw * e), 1e-12);
    EXPECT_NEAR(w.x(), 0.0, 1e-12);
    EXPECT_NEAR(w.y(), 0.0, 1e-12);
  }
  {  // tilt first: at a yaw error, a roll command still asks for the tilt about the body axes
    const Quat yawed = quat_from_euler(0.0, 0.0, 0.5);
    const Vec3 w = model_.rate_setpoint({0.1, 0.0, 0.0, 0.0, 0.5}, yawed, p);
    EXPECT_NEAR(w.x(), p * 2.0 * std::sin(0.05), 1e-9);
    EXPECT_NEAR(w.z(), 0.0, 1e-9);
  }
}

// The mixer: hover gives four equal PWMs at the hover speed; the torque the PWMs produce is the
// rate PID's first output times the nominal inertia, exactly: from rest, alpha =
// (rate_kp + rate_ki h) w_sp (integral after one step of length h, no derivative), signs as the
// documented layout (roll raises the left rotors 1 and 2, pitch the back ones 1 and 3, yaw the
// CW ones 2 and 3).
TEST_P(RotorPreset, MixerHoverAndTorques) {
  const config::RotorModel& g = gains(sim_);
  const double hover = mass_ * kG, h = model_.dt() / model_.substeps();
  VehicleState level;
  model_.reset(Vec3(0, 0, 1), 0.0, mass_, level);
  {
    VehicleState s = level;
    const std::array<double, 4> pwm = model_.control({0.0, 0.0, 0.0, hover, 0.0}, g.att_p(), h, s);
    for (int i = 0; i < 4; ++i) EXPECT_NEAR(pwm[i], level.motor_pwm[i], 1e-12);
  }
  struct Case {
    AttitudeCommand cmd;
    int axis;            // 1 roll, 2 pitch, 3 yaw of the wrench
    std::array<int, 2> raised;
  };
  const double yaw_sp = g.yaw_p() / g.yaw_weight() * 2.0 * std::sin(0.5 * g.yaw_weight() * 0.1);
  const Vec3 inertia(g.ixx(), g.iyy(), g.izz());
  for (const Case& c : {Case{{0.1, 0.0, 0.0, hover, 0.0}, 1, {1, 2}}, Case{{0.0, 0.1, 0.0, hover, 0.0}, 2, {1, 3}},
                        Case{{0.0, 0.0, 0.0, hover, 0.1}, 3, {2, 3}}}) {
    SCOPED_TRACE(c.axis);
    VehicleState s = level;
    const std::array<double, 4> pwm = model_.control(c.cmd, g.att_p(), h, s);
    for (int i = 0; i < 4; ++i) {
      const bool up = i == c.raised[0] || i == c.raised[1];
      if (up) {
        EXPECT_GT(pwm[i], level.motor_pwm[i]) << "rotor " << i;
      } else {
        EXPECT_LT(pwm[i], level.motor_pwm[i]) << "rotor " << i;
      }
    }
    const std::array<double, 4> w = wrench(sim_, rotor_thrusts(sim_, pwm));
    const double sp = c.axis == 3 ? yaw_sp : g.att_p() * 2.0 * std::sin(0.05);
    const double want = inertia[c.axis - 1] * (g.rate_kp() + g.rate_ki() * h) * sp;
    EXPECT_NEAR(w[0], hover, 1e-12);
    EXPECT_NEAR(w[static_cast<std::size_t>(c.axis)], want, 1e-9 * std::abs(want));
    for (int k = 1; k <= 3; ++k) {
      if (k != c.axis) {
        EXPECT_NEAR(w[static_cast<std::size_t>(k)], 0.0, 1e-12);
      }
    }
  }
  {  // and the body follows: after 50 ms body z leans the commanded way
    VehicleState s = level;
    for (int k = 0; k < 5; ++k) model_.step({0.1, 0.0, 0.0, hover, 0.0}, in_, s);
    EXPECT_LT(body_z(s).y(), -0.01);
    EXPECT_NEAR(body_z(s).x(), 0.0, 1e-9);
    s = level;
    for (int k = 0; k < 5; ++k) model_.step({0.0, 0.1, 0.0, hover, 0.0}, in_, s);
    EXPECT_GT(body_z(s).x(), 0.01);
    EXPECT_NEAR(body_z(s).y(), 0.0, 1e-9);
  }
}

// Step response of the cascade to a 20 degree roll step: it reaches 63 % of the step about one
// attitude time constant 1 / att_p after the command (plus the rate loop's and the motors'
// lag), the body rate never exceeds max_rate_rp by more than the rate loop's overshoot, the
// step settles without steady error (the rate loop's integral) and does not leak into pitch.
// The plant's attitude response (PlantInstance::attitude_p) scales the time with it.
struct StepTrace {
  double t63 = 0.0, peak_rate = 0.0, final_roll = 0.0, max_pitch = 0.0, overshoot = 0.0;
};
StepTrace roll_step(const RotorModel& model, double mass, const PlantInstance* plant, double target) {
  VehicleState s;
  model.reset(Vec3(0, 0, 1), 0.0, mass, s);
  StepInputs in;
  in.mass = mass;
  in.plant = plant;
  const AttitudeCommand cmd{target, 0.0, 0.0, mass * kG / std::cos(target), 0.0};
  StepTrace r;
  double peak = 0.0;
  for (int k = 1; k <= 300; ++k) {
    model.step(cmd, in, s);
    if (r.t63 == 0.0 && s.euler[0] >= 0.632 * target) r.t63 = k * model.dt();
    peak = std::max(peak, s.euler[0]);
    r.peak_rate = std::max(r.peak_rate, std::abs(s.rates.x()));
    r.max_pitch = std::max(r.max_pitch, std::abs(s.euler[1]));
  }
  r.final_roll = s.euler[0];
  r.overshoot = (peak - target) / target;
  return r;
}

TEST_P(RotorPreset, AttitudeStepResponseAndRateLimit) {
  const RotorModel model(with("drag_quadratic: 0 drag_linear: 0"));
  const config::RotorModel& g = gains(sim_);
  const double target = 20.0 * std::numbers::pi / 180.0;
  const StepTrace nominal = roll_step(model, mass_, nullptr, target);
  std::printf("[ %-10s ] 20 deg roll step: 63%% at %.2f s (1/att_p = %.3f s), peak rate %.2f rad/s, overshoot %.1f%%\n",
              GetParam(), nominal.t63, 1.0 / g.att_p(), nominal.peak_rate, 100.0 * nominal.overshoot);
  EXPECT_GT(nominal.t63, 1.0 / g.att_p());
  EXPECT_LT(nominal.t63, 1.0 / g.att_p() + 0.1);
  EXPECT_LT(nominal.peak_rate, 1.1 * g.max_rate_rp());
  EXPECT_NEAR(nominal.final_roll, target, 1e-4);
  EXPECT_LT(nominal.overshoot, 0.1);
  EXPECT_LT(nominal.max_pitch, 1e-9);
  // A flight stack tuned to half the response time (att_p doubled) gets there sooner, a slow one
  // (0.3 s) later; a fast loop on a 35 degree step is held to the rate limit.
  PlantInstance fast, slow;
  fast.attitude_p = 2.0 * g.att_p();
  slow.attitude_p = 1.0 / 0.3;
  const StepTrace f = roll_step(model, mass_, &fast, target), w = roll_step(model, mass_, &slow, target);
  EXPECT_LT(f.t63, nominal.t63 - 0.03);
  EXPECT_GT(w.t63, nominal.t63 + 0.08);
  PlantInstance very_fast;
  very_fast.attitude_p = 1.0 / 0.03;
  const StepTrace big = roll_step(model, mass_, &very_fast, 35.0 * std::numbers::pi / 180.0);
  EXPECT_LT(big.peak_rate, 1.1 * g.max_rate_rp());
  EXPECT_GT(big.peak_rate, 0.9 * g.max_rate_rp());
}

// The Skyforge arm trains on flight stacks that are tuned: at the fastest attitude loop of its
// plant family a 5 degree step overshoots at most 10 % on the nominal motors and 25 % on the
// slowest; at 0.03 s (a sweep extreme) the same cascade on the same motors overshoots > 30 %
// (the attitude loop is then as fast as the motors and the rate loop; docs/SIMULATOR.md).
TEST(RotorModelArm, TrainingFamilyAttitudeLoopsAreDamped) {
  const auto cfg = load_experiment("", {"arm: SKYFORGE"});
  const RotorModel model(cfg.sim());
  const config::Plant& family = cfg.sim().plant();
  const double step = 5.0 * std::numbers::pi / 180.0, m = cfg.sim().airframe().mass();
  auto overshoot = [&](double response, double motor) {
    PlantInstance p;
    p.attitude_p = 1.0 / response;
    p.motor_time_constant = motor;
    return roll_step(model, m, &p, step).overshoot;
  };
  const double fastest = family.attitude_response().lo(), nominal_motor = cfg.sim().airframe().rotor().motor_time_constant();
  const double slowest_motor = family.motor_time_constant().hi();
  const double o_nom = overshoot(fastest, nominal_motor), o_slow = overshoot(fastest, slowest_motor);
  const double o_003 = overshoot(0.03, nominal_motor), o_005 = overshoot(0.05, nominal_motor);
  std::printf("5 deg roll step overshoot: %.3f s loop %.1f %% (motors %.3f s), %.1f %% (motors %.3f s); 0.05 s loop "
              "%.1f %%, 0.03 s loop %.1f %%\n",
              fastest, 100 * o_nom, nominal_motor, 100 * o_slow, slowest_motor, 100 * o_005, 100 * o_003);
  EXPECT_LT(o_nom, 0.10);
  EXPECT_LT(o_slow, 0.25);
  EXPECT_GT(o_005, o_nom);
  EXPECT_GT(o_003, 0.30);
}

// Motor lag: rotors commanded from hover to a new PWM follow w(t) = w_c + (w_0 - w_c) e^{-t/tau}
// with the plant's time constant (here the airframe's, then a plant instance's).
TEST_P(RotorPreset, MotorLagIsFirstOrder) {
  const RotorModel model(with("drag_quadratic: 0 drag_linear: 0"));
  const config::RotorModel& r = gains(sim_);
  for (const double tau : {r.motor_time_constant(), 0.08}) {
    SCOPED_TRACE(tau);
    PlantInstance pl;
    pl.motor_time_constant = tau;
    StepInputs in = in_;
    in.plant = &pl;
    VehicleState s;
    model.reset(Vec3::Zero(), 0.0, mass_, s);
    const double w0 = s.motor_omega[0];
    const std::array<double, 4> pwm{0.9, 0.9, 0.9, 0.9};
    const double wc = r.omega_min() + 0.9 * (r.omega_max() - r.omega_min());
    const double h = 1e-3;
    for (int k = 1; k <= 100; ++k) {
      model.substep(pwm, in, h, s);
      ASSERT_NEAR(s.motor_omega[0], wc + (w0 - wc) * std::exp(-k * h / tau), 1e-6 * wc) << "t=" << k * h;
    }
  }
}

// How a flown vehicle differs from the model enters the dynamics as documented: a thrust
// coefficient scale scales every rotor's thrust at the same PWM, a centre-of-mass offset adds
// (-c_y T, c_x T) to the roll and pitch torques, a yaw torque adds to tau_z, an inertia scale
// divides the angular acceleration. Checked on one short open-loop substep from rest.
TEST_P(RotorPreset, PlantDifferencesEnterTheDynamics) {
  const config::Sim sim = with("drag_quadratic: 0 drag_linear: 0");
  const RotorModel model(sim);
  const config::RotorModel& r = sim.airframe().rotor();
  const double h = 1e-6;
  auto run = [&](const PlantInstance& pl) {
    VehicleState s;
    model.reset(Vec3::Zero(), 0.0, mass_, s);
    StepInputs in = in_;
    in.plant = &pl;
    model.substep(s.motor_pwm, in, Vec3(r.ixx(), r.iyy(), r.izz()) * pl.inertia_scale, h, s);
    return s;
  };
  const VehicleState base = run(PlantInstance{});
  EXPECT_NEAR(base.velocity.z(), 0.0, 1e-12);
  PlantInstance strong;
  strong.thrust_scale = 1.2;
  EXPECT_NEAR(run(strong).velocity.z() / h, 0.2 * kG, 1e-5);
  PlantInstance offset;
  offset.com_x = 0.01;
  offset.com_y = -0.005;
  const VehicleState o = run(offset);
  EXPECT_NEAR(o.rates.x() / h, 0.005 * mass_ * kG / r.ixx(), 1e-3 * 0.005 * mass_ * kG / r.ixx());
  EXPECT_NEAR(o.rates.y() / h, 0.01 * mass_ * kG / r.iyy(), 1e-3 * 0.01 * mass_ * kG / r.iyy());
  PlantInstance twist;
  twist.yaw_torque = 1e-3;
  twist.inertia_scale = 2.0;
  EXPECT_NEAR(run(twist).rates.z() / h, 1e-3 / (2.0 * r.izz()), 1e-6 / r.izz());
}

// Closed loop under a centre-of-mass offset and a yaw torque: the rate loop's integral takes
// the steady error out (level attitude, yaw held at the setpoint) within 5 s.
TEST_P(RotorPreset, RateIntegralHoldsAgainstConstantTorques) {
  PlantInstance pl;
  pl.com_x = 0.004;
  pl.com_y = 0.003;
  pl.yaw_torque = 0.2 * gains(sim_).torque_coeff() / gains(sim_).thrust_coeff() * mass_ * kG;
  StepInputs in = in_;
  in.plant = &pl;
  VehicleState s;
  model_.reset(Vec3(0, 0, 1), 0.3, mass_, s);
  const AttitudeCommand hold{0.0, 0.0, 0.0, mass_ * kG, 0.3};
  double worst_yaw = 0.0;
  for (int k = 0; k < 500; ++k) {
    model_.step(hold, in, s);
    worst_yaw = std::max(worst_yaw, std::abs(s.euler[2] - 0.3));
  }
  std::printf("[ %-10s ] constant torques: yaw wanders up to %.3f rad, then settles\n", GetParam(), worst_yaw);
  EXPECT_GT(worst_yaw, 1e-3);  // the disturbance did act
  EXPECT_NEAR(s.euler[0], 0.0, 1e-3);
  EXPECT_NEAR(s.euler[1], 0.0, 1e-3);
  EXPECT_NEAR(s.euler[2], 0.3, 2e-3);
}

// The observation-latency probe: the state `L` substeps before the end of a step is the state
// after substeps - L substeps of the same step (the same command and inputs).
TEST_P(RotorPreset, ProbeIsTheStateThatManySubstepsEarlier) {
  const int n = model_.substeps();
  VehicleState a;
  model_.reset(Vec3(0, 0, 1), 0.0, mass_, a);
  const AttitudeCommand cmd{0.2, -0.1, 0.0, 1.1 * mass_ * kG, 0.1};
  for (int k = 0; k < 10; ++k) model_.step(cmd, in_, a);
  for (const int late : {1, n / 2, n}) {
    SCOPED_TRACE(late);
    VehicleState s = a, probe, replay = a;
    model_.step(cmd, in_, s, StepProbe{late, &probe});
    const double h = model_.dt() / n;
    for (int k = 0; k < n - late; ++k) model_.substep(model_.control(cmd, gains(sim_).att_p(), h, replay), in_, h, replay);
    EXPECT_TRUE(bits_equal(probe.position.data(), replay.position.data(), 3));
    EXPECT_TRUE(bits_equal(probe.velocity.data(), replay.velocity.data(), 3));
    EXPECT_TRUE(bits_equal(probe.attitude.coeffs().data(), replay.attitude.coeffs().data(), 4));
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

// q and -q are the same attitude: the controller must take the short way round either way.
TEST_P(RotorPreset, ControlIgnoresQuaternionSign) {
  VehicleState s;
  model_.reset(Vec3(0, 0, 1), 0.0, mass_, s);
  s.attitude = quat_from_euler(0.2, -0.1, 0.4);
  s.rates = Vec3(0.3, 0.2, -0.1);
  VehicleState flipped = s;
  flipped.attitude.coeffs() = -s.attitude.coeffs();
  const AttitudeCommand cmd{-0.1, 0.25, 0.2, mass_ * kG};
  const double h = model_.dt() / model_.substeps();
  const std::array<double, 4> a = model_.control(cmd, sim_.airframe().rotor().att_p(), h, s),
                              b = model_.control(cmd, sim_.airframe().rotor().att_p(), h, flipped);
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
  const double p = sim_.airframe().rotor().att_p(), h = model_.dt() / model_.substeps();
  VehicleState c = s;
  for (const double pwm : model_.control(full, p, h, c)) EXPECT_EQ(pwm, 1.0);
  c = s;
  for (const double pwm : model_.control({0.0, 0.0, 0.0, -5.0}, p, h, c)) EXPECT_EQ(pwm, 0.0);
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
  const double h = model_.dt() / model_.substeps();
  VehicleState c = s;
  const std::array<double, 4> pwm = model_.control(cmd, r.att_p(), h, c);
  EXPECT_NEAR(pwm[1], 1.0, 1e-12);  // at the top (up to the rounding of the offset shift)
  EXPECT_NEAR(pwm[2], 1.0, 1e-12);
  EXPECT_LT(pwm[0], 0.99);
  EXPECT_NEAR(pwm[0], pwm[3], 1e-12);
  const std::array<double, 4> w = wrench(sim_, rotor_thrusts(sim_, pwm));
  EXPECT_LT(w[0], model_.max_thrust());
  const double want = r.ixx() * (r.rate_kp() + r.rate_ki() * h) * r.att_p() * 2.0 * std::sin(0.05);
  EXPECT_NEAR(w[1], want, 1e-9 * want);
  // Closed loop: the roll is reached while climbing at (almost) full thrust.
  for (int k = 0; k < 400; ++k) model_.step(cmd, in_, s);
  EXPECT_NEAR(s.euler[0], 0.1, 1e-4);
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
      const std::array<double, 4> pwm = model_.control(cmd, sim_.airframe().rotor().att_p(), 0.01, s);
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
