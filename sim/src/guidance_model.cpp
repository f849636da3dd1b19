#include "skyforge/sim/guidance_model.h"

#include <algorithm>
#include <cmath>

namespace skyforge::sim {
namespace {

// exp(A t) for a 2x2 matrix by scaling and squaring with a degree-12 Taylor series: accurate to
// double precision for the well-conditioned PD systems here, and run only at construction.
Eigen::Matrix2d expm2(const Eigen::Matrix2d& a) {
  const double norm = a.cwiseAbs().rowwise().sum().maxCoeff();
  int squarings = 0;
  double scale = 1.0;
  while (norm * scale > 0.5) {
    scale *= 0.5;
    ++squarings;
  }
  const Eigen::Matrix2d as = a * scale;
  Eigen::Matrix2d term = Eigen::Matrix2d::Identity(), sum = Eigen::Matrix2d::Identity();
  for (int k = 1; k <= 12; ++k) {
    term = term * as / k;
    sum += term;
  }
  for (int i = 0; i < squarings; ++i) sum = sum * sum;
  return sum;
}

Eigen::Matrix2d pd_propagator(double kp, double kd, double t) {
  Eigen::Matrix2d a;
  a << 0.0, 1.0, -kp, -kd;
  return expm2(a * t);
}

struct Inner {
  double roll, roll_dot, pitch, pitch_dot, yaw, yaw_dot, thrust;
};

}  // namespace

GuidanceModel::Propagators GuidanceModel::make(const config::GuidanceModel& g, double t) {
  Propagators p;
  p.t = t;
  p.roll = pd_propagator(g.roll_kp(), g.roll_kd(), t);
  p.pitch = pd_propagator(g.pitch_kp(), g.pitch_kd(), t);
  p.yaw_rate_decay = std::exp(-g.yaw_rate_kp() * t);
  p.yaw_gain = (1.0 - p.yaw_rate_decay) / g.yaw_rate_kp();
  p.thrust_decay = std::exp(-g.thrust_kp() * t);
  return p;
}

GuidanceModel::GuidanceModel(const config::Sim& cfg)
    : airframe_(cfg.airframe()),
      dt_(cfg.dt()),
      substeps_(static_cast<int>(cfg.substeps())),
      h_(cfg.dt() / cfg.substeps()),
      gravity_(cfg.gravity()),
      max_thrust_(cfg.airframe().max_thrust()),
      full_(make(cfg.airframe().guidance(), h_)),
      half_(make(cfg.airframe().guidance(), 0.5 * h_)) {}

void GuidanceModel::reset(const Vec3& position, double yaw, double mass, VehicleState& s) const {
  s = VehicleState{};
  s.position = position;
  s.euler = Vec3(0.0, 0.0, yaw);
  s.attitude = quat_from_euler(0.0, 0.0, yaw);
  s.thrust = std::min(mass * gravity_, max_thrust_);
}

void GuidanceModel::step(const AttitudeCommand& cmd, const StepInputs& in, VehicleState& s,
                         const StepProbe& probe) const {
  const double thrust_scale = in.plant ? in.plant->thrust_scale : 1.0;
  const double thrust_c = std::clamp(cmd.thrust, 0.0, max_thrust_) * thrust_scale;
  const double inv_m = 1.0 / in.mass;
  const Vec3 g(0.0, 0.0, -gravity_);

  // Exact inner-loop solution `p` applied to state `x` (error coordinates around the command).
  auto propagate = [&](const Propagators& p, const Inner& x) {
    Inner y;
    const Eigen::Vector2d r = p.roll * Eigen::Vector2d(x.roll - cmd.roll, x.roll_dot);
    const Eigen::Vector2d q = p.pitch * Eigen::Vector2d(x.pitch - cmd.pitch, x.pitch_dot);
    y.roll = r[0] + cmd.roll;
    y.roll_dot = r[1];
    y.pitch = q[0] + cmd.pitch;
    y.pitch_dot = q[1];
    const double rate_err = x.yaw_dot - cmd.yaw_rate;
    y.yaw_dot = cmd.yaw_rate + rate_err * p.yaw_rate_decay;
    y.yaw = x.yaw + cmd.yaw_rate * p.t + rate_err * p.yaw_gain;
    y.thrust = thrust_c + (x.thrust - thrust_c) * p.thrust_decay;
    return y;
  };
  auto accel = [&](const Inner& x, double thrust, const Vec3& v) -> Vec3 {
    return thrust * inv_m * body_z_from_euler(x.roll, x.pitch, x.yaw) + g +
           (drag_force(airframe_, v, in.wind) + in.external_force) * inv_m;
  };
  // The thrust lag (0.26 ms) is much faster than a substep, so RK4 sampling it at the stage
  // times would misjudge its transient. Thrust is split as thrust_c + dT exp(-k t): RK4 carries
  // the commanded part, and the transient's exact velocity and position increments are added
  // along the body z axis at the substep start (it turns by ~1e-4 rad during the transient).
  const double k_t = airframe_.guidance().thrust_kp();
  const double dv_gain = (1.0 - full_.thrust_decay) / k_t;      // integral of exp(-k t) over h
  const double dp_gain = h_ / k_t - dv_gain / k_t;               // double integral over h

  if (probe.out && probe.substeps_before_end >= substeps_) *probe.out = s;  // a whole period old
  Inner x{s.euler[0], s.rates[0], s.euler[1], s.rates[1], s.euler[2], s.rates[2], s.thrust};
  Vec3 p = s.position, v = s.velocity;
  // The integrated state into a vehicle state (the end of the step, or the probe's substep).
  auto store = [&](VehicleState& o) {
    o.position = p;
    o.velocity = v;
    o.euler = Vec3(x.roll, x.pitch, x.yaw);
    o.rates = Vec3(x.roll_dot, x.pitch_dot, x.yaw_dot);
    o.thrust = x.thrust;
    o.attitude = quat_from_euler(x.roll, x.pitch, x.yaw);
    o.acceleration = accel(x, x.thrust, v);
  };
  for (int k = 0; k < substeps_; ++k) {
    const Inner xm = propagate(half_, x);
    const Inner x1 = propagate(full_, x);
    const double thrust = thrust_c;
    const Vec3 transient = (x.thrust - thrust_c) * inv_m * body_z_from_euler(x.roll, x.pitch, x.yaw);
    const Vec3 k1v = accel(x, thrust, v), k1p = v;
    const Vec3 v2 = v + 0.5 * h_ * k1v;
    const Vec3 k2v = accel(xm, thrust, v2), k2p = v2;
    const Vec3 v3 = v + 0.5 * h_ * k2v;
    const Vec3 k3v = accel(xm, thrust, v3), k3p = v3;
    const Vec3 v4 = v + h_ * k3v;
    const Vec3 k4v = accel(x1, thrust, v4), k4p = v4;
    p += (h_ / 6.0) * (k1p + 2.0 * k2p + 2.0 * k3p + k4p) + dp_gain * transient;
    v += (h_ / 6.0) * (k1v + 2.0 * k2v + 2.0 * k3v + k4v) + dv_gain * transient;
    x = x1;
    if (probe.out && probe.substeps_before_end > 0 && k + 1 == substeps_ - probe.substeps_before_end) {
      *probe.out = s;
      store(*probe.out);
    }
  }
  store(s);
}

}  // namespace skyforge::sim
