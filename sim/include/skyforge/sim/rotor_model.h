// Full 6-DOF quadrotor with four rotors in X configuration under a flight stack's attitude
// controller: the realistic plant (docs/SIMULATOR.md, "ROTOR" and "The plant family").
//
// State: position, velocity (world), attitude quaternion (body -> world), body rates, the four
// rotor speeds; the rate controller's integral and last rates. Dynamics (body FLU, world ENU):
//   p_dot     = v
//   v_dot     = (R e_z sum_i kf w_i^2 + drag(v - wind) + F_ext) / m - g e_z
//   q_dot     = 1/2 q (x) (0, omega)
//   omega_dot = I^-1 (tau - omega x I omega),
//               tau = sum_i (r_i - c) x (0, 0, kf w_i^2) + yaw drag torques + yaw disturbance
//   w_i_dot   = (w_cmd_i - w_i) / tau_m,  w_cmd_i = w_min + pwm_i (w_max - w_min), pwm_i in [0, 1]
// with c the centre-of-mass offset. Rotor layout (FLU, L = arm length, d = L / sqrt 2), PX4
// quad-X numbering:
//   0 front-right (+d, -d)  CCW    1 back-left (-d, +d)  CCW
//   2 front-left  (+d, +d)  CW     3 back-right (-d, -d) CW
// A CCW rotor (angular velocity +z) exerts a -z drag torque km w^2 on the body, a CW one +z.
//
// Flight stack (evaluated at the start of every substep, zero-order hold), shaped like PX4's
// mc_att_control and mc_rate_control:
//  1. attitude: the desired attitude is (roll, pitch) at the commanded yaw. Tilt first: the
//     shortest rotation that takes the body z axis onto the desired one, then the remaining yaw
//     rotation scaled by yaw_weight; the error quaternion's vector part (times 2) times
//     (att_p, att_p, yaw_p / yaw_weight) is the body-rate setpoint, each axis limited to
//     max_rate_rp / max_rate_yaw;
//  2. rates: alpha = rate_kp e + integral(rate_ki e) - rate_kd d(omega)/dt (the integral's
//     contribution bounded per axis by rate_i_limit), torque = I alpha with the model's inertia;
//  3. mixer (airmode): the model's allocation matrix inverted for per-rotor thrusts, and when a
//     rotor leaves its range, yaw is given up first, then collective, to keep the roll/pitch
//     torque; rotor speed from the model's kf, as PWM.
// The flown vehicle may differ from the model the stack assumes (PlantInstance: attitude gain,
// motor lag, thrust and torque coefficients, inertia, mass, centre of mass, a yaw torque).
// Integration: classic RK4 over sim.substeps substeps, quaternion renormalised after each.
#pragma once

#include <Eigen/Core>

#include "skyforge/sim/vehicle.h"

namespace skyforge::sim {

class RotorModel final : public VehicleModel {
 public:
  explicit RotorModel(const config::Sim& cfg);
  void reset(const Vec3& position, double yaw, double mass, VehicleState& s) const override;
  void step(const AttitudeCommand& cmd, const StepInputs& in, VehicleState& s,
            const StepProbe& probe = {}) const override;
  std::string_view name() const override { return "rotor"; }
  double dt() const override { return dt_; }
  int substeps() const override { return substeps_; }
  double max_thrust() const override { return max_thrust_; }

  // One RK4 substep of length h with fixed PWM (exposed for benchmarks and tests), for the
  // flown vehicle `plant` (null: the model) with body inertia `inertia` (diagonal: the
  // airframe's times the plant's scale plus the payload's, see payload_inertia).
  void substep(const std::array<double, 4>& pwm, const StepInputs& in, const Eigen::Vector3d& inertia, double h,
               VehicleState& s) const;
  void substep(const std::array<double, 4>& pwm, const StepInputs& in, double h, VehicleState& s) const {
    substep(pwm, in, inertia_, h, s);
  }
  const Eigen::Vector3d& inertia() const { return inertia_; }
  // The flight stack over one substep of length h: the attitude loop's body-rate setpoint, then
  // the rate loop (updates its integral and last rates in `s`) and the mixer; returns the PWM.
  std::array<double, 4> control(const AttitudeCommand& cmd, double attitude_p, double h, VehicleState& s) const;
  // The attitude loop alone: the body-rate setpoint for `cmd` at attitude q (rad/s, limited).
  Eigen::Vector3d rate_setpoint(const AttitudeCommand& cmd, const Quat& q, double attitude_p) const;
  int substeps_per_step() const { return substeps_; }

 private:
  config::Airframe airframe_;
  double dt_;
  int substeps_;
  double gravity_;
  double max_thrust_;
  // Precomputed constants (allocation matrix inverse, inertia, rotor positions) live here.
  Eigen::Matrix4d alloc_inv_;
  Eigen::Vector3d inertia_;      // diagonal
  std::array<double, 4> rotor_x_{}, rotor_y_{}, yaw_sign_{};
  double kf_, km_, tau_m_, w_min_, w_max_;
};

}  // namespace skyforge::sim
