// Policy export for flight controllers: a trained PolicySnapshot as one dependency-free C header
// (C99 and C++, only <math.h>, no allocation) whose PREFIX_forward() computes what
// actor::Policy::act computes for one observation: the z-score normaliser in double, then the
// actor network in float (hidden ReLU, output tanh or linear).
#pragma once

#include <string>

#include "skyforge/config/policy.pb.h"

namespace skyforge::actor {

// True when `prefix` can prefix every name the header defines: a C identifier
// ([A-Za-z][A-Za-z0-9_]*), not reserved (no leading '_', no "__"), at most 48 characters.
bool is_valid_export_prefix(const std::string& prefix);

// The header text. Validates the snapshot with policy_from_snapshot (std::runtime_error) and
// the prefix (std::invalid_argument). Weights and biases are `static const float` printed with
// %.9g (they round-trip exactly); the normaliser mean/std are `static const double` printed
// with %.17g, because Policy::act normalises in double.
std::string export_c_header(const config::PolicySnapshot& s, const std::string& prefix);

// What the header's comment says about the observation (its layout under the snapshot's env
// flags) and the action (its meaning, and the clamping and scaling a caller applies), as plain
// text without the comment's " * " margins: for the documentation of the other export formats.
std::string describe_observation(const config::PolicySnapshot& s, int obs_dim);
std::string describe_action(const config::PolicySnapshot& s, int action_dim, bool tanh_out);

}  // namespace skyforge::actor
