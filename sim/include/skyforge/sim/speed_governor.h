// Speed governor: a safety filter between a controller's attitude command and the vehicle that
// bounds the speed (env.cruise_speed) whatever the controller commands, as a flight stack's
// velocity limit bounds an operator's stick. The Skyforge arm runs every command through it (the
// learned policy's and the PIDs'); skyforge_export writes the same filter into the C header.
//
// It works on the acceleration the command asks for in still air, a = (T / m) R(roll, pitch,
// yaw) e_z - g e_z + D(v) / m with the airframe's drag D (vehicle.h), with a control-barrier
// condition on h = v_max^2 - |v|^2 (dh/dt = -2 v.a >= -rate h):
//
//   v . a <= rate / 2 (v_max^2 - |v|^2)
//
// A command that meets it passes unchanged (bit for bit). One that does not loses the excess of
// its component along v, the smallest change of a that meets it, and is then brought back into
// the envelope as the PID baselines do: the thrust axis within max_tilt (the horizontal part is
// shrunk), the thrust within [0, max_thrust] (horizontal part first). Above v_max the bound is
// negative and the filter brakes. Near v_max the speed approaches the bound like a first-order
// lag of time constant 1 / rate; with the attitude loop's lag tau the approach stays free of
// overshoot while rate * tau < 1/4 (the guidance model's tau is about 0.02 s).
//
// What it does not see: the wind (a tailwind's drag pushes past the bound by what it adds along
// v until the filter brakes it out, a headwind holds the drone below it) and the deposition force. The mass is the vehicle's current one, which a printing drone knows from
// its loaded and extruded material; the velocity is the state estimate (the simulator passes
// the true one). Measured overshoot: tests/sim/speed_governor_test.cpp, docs/SIMULATOR.md.
#pragma once

#include "skyforge/sim/vehicle.h"

namespace skyforge::sim {

struct SpeedGovernor {
  double max_speed = 0.0;   // m/s; <= 0: off (apply returns the command unchanged)
  double rate = 0.0;        // 1/s, the barrier's rate (> 0 when max_speed > 0)
  double dt = 0.01;         // s, how long the command is held (the control period)
  double gravity = 9.81;    // m/s^2
  double max_tilt = 1.5707963267948966;  // rad, of the thrust axis from vertical
  double max_thrust = 10.0;              // N
  double drag_linear = 0.0;              // N s/m, as config::Airframe
  double drag_quadratic = 0.0;           // N s^2/m^2

  bool active() const { return max_speed > 0.0 && rate > 0.0; }
  // The command to fly at velocity `v` (world, m/s), heading `yaw` (rad), mass `mass` (kg).
  // roll_now, pitch_now: the attitude the vehicle has now (the loop below is still turning to
  // the last command).
  AttitudeCommand apply(const AttitudeCommand& cmd, const Vec3& v, double roll_now, double pitch_now, double yaw,
                        double mass) const;
};

// World-frame thrust vector of an attitude command at heading `yaw` (ZYX Euler: body z is
// Rz(yaw) (cos roll sin pitch, -sin roll, cos roll cos pitch)), and back. The inverse returns
// roll, pitch and thrust; yaw_rate is left at 0.
Vec3 thrust_vector(const AttitudeCommand& cmd, double yaw);
AttitudeCommand attitude_for_thrust(const Vec3& f, double yaw);

}  // namespace skyforge::sim
