#include "skyforge/sim/rotor_model.h"

#include <algorithm>
#include <array>
#include <cmath>

namespace skyforge::sim {
namespace {

// The integrated state, 17 doubles: position (3), velocity (3), attitude quaternion stored
// (w, x, y, z) (4), body rates (3), rotor speeds (4).
constexpr int kPos = 0, kVel = 3, kQuat = 6, kRate = 10, kRotor = 13, kDim = 17;
using StateVec = std::array<double, kDim>;

// What the translational dynamics needs, as plain doubles (copied once per substep so nothing
// aliases the state being written and everything can stay in registers).
struct LinearParams {
  double inv_mass, gravity, drag_linear, drag_quadratic;
  double wind[3], force[3];

  LinearParams(const config::Airframe& a, const StepInputs& in, double g)
      : inv_mass(1.0 / in.mass),
        gravity(g),
        drag_linear(a.drag_linear()),
        drag_quadratic(a.drag_quadratic()),
        wind{in.wind.x(), in.wind.y(), in.wind.z()},
        force{in.external_force.x(), in.external_force.y(), in.external_force.z()} {}

  // World kinematic acceleration (the v_dot of the header):
  //   (R e_z thrust + drag(v - wind) + F_ext) / m - g e_z,
  // drag as drag_force() in vehicle.h. R e_z, the body z axis in the world, is the third column
  // of the rotation matrix of the unit quaternion q = (w, x, y, z).
  void accel(const double* q, double thrust, const double* v, double* a) const {
    const double bz[3] = {2.0 * (q[1] * q[3] + q[0] * q[2]), 2.0 * (q[2] * q[3] - q[0] * q[1]),
                          1.0 - 2.0 * (q[1] * q[1] + q[2] * q[2])};
    const double vr[3] = {v[0] - wind[0], v[1] - wind[1], v[2] - wind[2]};
    const double k =
        drag_linear + drag_quadratic * std::sqrt(vr[0] * vr[0] + vr[1] * vr[1] + vr[2] * vr[2]);
    for (int i = 0; i < 3; ++i) a[i] = (thrust * bz[i] - k * vr[i] + force[i]) * inv_mass;
    a[2] -= gravity;
  }
};

// The full right-hand side for one substep, constants copied into plain doubles.
struct Dynamics {
  LinearParams lin;
  double kf;
  double inv_tau_m;
  double d;      // rotor offset along body x and y, L / sqrt 2
  double yaw_k;  // rotor drag torque per newton of thrust, km / kf
  double ixx, iyy, izz, inv_ixx, inv_iyy, inv_izz;
  double com_x, com_y;  // centre of mass in body x, y, m
  double yaw_torque;    // N m about body z
  std::array<double, 4> w_cmd;  // rotor speed commands held over the substep

  void derivative(const StateVec& s, StateVec& ds) const {
    const double* q = &s[kQuat];
    const double p = s[kRate], qr = s[kRate + 1], r = s[kRate + 2];

    double f[4];
    for (int i = 0; i < 4; ++i) {
      const double w = s[kRotor + i];
      f[i] = kf * w * w;
      ds[kRotor + i] = (w_cmd[i] - w) * inv_tau_m;
    }
    // tau = sum_i r_i x (0, 0, f_i) + yaw drag, with r_i = (x_i, y_i, 0) of the quad-X layout
    // (0 (+d,-d) CCW, 1 (-d,+d) CCW, 2 (+d,+d) CW, 3 (-d,-d) CW): tau_x = sum y_i f_i,
    // tau_y = -sum x_i f_i, tau_z = km/kf (f_2 + f_3 - f_0 - f_1). Written as differences of
    // pair sums, so equal rotors give exactly zero torque whatever the compiler contracts
    // into FMAs (otherwise rounding residues of 1e-21 N m appear, e.g. in a level free fall).
    // A centre of mass at c = (com_x, com_y, 0) moves every lever arm by -c: the thrust adds
    // (-com_y T, com_x T) (zero, so no rounding residue, when c is).
    const double thrust = (f[0] + f[1]) + (f[2] + f[3]);
    const double tau_x = d * ((f[1] + f[2]) - (f[0] + f[3])) - com_y * thrust;
    const double tau_y = d * ((f[1] + f[3]) - (f[0] + f[2])) + com_x * thrust;
    const double tau_z = yaw_k * ((f[2] + f[3]) - (f[0] + f[1])) + yaw_torque;

    for (int i = 0; i < 3; ++i) ds[kPos + i] = s[kVel + i];
    lin.accel(q, thrust, &s[kVel], &ds[kVel]);

    // q_dot = 1/2 q (x) (0, omega)
    ds[kQuat] = 0.5 * (-q[1] * p - q[2] * qr - q[3] * r);
    ds[kQuat + 1] = 0.5 * (q[0] * p + q[2] * r - q[3] * qr);
    ds[kQuat + 2] = 0.5 * (q[0] * qr + q[3] * p - q[1] * r);
    ds[kQuat + 3] = 0.5 * (q[0] * r + q[1] * qr - q[2] * p);

    // omega_dot = I^-1 (tau - omega x I omega), I diagonal
    const double hx = ixx * p, hy = iyy * qr, hz = izz * r;
    ds[kRate] = inv_ixx * (tau_x - (qr * hz - r * hy));
    ds[kRate + 1] = inv_iyy * (tau_y - (r * hx - p * hz));
    ds[kRate + 2] = inv_izz * (tau_z - (p * hy - qr * hx));
  }
};

// out = a + c b, elementwise over the state.
inline void axpy(const StateVec& a, double c, const StateVec& b, StateVec& out) {
  for (int i = 0; i < kDim; ++i) out[i] = a[i] + c * b[i];
}

// Desaturation of the mixer's per-rotor thrusts when one leaves [f_min, f_max], priorities
// roll/pitch > collective > yaw (f_rp, f_yaw: the roll/pitch and yaw parts of each rotor's
// thrust). In the symmetric X layout the collective column of M^-1 is uniform (1/4), so a common
// offset on all rotors changes the collective only. 1) If the roll/pitch split alone needs more
// than the rotor range, scale it down (direction kept) and drop yaw. 2) Otherwise keep the
// largest yaw fraction s in [0, 1] whose split still fits. 3) Shift the common offset as close to
// collective / 4 as the range allows: below the command when a rotor hits full speed, above it
// when one hits the minimum (like PX4's airmode: attitude authority is kept at zero collective,
// at the price of some thrust).
std::array<double, 4> desaturate(std::array<double, 4> f_rp, const std::array<double, 4>& f_yaw, double collective,
                                 double f_min, double f_max) {
  const double range = f_max - f_min;
  auto spread = [](const std::array<double, 4>& a) {
    return *std::max_element(a.begin(), a.end()) - *std::min_element(a.begin(), a.end());
  };
  double yaw_scale = 1.0;
  const double rp_spread = spread(f_rp);
  if (rp_spread > range) {
    const double k = range / rp_spread;
    for (double& v : f_rp) v *= k;
    yaw_scale = 0.0;
  } else {
    // spread(f_rp + s f_yaw) <= range  <=>  for every pair with f_yaw[i] > f_yaw[j]:
    // s <= (range - (f_rp[i] - f_rp[j])) / (f_yaw[i] - f_yaw[j]).
    for (int i = 0; i < 4; ++i) {
      for (int j = 0; j < 4; ++j) {
        const double dy = f_yaw[i] - f_yaw[j];
        if (dy > 0.0) yaw_scale = std::min(yaw_scale, (range - (f_rp[i] - f_rp[j])) / dy);
      }
    }
    yaw_scale = std::max(yaw_scale, 0.0);
  }
  std::array<double, 4> diff{};
  for (int i = 0; i < 4; ++i) diff[i] = f_rp[i] + yaw_scale * f_yaw[i];
  const double lo = f_min - *std::min_element(diff.begin(), diff.end());
  const double hi = f_max - *std::max_element(diff.begin(), diff.end());
  const double offset = std::clamp(0.25 * collective, lo, std::max(lo, hi));
  std::array<double, 4> f{};
  for (int i = 0; i < 4; ++i) f[i] = offset + diff[i];
  return f;
}

}  // namespace

RotorModel::RotorModel(const config::Sim& cfg)
    : airframe_(cfg.airframe()),
      dt_(cfg.dt()),
      substeps_(static_cast<int>(cfg.substeps())),
      gravity_(cfg.gravity()),
      kf_(cfg.airframe().rotor().thrust_coeff()),
      km_(cfg.airframe().rotor().torque_coeff()),
      tau_m_(cfg.airframe().rotor().motor_time_constant()),
      w_min_(cfg.airframe().rotor().omega_min()),
      w_max_(cfg.airframe().rotor().omega_max()) {
  const config::RotorModel& r = airframe_.rotor();
  inertia_ = Vec3(r.ixx(), r.iyy(), r.izz());
  max_thrust_ = 4.0 * kf_ * w_max_ * w_max_;

  // PX4 quad-X: 0 front-right CCW, 1 back-left CCW, 2 front-left CW, 3 back-right CW.
  const double d = r.arm_length() / std::sqrt(2.0);
  rotor_x_ = {d, -d, d, -d};
  rotor_y_ = {-d, d, d, -d};
  // A CCW rotor (spinning about +z) drags the body about -z, a CW one about +z.
  yaw_sign_ = {-1.0, -1.0, 1.0, 1.0};

  // [T; tau_x; tau_y; tau_z] = M f, f_i = kf w_i^2. In the symmetric X layout the rows of M are
  // mutually orthogonal, so M^-1 = M^T diag(1 / |row_k|^2): exact (the collective column is
  // exactly 1/4, so a pure collective command gives bit-identical rotors), no matrix inversion.
  Eigen::Matrix4d alloc;
  for (int i = 0; i < 4; ++i) {
    alloc(0, i) = 1.0;
    alloc(1, i) = rotor_y_[i];
    alloc(2, i) = -rotor_x_[i];
    alloc(3, i) = yaw_sign_[i] * km_ / kf_;
  }
  alloc_inv_ = alloc.transpose() * alloc.rowwise().squaredNorm().cwiseInverse().asDiagonal();
}

void RotorModel::reset(const Vec3& position, double yaw, double mass, VehicleState& s) const {
  s = VehicleState{};
  s.position = position;
  s.attitude = quat_from_euler(0.0, 0.0, yaw);
  s.euler = Vec3(0.0, 0.0, yaw);
  const double w_hover = std::clamp(std::sqrt(mass * gravity_ / (4.0 * kf_)), w_min_, w_max_);
  const double pwm = (w_hover - w_min_) / (w_max_ - w_min_);
  s.motor_omega.fill(w_hover);
  s.motor_pwm.fill(pwm);
  s.thrust = std::clamp(mass * gravity_, 4.0 * kf_ * w_min_ * w_min_, max_thrust_);
}

Vec3 RotorModel::rate_setpoint(const AttitudeCommand& cmd, const Quat& q, double attitude_p) const {
  const config::RotorModel& g = airframe_.rotor();
  Quat qd = quat_from_euler(cmd.roll, cmd.pitch, cmd.yaw);
  // Tilt first: the shortest rotation (in the world) taking the body z axis onto the desired
  // one, applied to the present attitude, gives the attitude with the desired tilt and about the
  // present yaw; the yaw still to go is then scaled by yaw_weight. (A tilt of nearly 180 degrees
  // has no shortest rotation: the full desired attitude is used.)
  const Vec3 e_z = q * Vec3::UnitZ(), e_z_d = qd * Vec3::UnitZ();
  Quat qd_red = Quat::FromTwoVectors(e_z, e_z_d);
  if (std::abs(qd_red.x()) > 1.0 - 1e-5 || std::abs(qd_red.y()) > 1.0 - 1e-5) {
    qd_red = qd;
  } else {
    qd_red = qd_red * q;
  }
  Quat q_mix = qd_red.conjugate() * qd;
  if (q_mix.w() < 0.0) q_mix.coeffs() = -q_mix.coeffs();
  const double yw = g.yaw_weight();
  const double mw = std::clamp(q_mix.w(), -1.0, 1.0), mz = std::clamp(q_mix.z(), -1.0, 1.0);
  qd = qd_red * Quat(std::cos(yw * std::acos(mw)), 0.0, 0.0, std::sin(yw * std::asin(mz)));
  Quat qe = q.conjugate() * qd;
  if (qe.w() < 0.0) qe.coeffs() = -qe.coeffs();  // the shorter way round
  const Vec3 e = 2.0 * qe.vec();
  const double yaw_gain = yw > 1e-4 ? g.yaw_p() / yw : 0.0;
  const double rp = g.max_rate_rp(), ry = g.max_rate_yaw();
  return {std::clamp(attitude_p * e.x(), -rp, rp), std::clamp(attitude_p * e.y(), -rp, rp),
          std::clamp(yaw_gain * e.z(), -ry, ry)};
}

std::array<double, 4> RotorModel::control(const AttitudeCommand& cmd, double attitude_p, double h,
                                          VehicleState& s) const {
  const config::RotorModel& g = airframe_.rotor();
  const Vec3& omega = s.rates;
  const Vec3 e = rate_setpoint(cmd, s.attitude, attitude_p) - omega;

  // Rate PID: the integral's contribution bounded per axis, the derivative on the measured rates
  // (as PX4's, so a setpoint step gives no derivative kick).
  const double lim = g.rate_i_limit();
  s.rate_integral = (s.rate_integral + g.rate_ki() * h * e).cwiseMax(-lim).cwiseMin(lim);
  const Vec3 omega_dot = (omega - s.rate_prev) / h;
  s.rate_prev = omega;
  const Vec3 alpha = g.rate_kp() * e + s.rate_integral - g.rate_kd() * omega_dot;
  const Vec3 tau = inertia_.cwiseProduct(alpha);
  const double collective = std::clamp(cmd.thrust, 0.0, max_thrust_);

  // Per-rotor thrusts split into collective, roll/pitch and yaw parts.
  const double f_min = kf_ * w_min_ * w_min_, f_max = kf_ * w_max_ * w_max_;
  std::array<double, 4> f_rp{}, f_yaw{}, f{};
  bool saturated = false;
  for (int i = 0; i < 4; ++i) {
    f_rp[i] = alloc_inv_(i, 1) * tau.x() + alloc_inv_(i, 2) * tau.y();
    f_yaw[i] = alloc_inv_(i, 3) * tau.z();
    f[i] = alloc_inv_(i, 0) * collective + f_rp[i] + f_yaw[i];
    saturated = saturated || f[i] < f_min || f[i] > f_max;
  }

  // A rotor outside its range: give up yaw, then collective, to keep the roll/pitch torque.
  if (saturated) f = desaturate(f_rp, f_yaw, collective, f_min, f_max);

  std::array<double, 4> pwm{};
  for (int i = 0; i < 4; ++i) {
    // A rotor at either end of its range reads exactly 0 or 1 (no sqrt round trip).
    if (f[i] >= f_max) {
      pwm[i] = 1.0;
    } else if (f[i] <= f_min) {
      pwm[i] = 0.0;
    } else {
      pwm[i] = std::clamp((std::sqrt(f[i] / kf_) - w_min_) / (w_max_ - w_min_), 0.0, 1.0);
    }
  }
  return pwm;
}

void RotorModel::substep(const std::array<double, 4>& pwm, const StepInputs& in, const Vec3& inertia, double h,
                         VehicleState& s) const {
  const PlantInstance nominal;
  const PlantInstance& pl = in.plant ? *in.plant : nominal;
  const double kf = kf_ * pl.thrust_scale, km = km_ * pl.torque_scale;
  const double tau_m = pl.motor_time_constant > 0.0 ? pl.motor_time_constant : tau_m_;
  const Dynamics dyn{LinearParams(airframe_, in, gravity_),
                     kf,
                     1.0 / tau_m,
                     rotor_x_[2],  // front-left rotor: (+d, +d)
                     km / kf,
                     inertia.x(),
                     inertia.y(),
                     inertia.z(),
                     1.0 / inertia.x(),
                     1.0 / inertia.y(),
                     1.0 / inertia.z(),
                     pl.com_x,
                     pl.com_y,
                     pl.yaw_torque,
                     {w_min_ + pwm[0] * (w_max_ - w_min_), w_min_ + pwm[1] * (w_max_ - w_min_),
                      w_min_ + pwm[2] * (w_max_ - w_min_), w_min_ + pwm[3] * (w_max_ - w_min_)}};

  StateVec x0;
  for (int i = 0; i < 3; ++i) {
    x0[kPos + i] = s.position[i];
    x0[kVel + i] = s.velocity[i];
    x0[kRate + i] = s.rates[i];
  }
  x0[kQuat] = s.attitude.w();
  x0[kQuat + 1] = s.attitude.x();
  x0[kQuat + 2] = s.attitude.y();
  x0[kQuat + 3] = s.attitude.z();
  for (int i = 0; i < 4; ++i) x0[kRotor + i] = s.motor_omega[i];

  // Classic RK4 with the rotor commands held (zero-order hold) over the substep.
  StateVec k1, k2, k3, k4, xs;
  dyn.derivative(x0, k1);
  axpy(x0, 0.5 * h, k1, xs);
  dyn.derivative(xs, k2);
  axpy(x0, 0.5 * h, k2, xs);
  dyn.derivative(xs, k3);
  axpy(x0, h, k3, xs);
  dyn.derivative(xs, k4);
  const double h6 = h / 6.0;
  StateVec x1;
  for (int i = 0; i < kDim; ++i) x1[i] = x0[i] + h6 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);

  for (int i = 0; i < 3; ++i) {
    s.position[i] = x1[kPos + i];
    s.velocity[i] = x1[kVel + i];
    s.rates[i] = x1[kRate + i];
  }
  // Renormalise. RK4 keeps |q|^2 = 1 + e with tiny e (~1e-15) for sane substeps; there one
  // Newton step for 1/sqrt(|q|^2), 1.5 - 0.5 |q|^2, is exact to rounding (error 3/8 e^2) and
  // saves a square root and a division on the critical path. Otherwise: exact division.
  const double n2 = x1[kQuat] * x1[kQuat] + x1[kQuat + 1] * x1[kQuat + 1] +
                    x1[kQuat + 2] * x1[kQuat + 2] + x1[kQuat + 3] * x1[kQuat + 3];
  const double inv_norm = std::abs(n2 - 1.0) < 1e-8 ? 1.5 - 0.5 * n2 : 1.0 / std::sqrt(n2);
  s.attitude = Quat(x1[kQuat] * inv_norm, x1[kQuat + 1] * inv_norm, x1[kQuat + 2] * inv_norm,
                    x1[kQuat + 3] * inv_norm);
  for (int i = 0; i < 4; ++i) s.motor_omega[i] = x1[kRotor + i];
}

namespace {

// Collective thrust, Euler angles and the kinematic acceleration of a state just integrated.
void finish_state(const config::Airframe& a, const StepInputs& in, double g, double kf, VehicleState& s) {
  double thrust = 0.0;
  for (const double w : s.motor_omega) thrust += kf * w * w;
  s.euler = euler_from_quat(s.attitude);
  s.thrust = thrust;
  const double q[4] = {s.attitude.w(), s.attitude.x(), s.attitude.y(), s.attitude.z()};
  LinearParams(a, in, g).accel(q, thrust, s.velocity.data(), s.acceleration.data());
}

}  // namespace

void RotorModel::step(const AttitudeCommand& cmd, const StepInputs& in, VehicleState& s,
                      const StepProbe& probe) const {
  const double h = dt_ / substeps_;
  const PlantInstance nominal;
  const PlantInstance& pl = in.plant ? *in.plant : nominal;
  const double attitude_p = pl.attitude_p > 0.0 ? pl.attitude_p : airframe_.rotor().att_p();
  // The body carries the payload: its inertia adds to the airframe's (the flight stack does not
  // know it and keeps shaping torques for the modelled airframe).
  const Vec3 inertia = inertia_ * pl.inertia_scale + payload_inertia(airframe_, in.payload);
  const double kf = kf_ * pl.thrust_scale;
  if (probe.out && probe.substeps_before_end >= substeps_) *probe.out = s;  // a whole period old
  std::array<double, 4> pwm = s.motor_pwm;
  for (int k = 0; k < substeps_; ++k) {
    pwm = control(cmd, attitude_p, h, s);
    substep(pwm, in, inertia, h, s);
    if (probe.out && probe.substeps_before_end > 0 && k + 1 == substeps_ - probe.substeps_before_end) {
      *probe.out = s;
      probe.out->motor_pwm = pwm;
      finish_state(airframe_, in, gravity_, kf, *probe.out);
    }
  }
  s.motor_pwm = pwm;
  finish_state(airframe_, in, gravity_, kf, s);
}

}  // namespace skyforge::sim
