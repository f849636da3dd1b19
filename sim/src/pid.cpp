#include "skyforge/sim/pid.h"

#include <algorithm>
#include <cmath>


namespace skyforge::sim {

double speed_setpoint_limit(const config::Pid& cfg, const EnvModel& model) {
  const double cruise = model.config().env().cruise_speed();
  if (!(cruise > 0)) return cfg.max_speed();
  const double bound = model.flight().max_speed > 0.0 ? kGovernorHeadroom * cruise : cruise;
  return std::min(cfg.max_speed(), bound);
}

PidController::PidController(const config::Pid& cfg, const EnvModel& model)
    : cfg_(cfg),
      model_(model),
      mass_(cfg.nominal_mass() > 0 ? cfg.nominal_mass() : model.dry_mass()),
      g_(model.config().sim().gravity()),
      dt_(model.dt()),
      ax_(model.obs_index(kObsAx)),
      dx_(model.obs_index(kObsDx)),
      vx_(model.obs_index(kObsVx)),
      yaw_(model.obs_index(kObsYaw)),
      max_tilt_(std::min(cfg.max_tilt(), model.config().env().max_tilt_command())),
      max_speed_(speed_setpoint_limit(cfg, model)),
      max_thrust_(model.config().env().max_thrust_command()),
      estimate_(cfg.mass_estimate_time_constant() > 0 && model.observes_acceleration()),
      m_hat_(mass_),
      ref_v_(model.obs_index(kObsRefVx)),
      ahead1_(model.obs_index(kObsAhead1X)),
      nozzle_(model.config().print().nozzle_offset().x(), model.config().print().nozzle_offset().y(),
              model.config().print().nozzle_offset().z()) {}

void PidController::reset() {
  integral_.setZero();
  prev_err_.setZero();
  first_ = true;
  m_hat_ = mass_;
  last_vertical_thrust_ = 0.0;
}

std::array<float, kActionDim> PidController::act(std::span<const float> obs, const Feedforward* ff) {
  auto vec = [&](int at) { return Vec3(obs[static_cast<std::size_t>(at)], obs[static_cast<std::size_t>(at) + 1],
                                       obs[static_cast<std::size_t>(at) + 2]); };
  Vec3 e = vec(dx_);
  const Vec3 v = vec(vx_);
  Feedforward from_obs;
  if (ref_v_ >= 0 && !ff) {
    // A moving reference for the nozzle tip (the printing task): the reference's velocity, its
    // acceleration from the look-ahead point (a constant-acceleration fit over L: r_1 = v L +
    // a L^2 / 2), and the body's target (the level body's, that puts the tip on the reference)
    // moved to the attitude that acceleration needs (a feed-forward: the measured tilt does not
    // feed back through the lever arm).
    const double L = model_.flight().reference_lookahead;
    from_obs.velocity = vec(ref_v_);
    from_obs.acceleration = 2.0 * (vec(ahead1_) - from_obs.velocity * L) / (L * L);
    const double a_max = cfg_.max_accel();
    if (from_obs.acceleration.norm() > a_max) from_obs.acceleration *= a_max / from_obs.acceleration.norm();
    ff = &from_obs;
  }
  if (ref_v_ >= 0) {
    const Vec3 f = ff->acceleration + Vec3(0, 0, g_);
    double roll = 0.0, pitch = 0.0;
    skyforge_fc_attitude_for(f.data(), 0.0, &roll, &pitch);
    e += nozzle_ - quat_from_euler(roll, pitch, 0.0) * nozzle_;  // the target is the level body's
  }
  const double yaw = yaw_ >= 0 ? static_cast<double>(obs[static_cast<std::size_t>(yaw_)]) : 0.0;

  // Mass estimate from the last step's vertical thrust and the measured vertical acceleration.
  if (estimate_ && !first_) {
    const double az_g = static_cast<double>(obs[static_cast<std::size_t>(ax_) + 2]) + g_;
    if (az_g > 0.3 * g_) {
      const double m_meas = std::clamp(last_vertical_thrust_ / az_g, mass_, mass_ + cfg_.max_extra_mass());
      m_hat_ += std::min(1.0, dt_ / cfg_.mass_estimate_time_constant()) * (m_meas - m_hat_);
    }
  }

  Vec3 v_des = cfg_.pos_kp() * e;
  if (ff) v_des += ff->velocity;
  if (v_des.norm() > max_speed_) v_des *= max_speed_ / v_des.norm();
  const Vec3 ev = v_des - v;

  // Integral with clamping anti-windup: each axis' contribution stays within integral_limit.
  if (cfg_.vel_ki() > 0) {
    integral_ += ev * dt_;
    const double lim = cfg_.integral_limit() / cfg_.vel_ki();
    integral_ = integral_.cwiseMax(-lim).cwiseMin(lim);
  }
  const Vec3 dev = first_ ? Vec3::Zero() : Vec3((ev - prev_err_) / dt_);
  prev_err_ = ev;
  first_ = false;

  Vec3 a = cfg_.vel_kp() * ev + cfg_.vel_ki() * integral_ + cfg_.vel_kd() * dev;
  if (ff) a += ff->acceleration;
  const double a_xy = std::hypot(a.x(), a.y());
  if (a_xy > cfg_.max_accel()) {
    a.x() *= cfg_.max_accel() / a_xy;
    a.y() *= cfg_.max_accel() / a_xy;
  }
  if (model_.flight().action_space == SKYFORGE_FC_ACTION_ACCELERATION) {
    // The flight command turns a desired acceleration into thrust against its disturbance
    // estimate (gravity, the mass, the wind): ask for the acceleration itself.
    const skyforge_fc_params& fp = model_.flight();
    const auto rp = model_.tilt_to_square(-a.y() / fp.max_accel_xy, a.x() / fp.max_accel_xy);
    return {static_cast<float>(rp[0]), static_cast<float>(rp[1]),
            static_cast<float>(std::clamp(a.z() / fp.max_accel_z, -1.0, 1.0))};
  }
  Vec3 f = m_hat_ * (a + Vec3(0, 0, g_));
  // Never ask for downward thrust; keep the tilt within max_tilt and the thrust within the
  // airframe's by shrinking the horizontal part (height first).
  f.z() = std::clamp(f.z(), 0.05 * m_hat_ * g_, max_thrust_);
  skyforge_fc_limit_horizontal(f.data(), max_tilt_, max_thrust_);
  last_vertical_thrust_ = f.z();

  // Body z along f at the current yaw (the command frame's heading).
  AttitudeCommand cmd;
  skyforge_fc_attitude_for(f.data(), yaw, &cmd.roll, &cmd.pitch);
  cmd.thrust = f.norm();
  return model_.unscale_action(cmd, model_.dry_mass());
}

}  // namespace skyforge::sim
