// Speed governor: a safety filter between a controller's attitude command and the vehicle that
// bounds the speed (env.cruise_speed) whatever the controller commands, as a flight stack's
// velocity limit bounds an operator's stick. The Skyforge arm runs every command through it (the
// learned policy's and the PIDs'); skyforge_export writes the same filter into the C header.
//
// It is a discrete control-barrier filter on the velocity one control period (dt) ahead,
// predicted from the command's thrust vector, gravity and the airframe's drag in still air
// (vehicle.h): v_next = v + dt ((T / m) R(roll, pitch, yaw) e_z - g e_z + D(v) / m) must satisfy
//
//   |v_next|^2 <= gamma v_max^2 + (1 - gamma) |v|^2,   gamma = min(1, rate dt)
//
// so the speed approaches v_max geometrically from below and is pushed back under it from above.
// A command that meets it, along its own attitude and along the attitude the vehicle has now,
// passes unchanged (bit for bit). Otherwise:
//  1. where its own attitude fails, v_next is projected onto the allowed sphere (the smallest
//     change of the thrust vector), then brought back into the envelope as the PID baselines
//     do: no pull downwards, the thrust within max_thrust keeping the vertical part first, the
//     thrust axis within max_tilt;
//  2. the thrust acts at once while the attitude loop is still turning, so the thrust is then
//     kept where it meets the barrier along both the new and the present attitude, or along the
//     present one alone, or else set to the one that keeps the speed along the present attitude
//     lowest (possibly 0 for one step).
// Step 2 is what makes it a bound under bang-bang commands on the guidance model (1.999 m/s over
// 2,000 s of them; 2.81 m/s without it). The rotor model's motors lag the thrust, which the
// filter takes as immediate: there it only reduces the speed such commands reach.
//
// What it does not see: the wind (a tailwind's drag pushes past the bound by what it adds until
// the filter brakes it out: 2.29 m/s at most under bang-bang commands in C4's strongest wind) and
// the deposition force. The mass is the vehicle's current one, which a printing drone knows
// from its loaded and extruded material; the velocity and attitude are the state estimate (the
// simulator passes the true state, the exported header the observation). Measured:
// tests/sim/speed_governor_test.cpp, docs/SIMULATOR.md "Speed governor".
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

// Shrinks the horizontal part of the thrust vector f (its vertical part kept, already within
// [0, max_thrust]) so that it tilts at most max_tilt from vertical and |f| <= max_thrust: the
// envelope step the governor and the PID baselines share.
void limit_horizontal(Vec3& f, double max_tilt, double max_thrust);

}  // namespace skyforge::sim
