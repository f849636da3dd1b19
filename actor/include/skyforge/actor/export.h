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

}  // namespace skyforge::actor
