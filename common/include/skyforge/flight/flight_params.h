// The flight command's constants (flight_command.h) for an experiment: what the simulator flies
// with and what skyforge_export writes into a header, from the one resolved config.
#pragma once

#include <span>
#include <string>

#include "skyforge/config/config.pb.h"
#include "skyforge/config/policy.pb.h"
#include "skyforge/flight/flight_command.h"

namespace skyforge {

// Every field of skyforge_fc_params from the experiment (env, sim.dt, sim.gravity, the airframe).
skyforge_fc_params flight_params(const config::Experiment& e);

// The observation layout's part alone (frame, accelerations, history, fine error): enough for
// skyforge_fc_layout and skyforge_fc_obs_dim.
skyforge_fc_params layout_params(const config::Env& env);

// Flown commands observed: env.command_history, or 1 with env.observe_last_action.
int command_history(const config::Env& env);

// Every field of skyforge_fc_params in declaration order (an exported header initialises the
// struct positionally from this list), each an int or a double member, with its name (also the
// config::FlightCommand field's).
struct FlightField {
  const char* name;
  int skyforge_fc_params::*i;     // set for int fields
  double skyforge_fc_params::*d;  // set for double fields
  double get(const skyforge_fc_params& p) const { return i ? static_cast<double>(p.*i) : p.*d; }
};
std::span<const FlightField> flight_fields();

// skyforge_fc_params <-> config::FlightCommand (PolicySnapshot.flight).
config::FlightCommand to_proto(const skyforge_fc_params& p);
skyforge_fc_params from_proto(const config::FlightCommand& m);
// The first field where a and b differ ("" when none).
std::string first_difference(const skyforge_fc_params& a, const skyforge_fc_params& b);

}  // namespace skyforge
