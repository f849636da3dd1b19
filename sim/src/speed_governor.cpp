#include "skyforge/sim/speed_governor.h"

#include <algorithm>
#include <cmath>

namespace skyforge::sim {

Vec3 thrust_vector(const AttitudeCommand& cmd, double yaw) {
  const double bx = std::cos(cmd.roll) * std::sin(cmd.pitch);
  const double by = -std::sin(cmd.roll);
  const double bz = std::cos(cmd.roll) * std::cos(cmd.pitch);
  const double c = std::cos(yaw), s = std::sin(yaw);
  return cmd.thrust * Vec3(c * bx - s * by, s * bx + c * by, bz);
}

AttitudeCommand attitude_for_thrust(const Vec3& f, double yaw) {
  // Into the yaw frame, then pitch = atan2(f_x', f_z), roll from f_y' (the PID's inverse).
  const double c = std::cos(yaw), s = std::sin(yaw);
  const double fx = c * f.x() + s * f.y();
  const double fy = -s * f.x() + c * f.y();
  AttitudeCommand cmd;
  cmd.pitch = std::atan2(fx, f.z());
  cmd.roll = std::atan2(-fy, std::hypot(fx, f.z()));
  cmd.thrust = f.norm();
  return cmd;
}

void limit_horizontal(Vec3& f, double max_tilt, double max_thrust) {
  const double f_xy = std::hypot(f.x(), f.y());
  const double max_xy = std::min(f.z() * std::tan(max_tilt), std::sqrt(std::max(0.0, max_thrust * max_thrust - f.z() * f.z())));
  if (f_xy > max_xy) {
    f.x() *= max_xy / f_xy;
    f.y() *= max_xy / f_xy;
  }
}

namespace {

// The thrusts T >= 0 along unit direction b for which |c + k T b| <= r: an interval [lo, hi],
// empty (lo > hi) when the line misses the ball.
struct Interval {
  double lo, hi;
  bool empty() const { return lo > hi; }
  bool contains(double t) const { return t >= lo && t <= hi; }
};

Interval thrusts_inside(const Vec3& c, double k, const Vec3& b, double r2) {
  const double beta = c.dot(b);
  const double disc = beta * beta - c.squaredNorm() + r2;
  if (disc < 0.0) return {1.0, 0.0};
  const double root = std::sqrt(disc);
  return {std::max(0.0, (-beta - root) / k), (-beta + root) / k};
}

double closest_in(const Interval& i, double t) { return std::clamp(t, i.lo, i.hi); }

}  // namespace

AttitudeCommand SpeedGovernor::apply(const AttitudeCommand& cmd, const Vec3& v, double roll_now, double pitch_now,
                                     double yaw, double mass) const {
  if (!active()) return cmd;
  const double v2 = v.squaredNorm();
  if (!std::isfinite(v2) || !std::isfinite(roll_now) || !std::isfinite(pitch_now) || !(mass > 0.0)) return cmd;
  // Over the step, v_next = c + k T b with the thrust T along the (mean) thrust direction b.
  const Vec3 gz(0.0, 0.0, gravity);
  const Vec3 drag = -(drag_linear + drag_quadratic * std::sqrt(v2)) * v;  // still air
  const Vec3 c = v + dt * (drag / mass - gz);
  const double k = dt / mass;
  const double gamma = std::min(1.0, rate * dt);
  const double r2 = gamma * max_speed * max_speed + (1.0 - gamma) * v2;
  AttitudeCommand now;
  now.roll = roll_now;
  now.pitch = pitch_now;
  now.thrust = 1.0;
  const Vec3 b_now = thrust_vector(now, yaw);
  const Vec3 f_cmd = thrust_vector(cmd, yaw);
  const bool cmd_ok = (c + k * f_cmd).squaredNorm() <= r2;
  const bool now_ok = (c + k * cmd.thrust * b_now).squaredNorm() <= r2;
  if (cmd_ok && now_ok) return cmd;

  AttitudeCommand out = cmd;
  if (!cmd_ok) {
    // The commanded attitude, reached: the smallest change of the thrust vector that meets the
    // barrier is v_next projected onto the sphere of radius r.
    const Vec3 v_next = c + k * f_cmd;
    Vec3 f = (v_next * std::sqrt(r2 / v_next.squaredNorm()) - c) / k;
    // Back into the envelope: no pull downwards, the thrust within the airframe's keeping the
    // vertical part first, the thrust axis within max_tilt.
    f.z() = std::clamp(f.z(), 0.0, max_thrust);
    limit_horizontal(f, std::min(max_tilt, 1.5707963267948966 - 1e-9), max_thrust);
    out = attitude_for_thrust(f, yaw);
    out.yaw_rate = cmd.yaw_rate;
  }
  // The attitude loop lags and the thrust does not: at the start of the step the thrust acts
  // along the attitude the vehicle has now. Keep the thrust where it meets the barrier along both
  // (the directions in between lie close to their chord, inside the ball), or along the present
  // one alone when no thrust does both, or else at the thrust that keeps the speed lowest along
  // the present one (measured: this is what holds the bound under bang-bang commands; keeping
  // the command's thrust there lets them reach 2.19 m/s).
  const Interval along_now = thrusts_inside(c, k, b_now, r2);
  if (along_now.contains(out.thrust)) return out;
  const Vec3 b_out = out.thrust > 0.0 ? Vec3(thrust_vector(out, yaw) / out.thrust) : b_now;
  const Interval along_out = thrusts_inside(c, k, b_out, r2);
  const Interval both{std::max(along_now.lo, along_out.lo), std::min({along_now.hi, along_out.hi, max_thrust})};
  if (!both.empty()) out.thrust = closest_in(both, out.thrust);
  else if (!along_now.empty() && along_now.lo <= max_thrust)
    out.thrust = closest_in({along_now.lo, std::min(along_now.hi, max_thrust)}, out.thrust);
  else
    out.thrust = std::clamp(-c.dot(b_now) / k, 0.0, max_thrust);  // the slowest it can be along b_now
  return out;
}

}  // namespace skyforge::sim
