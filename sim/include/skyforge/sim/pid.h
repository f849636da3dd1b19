// Classic cascaded PID position controller: the baseline the learned policies are measured
// against, on exactly the same observations and action interface.
//   v_des = pos_kp * (p_t - p), |v_des| <= max_speed
//   a_des = vel_kp * (v_des - v) + vel_ki * integral(v_des - v) + vel_kd * d/dt(v_des - v),
//           horizontal |a_des| <= max_accel, integral term per axis <= integral_limit
//   f     = m_nominal * (a_des + g e_z), tilted at most max_tilt from vertical
//   thrust = |f|; roll, pitch put the body z axis along f at the current yaw.
// Tuned once for the nominal (dry) mass: with a payload the thrust it commands is too small
// until the integral catches up, which is what the paper's "PID needs re-tuning" claim is about.
#pragma once

#include <array>
#include <span>

#include "skyforge/config/config.pb.h"
#include "skyforge/sim/env.h"

namespace skyforge::sim {

class PidController {
 public:
  PidController(const config::Pid& cfg, const EnvModel& model);
  void reset();
  // raw_obs: the environment's un-normalised observation (10 or 13 variables).
  std::array<float, kActionDim> act(std::span<const float> raw_obs);
  double nominal_mass() const { return mass_; }

 private:
  config::Pid cfg_;
  const EnvModel& model_;
  double mass_;
  double g_;
  double dt_;
  int offset_;  // 0 with accelerations observed, 3 without
  Vec3 integral_ = Vec3::Zero();
  Vec3 prev_err_ = Vec3::Zero();
  bool first_ = true;
};

}  // namespace skyforge::sim
