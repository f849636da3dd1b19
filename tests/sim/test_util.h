// Shared helpers for the sim tests.
#pragma once

#include <string>
#include <vector>

#include "skyforge/common/config.h"
#include "skyforge/sim/vehicle.h"

namespace skyforge::sim::testing {

// Resolved config with the given overlay snippets.
inline config::Experiment experiment(std::vector<std::string> sets = {}) { return resolve_experiment("", "test", sets); }

// Snippet that turns aerodynamic drag off (the preset's values are overridden).
inline const char* kNoDrag = "sim { airframe { drag_linear: 0 drag_quadratic: 0 } }";

inline std::string model_snippet(const std::string& model) {
  return std::string("sim { model: ") + (model == "rotor" ? "ROTOR" : "GUIDANCE") + " }";
}

}  // namespace skyforge::sim::testing
