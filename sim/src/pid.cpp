#include "skyforge/sim/pid.h"

#include <algorithm>
#include <cmath>

namespace skyforge::sim {

PidController::PidController(const config::Pid& cfg, const EnvModel& model)
    : cfg_(cfg),
      model_(model),
      mass_(cfg.nominal_mass() > 0 ? cfg.nominal_mass() : model.dry_mass()),
      g_(model.config().sim().gravity()),
      dt_(model.dt()),
      offset_(model.obs_dim() == kMaxObsDim ? 0 : 3) {}

void PidController::reset() {
  integral_.setZero();
  prev_err_.setZero();
  first_ = true;
}

std::array<float, kActionDim> PidController::act(std::span<const float> obs) {
  auto at = [&](int full_index) { return static_cast<double>(obs[full_index - offset_]); };
  const Vec3 e(at(kObsDx), at(kObsDy), at(kObsDz));
  const Vec3 v(at(kObsVx), at(kObsVy), at(kObsVz));
  const double yaw = at(kObsYaw);

  Vec3 v_des = cfg_.pos_kp() * e;
  if (v_des.norm() > cfg_.max_speed()) v_des *= cfg_.max_speed() / v_des.norm();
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
  const double a_xy = std::hypot(a.x(), a.y());
  if (a_xy > cfg_.max_accel()) {
    a.x() *= cfg_.max_accel() / a_xy;
    a.y() *= cfg_.max_accel() / a_xy;
  }
  Vec3 f = mass_ * (a + Vec3(0, 0, g_));
  // Never ask for downward thrust; keep the tilt within max_tilt by shrinking the horizontal part.
  f.z() = std::max(f.z(), 0.05 * mass_ * g_);
  const double f_xy = std::hypot(f.x(), f.y());
  const double max_xy = f.z() * std::tan(cfg_.max_tilt());
  if (f_xy > max_xy) {
    f.x() *= max_xy / f_xy;
    f.y() *= max_xy / f_xy;
  }

  // Body z along f: rotate f into the yaw frame, then pitch = atan2(fx', fz), roll from fy'.
  const double c = std::cos(yaw), s = std::sin(yaw);
  const double fx = c * f.x() + s * f.y();
  const double fy = -s * f.x() + c * f.y();
  AttitudeCommand cmd;
  cmd.pitch = std::atan2(fx, f.z());
  cmd.roll = std::atan2(-fy, std::hypot(fx, f.z()));
  cmd.thrust = f.norm();
  return model_.unscale_action(cmd);
}

}  // namespace skyforge::sim
