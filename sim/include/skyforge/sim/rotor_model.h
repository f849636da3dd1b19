// Full 6-DOF quadrotor with four rotors in X configuration.
//
// State: position, velocity (world), attitude quaternion (body -> world), body rates, the four
// rotor speeds. Dynamics (body FLU, world ENU):
//   p_dot     = v
//   v_dot     = (R e_z sum_i kf w_i^2 + drag(v - wind) + F_ext) / m - g e_z
//   q_dot     = 1/2 q (x) (0, omega)
//   omega_dot = I^-1 (tau - omega x I omega),  tau = sum_i r_i x (0, 0, kf w_i^2) + yaw drag torques
//   w_i_dot   = (w_cmd_i - w_i) / tau_m,  w_cmd_i = w_min + pwm_i (w_max - w_min), pwm_i in [0, 1]
// Rotor layout (FLU, L = arm length, d = L / sqrt 2), PX4 quad-X numbering:
//   0 front-right (+d, -d)  CCW    1 back-left (-d, +d)  CCW
//   2 front-left  (+d, +d)  CW     3 back-right (-d, -d) CW
// A CCW rotor (angular velocity +z) exerts a -z drag torque km w^2 on the body, a CW one +z.
//
// Inner loop, evaluated at the start of every substep (zero-order hold over the substep):
// attitude error from the commanded roll and pitch at the current yaw (quaternion error) and
// the commanded yaw rate give a desired angular acceleration (att_kp * err - att_kd * omega,
// yaw_rate_kp * (r_c - r)), turned into torque with the inertia (plus omega x I omega); the
// mixer inverts the allocation matrix for per-rotor thrusts, clamps them to the rotor's range
// (saturation) and converts to PWM. Integration: classic RK4 over sim.substeps substeps,
// quaternion renormalised after each substep.
#pragma once

#include <Eigen/Core>

#include "skyforge/sim/vehicle.h"

namespace skyforge::sim {

class RotorModel final : public VehicleModel {
 public:
  explicit RotorModel(const config::Sim& cfg);
  void reset(const Vec3& position, double yaw, double mass, VehicleState& s) const override;
  void step(const AttitudeCommand& cmd, const StepInputs& in, VehicleState& s) const override;
  std::string_view name() const override { return "rotor"; }
  double dt() const override { return dt_; }
  double max_thrust() const override { return max_thrust_; }

  // One RK4 substep of length h with fixed PWM (exposed for benchmarks and tests), with the
  // body's inertia (diagonal: the airframe's plus the payload's, see payload_inertia).
  void substep(const std::array<double, 4>& pwm, const StepInputs& in, const Eigen::Vector3d& inertia, double h,
               VehicleState& s) const;
  void substep(const std::array<double, 4>& pwm, const StepInputs& in, double h, VehicleState& s) const {
    substep(pwm, in, inertia_, h, s);
  }
  const Eigen::Vector3d& inertia() const { return inertia_; }
  // The inner attitude controller + mixer: PWM for the command in the current state.
  std::array<double, 4> control(const AttitudeCommand& cmd, double mass, const VehicleState& s) const;
  int substeps() const { return substeps_; }

 private:
  config::Airframe airframe_;
  double dt_;
  int substeps_;
  double gravity_;
  double max_thrust_;
  // Precomputed constants (allocation matrix inverse, inertia, rotor positions) live here.
  Eigen::Matrix4d alloc_inv_;
  Eigen::Vector3d inertia_;      // diagonal
  Eigen::Vector3d inertia_inv_;
  std::array<double, 4> rotor_x_{}, rotor_y_{}, yaw_sign_{};
  double kf_, km_, tau_m_, w_min_, w_max_;
};

}  // namespace skyforge::sim
