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

// Snippet that turns aerodynamic drag off (the preset's values are overridden).
inline const char* kNoDrag = "sim { airframe { drag_linear: 0 drag_quadratic: 0 } }";

inline std::string model_snippet(const std::string& model) {
  return std::string("sim { model: ") + (model == "rotor" ? "ROTOR" : "GUIDANCE") + " }";
}

}  // namespace skyforge::sim::testing
