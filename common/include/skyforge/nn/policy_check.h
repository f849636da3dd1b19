// The one policy validator, for a policy from a file (actor::policy_from_snapshot) or from the
// wire (dds::validate(PolicyWeights)): its layer sizes, parameters and input normaliser. Bounded
// so that corrupt or hostile input can neither make us allocate a network of its own choosing
// nor overflow a forward pass to inf/NaN: at least two layer sizes, each in [1, 65536]; the
// parameter count the architecture needs (checked before anything is built); parameters finite
// within 1e6; a normaliser of the input size with finite means within 1e6 and stds in
// [1e-6, 1e6]. The output activation is each format's own field and checked by its caller.
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <string>

namespace skyforge::nn {

struct PolicyShape {
  int inputs = -1, outputs = -1;  // what the caller needs; -1: any
};

// nullopt if valid, else why not.
std::optional<std::string> check_policy(std::span<const std::int32_t> layer_sizes, std::span<const float> params,
                                        std::span<const double> norm_mean, std::span<const double> norm_std,
                                        PolicyShape expected = {});

}  // namespace skyforge::nn
