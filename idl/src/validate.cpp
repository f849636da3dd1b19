#include "skyforge/dds/validate.h"

#include <cmath>

namespace skyforge::dds {
namespace {

std::string str(std::uint64_t v) { return std::to_string(v); }

template <class V>
std::optional<std::string> check_values(const V& v, float max_abs, const char* what) {
  for (std::size_t i = 0; i < v.size(); ++i) {
    const auto x = v[i];
    if (!std::isfinite(x)) return std::string(what) + "[" + str(i) + "] is not finite";
    if (std::abs(x) > max_abs) return std::string(what) + "[" + str(i) + "] magnitude " + std::to_string(x) + " is absurd";
  }
  return std::nullopt;
}

}  // namespace

std::optional<std::string> validate(const msg::TransitionBatch& b, const TransitionLimits& lim) {
  if (b.schema_version() != msg::TYPES_VERSION)
    return "schema_version " + str(b.schema_version()) + ", expected " + str(msg::TYPES_VERSION);
  if (b.count() == 0) return std::string("empty batch");
  if (b.count() > lim.max_count) return "count " + str(b.count()) + " exceeds " + str(lim.max_count);
  if (b.obs_dim() != lim.obs_dim || b.action_dim() != lim.action_dim)
    return "dimensions obs " + str(b.obs_dim()) + " action " + str(b.action_dim()) + ", expected " + str(lim.obs_dim) +
           " and " + str(lim.action_dim);
  const std::uint64_t n = b.count();
  if (b.obs().size() != n * lim.obs_dim || b.next_obs().size() != n * lim.obs_dim ||
      b.action().size() != n * lim.action_dim || b.reward().size() != n || b.done().size() != n)
    return std::string("array sizes do not match count and dimensions");
  if (auto e = check_values(b.obs(), lim.max_abs_obs, "obs")) return e;
  if (auto e = check_values(b.next_obs(), lim.max_abs_obs, "next_obs")) return e;
  if (auto e = check_values(b.action(), 1.0f, "action")) return e;
  if (auto e = check_values(b.reward(), lim.max_abs_reward, "reward")) return e;
  for (std::size_t i = 0; i < b.done().size(); ++i)
    if (b.done()[i] > 1) return "done[" + str(i) + "] is not 0 or 1";
  return std::nullopt;
}

std::optional<std::string> validate(const msg::PolicyWeights& w, std::uint32_t expected_inputs,
                                    std::uint32_t expected_outputs) {
  if (w.schema_version() != msg::TYPES_VERSION)
    return "schema_version " + str(w.schema_version()) + ", expected " + str(msg::TYPES_VERSION);
  const auto& ls = w.layer_sizes();
  if (ls.size() < 2) return std::string("fewer than two layer sizes");
  std::uint64_t params = 0;
  for (std::size_t i = 0; i < ls.size(); ++i) {
    if (ls[i] <= 0 || ls[i] > 65536) return "layer size " + std::to_string(ls[i]) + " out of range";
    if (i > 0) params += static_cast<std::uint64_t>(ls[i]) * (static_cast<std::uint64_t>(ls[i - 1]) + 1);
  }
  if (static_cast<std::uint32_t>(ls.front()) != expected_inputs || static_cast<std::uint32_t>(ls.back()) != expected_outputs)
    return "architecture " + std::to_string(ls.front()) + " -> " + std::to_string(ls.back()) + ", expected " +
           str(expected_inputs) + " -> " + str(expected_outputs);
  if (w.params().size() != params) return "params size " + str(w.params().size()) + ", architecture needs " + str(params);
  if (w.output_activation() > 1) return std::string("unknown output activation");
  if (auto e = check_values(w.params(), 1e6f, "params")) return e;
  if (w.norm_mean().size() != expected_inputs || w.norm_std().size() != expected_inputs)
    return std::string("normaliser size does not match the inputs");
  for (std::size_t i = 0; i < w.norm_std().size(); ++i)
    if (!std::isfinite(w.norm_mean()[i]) || !(w.norm_std()[i] > 0) || !std::isfinite(w.norm_std()[i]))
      return "normaliser entry " + str(i) + " invalid";
  return std::nullopt;
}

}  // namespace skyforge::dds
