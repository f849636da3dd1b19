// Shared helpers for the sim tests.
#pragma once

#include <string>
#include <vector>

#include "skyforge/common/config.h"
#include "skyforge/sim/vehicle.h"

namespace skyforge::sim::testing {

// Resolved config of the paper arm (the formulation most sim tests check: the paper's bounds,
// rewards and arrival criterion) with the given overlay snippets. A snippet may still say
// `arm: SKYFORGE` (the last arm named wins); skyforge_experiment() is that.
inline config::Experiment experiment(std::vector<std::string> sets = {}) {
  std::vector<std::string> all{"arm: PAPER"};
  for (auto& s : sets) all.push_back(std::move(s));
  return resolve_experiment("", "test", all);
}

// Resolved config of the Skyforge arm (the built-in default) with the given overlay snippets.
inline config::Experiment skyforge_experiment(std::vector<std::string> sets = {}) {
  std::vector<std::string> all{"arm: SKYFORGE"};
  for (auto& s : sets) all.push_back(std::move(s));
  return resolve_experiment("", "test", all);
}

// Snippet that fixes the flown vehicle at the model (every sim.plant range a single nominal value).
#define SKYFORGE_TEST_NOMINAL_PLANT                                                                       \
  "plant { attitude_response { lo: 0.15384615384615385 hi: 0.15384615384615385 } "                        \
  "motor_time_constant { lo: 0.03 hi: 0.03 } command_latency { lo: 0 hi: 0 } observation_latency { lo: 0 hi: 0 } " \
  "thrust_coeff_scale { lo: 1 hi: 1 } torque_coeff_scale { lo: 1 hi: 1 } inertia_scale { lo: 1 hi: 1 } "      \
  "mass_scale { lo: 1 hi: 1 } com_offset { lo: 0 hi: 0 } yaw_torque { lo: 0 hi: 0 } initial_yaw { lo: 0 hi: 0 } }"
inline const char* kNominalPlant = "sim { " SKYFORGE_TEST_NOMINAL_PLANT " }";

// Snippet that keeps the Skyforge arm's task and envelope but flies it as the arm did before the
// realistic plant: the guidance model, the nominal plant, world-frame attitude actions, no rate
// limit, no disturbance estimate, a governor without lead, the settled error over the arrival's
// hold. The tests of those mechanisms (dwell, drag, gusts, extrusion, ...) pin it.
inline std::string legacy_mechanics() {
  return "sim { model: GUIDANCE " SKYFORGE_TEST_NOMINAL_PLANT
         " } env { frame: WORLD action: ATTITUDE max_tilt_rate: 0 max_thrust_rate: 0 "
         "observe_disturbance: false command_history: 0 observe_last_action: true speed_governor_lead: 0 "
         "speed_governor_lead_z: 0 task { settle_time: 0 } }";
}

// Snippet that turns aerodynamic drag off (the preset's values are overridden).
inline const char* kNoDrag = "sim { airframe { drag_linear: 0 drag_quadratic: 0 } }";

inline std::string model_snippet(const std::string& model) {
  return std::string("sim { model: ") + (model == "rotor" ? "ROTOR" : "GUIDANCE") + " }";
}

}  // namespace skyforge::sim::testing
