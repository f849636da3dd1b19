#include "skyforge/nn/policy_check.h"

#include <cmath>

namespace skyforge::nn {

std::optional<std::string> check_policy(std::span<const std::int32_t> layer_sizes, std::span<const float> params,
                                        std::span<const double> norm_mean, std::span<const double> norm_std,
                                        PolicyShape expected) {
  if (layer_sizes.size() < 2) return std::string("needs at least input and output sizes");
  std::uint64_t needed = 0;
  for (std::size_t i = 0; i < layer_sizes.size(); ++i) {
    const std::int32_t v = layer_sizes[i];
    if (v <= 0 || v > 65536) return "layer size " + std::to_string(v) + " out of range";
    if (i > 0) needed += static_cast<std::uint64_t>(v) * (static_cast<std::uint64_t>(layer_sizes[i - 1]) + 1);
  }
  const int in = layer_sizes.front(), out = layer_sizes.back();
  if ((expected.inputs >= 0 && in != expected.inputs) || (expected.outputs >= 0 && out != expected.outputs))
    return "architecture " + std::to_string(in) + " -> " + std::to_string(out) + ", expected " +
           std::to_string(expected.inputs) + " -> " + std::to_string(expected.outputs);
  if (needed != params.size())
    return std::to_string(params.size()) + " parameters, the architecture needs " + std::to_string(needed);
  for (std::size_t i = 0; i < params.size(); ++i)
    if (!std::isfinite(params[i]) || std::abs(params[i]) > 1e6f)
      return "parameter not finite or beyond 1e6 in magnitude (index " + std::to_string(i) + ")";
  if (norm_mean.size() != static_cast<std::size_t>(in) || norm_std.size() != static_cast<std::size_t>(in))
    return std::string("normaliser size does not match the inputs");
  for (std::size_t i = 0; i < norm_mean.size(); ++i)
    if (!std::isfinite(norm_mean[i]) || std::abs(norm_mean[i]) > 1e6 || !(norm_std[i] >= 1e-6) || !(norm_std[i] <= 1e6))
      return "normaliser entry " + std::to_string(i) + " invalid (mean beyond 1e6, or std outside [1e-6, 1e6])";
  return std::nullopt;
}

}  // namespace skyforge::nn
