// Classic cascaded PID position controller: the baseline the learned policies are measured
// against, on exactly the same observations and action interface.
//   v_des = pos_kp * (p_t - p), |v_des| <= max_speed
//   a_des = vel_kp * (v_des - v) + vel_ki * integral(v_des - v) + vel_kd * d/dt(v_des - v),
//           horizontal |a_des| <= max_accel, integral term per axis <= integral_limit
//   f     = m_ff * (a_des + g e_z), tilted at most max_tilt from vertical
//   thrust = |f|; roll, pitch put the body z axis along f at the current yaw.
// m_ff is the nominal (dry) mass (`pid`: with a payload the thrust it commands is too small
// until the integral catches up, which is what the paper's "PID needs re-tuning" claim is
// about), or an online estimate of the mass (`pid_payload`, mass_estimate_time_constant > 0):
// m_meas = T_prev cos(tilt_prev) / (a_z + g) from the thrust it commanded last step and the
// observed vertical acceleration (needs env.observe_acceleration), low-pass filtered and
// bounded to [nominal, nominal + max_extra_mass]. The envelope is the environment's: tilt at
// most min(max_tilt, env.max_tilt_command), speed at most env.cruise_speed when that is set
// (95 % of it under the speed governor, speed_setpoint_limit), thrust at most
// env.max_thrust_command (the horizontal part is cut first). Its command goes through the same
// flight command as a policy's (governor, rate limit). On the printing task (the observation
// carries the moving reference, env.observe_reference) it tracks the nozzle tip's reference with
// the reference's velocity and acceleration as feed-forward (act() below).
#pragma once

#include <array>
#include <span>

#include "skyforge/config/config.pb.h"
#include "skyforge/sim/env.h"

namespace skyforge::sim {

// Under the speed governor a velocity setpoint at the bound itself is never reached (the governor
// slows the approach to it), so the velocity integral winds up on the way and the PID overshoots
// the waypoint: measured on 100 C1 trials, 16.7 mm settled error instead of 5.6 mm at 95 %.
inline constexpr double kGovernorHeadroom = 0.95;
// The PID's speed setpoint bound: min(cfg.max_speed, env.cruise_speed, with the headroom under
// the governor).
double speed_setpoint_limit(const config::Pid& cfg, const EnvModel& model);

// What a tracking controller adds to the error feedback (the printing task: the reference's
// velocity and acceleration, in the observation's frame).
struct Feedforward {
  Vec3 velocity = Vec3::Zero();      // m/s, added to the velocity setpoint
  Vec3 acceleration = Vec3::Zero();  // m/s^2, added to the acceleration the velocity loop asks for
};

class PidController {
 public:
  PidController(const config::Pid& cfg, const EnvModel& model);
  void reset();
  // raw_obs: the environment's un-normalised observation (any layout of flight_command.h; in
  // the HEADING frame everything is in the held heading's frame and the yaw is 0 there).
  // With ff: v_des = pos_kp e + ff.velocity (bounded as above), a_des = the velocity loop's +
  // ff.acceleration (bounded as above). When the observation carries a moving reference
  // (env.observe_reference: the printing task, whose target is the nozzle tip's), the
  // feed-forward comes from it unless ff is given, and the body tracks the tip's target moved
  // back by print.nozzle_offset at the attitude the feed-forward acceleration needs.
  std::array<float, kActionDim> act(std::span<const float> raw_obs, const Feedforward* ff = nullptr);
  double nominal_mass() const { return mass_; }
  // The mass the feed-forward uses now (the estimate, or the nominal mass).
  double feedforward_mass() const { return m_hat_; }

 private:
  config::Pid cfg_;
  const EnvModel& model_;
  double mass_;
  double g_;
  double dt_;
  int ax_, dx_, vx_, yaw_;  // where the acceleration, position error, velocity and yaw are (-1: absent)
  double max_tilt_, max_speed_, max_thrust_;
  bool estimate_;
  Vec3 integral_ = Vec3::Zero();
  Vec3 prev_err_ = Vec3::Zero();
  bool first_ = true;
  double m_hat_ = 0.0;
  double last_vertical_thrust_ = 0.0;  // T cos(tilt) commanded in the previous step, N
  int ref_v_, ahead1_;  // the moving reference's slots (env.observe_reference), -1: absent
  Vec3 nozzle_;         // print.nozzle_offset: the target is the tip's when the reference is observed
};

}  // namespace skyforge::sim
