// Vehicle models: the physics below the policy. Two models sit behind one interface:
//   guidance  the reduced-order closed-loop model the paper trained on (MATLAB UAV Toolbox
//             multirotor guidance model: PD roll/pitch, P thrust and yaw rate)
//   rotor     a 6-DOF rigid body with four rotors in X configuration, first-order motor lag,
//             an inner attitude controller and a mixer producing normalised motor commands.
// Frames: world ENU (z up), body FLU (x forward, y left, z up). Euler angles are ZYX
// (yaw psi, then pitch theta, then roll phi): R = Rz(psi) Ry(theta) Rx(phi), body -> world.
// Positive pitch tilts the thrust towards +x, positive roll towards -y.
//
// A model object is immutable (parameters only, safe to share across threads); all mutable
// data lives in VehicleState, so step() is a pure function of (model, state, inputs).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <memory>
#include <string_view>

#include "skyforge/config/config.pb.h"

namespace skyforge::sim {

using Vec3 = Eigen::Vector3d;
using Quat = Eigen::Quaterniond;

struct VehicleState {
  Vec3 position = Vec3::Zero();      // world, m
  Vec3 velocity = Vec3::Zero();      // world, m/s
  Vec3 acceleration = Vec3::Zero();  // world kinematic dv/dt at the end of the last step, m/s^2
  Quat attitude = Quat::Identity();  // body -> world
  Vec3 euler = Vec3::Zero();         // roll, pitch, yaw (ZYX), rad; consistent with attitude
  // guidance: Euler angle rates (roll_dot, pitch_dot, yaw_dot); rotor: body rates (p, q, r).
  Vec3 rates = Vec3::Zero();
  double thrust = 0.0;               // current collective thrust, N
  std::array<double, 4> motor_omega{};  // rotor model: rotor speeds, rad/s
  std::array<double, 4> motor_pwm{};    // rotor model: last normalised commands in [0, 1]
  // Rotor model's rate controller: the integral term (rad/s^2 per axis) and the body rates it
  // saw last (for its derivative term).
  Vec3 rate_integral = Vec3::Zero();
  Vec3 rate_prev = Vec3::Zero();
};

// What the vehicle's flight stack is commanded, in physical units (the environment turns the
// policy's [-1, 1] actions into it, skyforge/flight/flight_command.h).
struct AttitudeCommand {
  double roll = 0.0;      // rad (ZYX Euler angle at heading `yaw`)
  double pitch = 0.0;     // rad
  double yaw_rate = 0.0;  // rad/s: the guidance model's yaw input (the paper holds yaw: 0)
  double thrust = 0.0;    // collective, N
  double yaw = 0.0;       // rad: the rotor model's yaw setpoint (the heading it holds)
};

// How one flown vehicle differs from the airframe's model, drawn per episode from config::Plant
// (the defaults: no difference). The flight stack's controller keeps flying the model.
struct PlantInstance {
  double attitude_p = 0.0;           // 1/s, the attitude loop's gain (0: the airframe's att_p)
  double motor_time_constant = 0.0;  // s (0: the airframe's)
  int command_latency = 0;           // whole control periods
  int observation_latency = 0;       // integration substeps
  double thrust_scale = 1.0, torque_scale = 1.0, inertia_scale = 1.0, mass_scale = 1.0;
  double com_x = 0.0, com_y = 0.0;   // m, centre of mass in body x, y
  double yaw_torque = 0.0;           // N m about body z
  double initial_yaw = 0.0;          // rad
};

// Inputs held constant over one step.
struct StepInputs {
  double mass = 0.1;                 // current total mass, kg (dry mass + payload)
  double payload = 0.0;              // of which payload, kg (the rotor model adds its inertia)
  Vec3 wind = Vec3::Zero();          // air velocity in the world, m/s
  Vec3 external_force = Vec3::Zero();  // world force, N (e.g. the deposition reaction)
  const PlantInstance* plant = nullptr;  // null: the model itself
};

// A copy of the state taken `substeps_before_end` integration substeps before the end of a step
// (what a measurement of that age sees), when `out` is set and that is > 0.
struct StepProbe {
  int substeps_before_end = 0;
  VehicleState* out = nullptr;
};

class VehicleModel {
 public:
  virtual ~VehicleModel() = default;
  // Puts the vehicle at rest at `position` with yaw `yaw`, thrust (and rotor speeds) at hover
  // for `mass`, so that a hover command holds it still.
  virtual void reset(const Vec3& position, double yaw, double mass, VehicleState& s) const = 0;
  // Advances one sample time dt (the config's sim.dt) using sim.substeps integration substeps.
  virtual void step(const AttitudeCommand& cmd, const StepInputs& in, VehicleState& s,
                    const StepProbe& probe = {}) const = 0;
  virtual std::string_view name() const = 0;
  virtual double dt() const = 0;
  virtual int substeps() const = 0;
  // Largest collective thrust the airframe can produce, N.
  virtual double max_thrust() const = 0;
};

// Builds the model selected by cfg.model() with cfg.airframe()'s parameters. The airframe must
// already be resolved (preset applied), as load_experiment() does.
std::unique_ptr<VehicleModel> make_vehicle(const config::Sim& cfg);

// Aerodynamic drag on the air-relative velocity: -(linear * v_rel + quadratic * |v_rel| v_rel).
inline Vec3 drag_force(const config::Airframe& a, const Vec3& velocity, const Vec3& wind) {
  const Vec3 v_rel = velocity - wind;
  return -(a.drag_linear() + a.drag_quadratic() * v_rel.norm()) * v_rel;
}

// Inertia the payload adds about the centre of mass (diagonal, kg m^2): a uniform solid
// cylinder of airframe.payload_radius and payload_height on the body z axis.
inline Vec3 payload_inertia(const config::Airframe& a, double payload) {
  const double r2 = a.payload_radius() * a.payload_radius(), h2 = a.payload_height() * a.payload_height();
  return {payload * (3.0 * r2 + h2) / 12.0, payload * (3.0 * r2 + h2) / 12.0, payload * r2 / 2.0};
}

// ZYX Euler angles <-> rotation.
Quat quat_from_euler(double roll, double pitch, double yaw);
Vec3 euler_from_quat(const Quat& q);
// World direction of the body z axis for ZYX Euler angles (the thrust direction).
inline Vec3 body_z_from_euler(double roll, double pitch, double yaw) {
  const double cr = std::cos(roll), sr = std::sin(roll), cp = std::cos(pitch), sp = std::sin(pitch),
               cy = std::cos(yaw), sy = std::sin(yaw);
  return {cr * sp * cy + sr * sy, cr * sp * sy - sr * cy, cr * cp};
}

}  // namespace skyforge::sim
