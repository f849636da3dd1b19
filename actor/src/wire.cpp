#include "skyforge/actor/wire.h"

#include "skyforge/common/process.h"

namespace skyforge::actor {

msg::PolicyWeights to_weights(const nn::Mlp& actor, std::span<const double> mean, std::span<const double> std,
                              std::uint64_t version, std::uint64_t env_steps) {
  msg::PolicyWeights w;
  w.schema_version(msg::TYPES_VERSION);
  w.version(version);
  w.env_steps(env_steps);
  const nn::MlpSpec& sp = actor.spec();
  w.layer_sizes().push_back(sp.inputs);
  for (int h : sp.hidden) w.layer_sizes().push_back(h);
  w.layer_sizes().push_back(sp.outputs);
  w.output_activation(sp.output == nn::Output::kTanh ? 1 : 0);
  w.params().assign(actor.params().begin(), actor.params().end());
  w.norm_mean().assign(mean.begin(), mean.end());
  w.norm_std().assign(std.begin(), std.end());
  w.publish_time_ns(steady_now_ns());
  return w;
}

void apply_weights(const msg::PolicyWeights& w, Policy& policy) {
  nn::MlpSpec spec;
  const auto& ls = w.layer_sizes();
  spec.inputs = ls.front();
  spec.hidden.assign(ls.begin() + 1, ls.end() - 1);
  spec.outputs = ls.back();
  spec.output = w.output_activation() == 1 ? nn::Output::kTanh : nn::Output::kLinear;
  if (policy.network().num_params() == 0 || !(policy.network().spec() == spec)) {
    policy = Policy(nn::Mlp(spec), std::vector<double>(w.norm_mean().begin(), w.norm_mean().end()),
                           std::vector<double>(w.norm_std().begin(), w.norm_std().end()));
  }
  policy.set(w.params(), w.norm_mean(), w.norm_std());
}

void fill_episodes(std::span<const sim::EpisodeSummary> episodes, msg::EpisodeBatch& out) {
  out.schema_version(msg::TYPES_VERSION);
  out.count(static_cast<std::uint32_t>(episodes.size()));
  out.stage().clear();
  out.end().clear();
  out.episode_return().clear();
  out.steps().clear();
  out.waypoints_reached().clear();
  out.final_distance().clear();
  for (const auto& e : episodes) {
    out.stage().push_back(static_cast<std::uint32_t>(e.stage));
    out.end().push_back(static_cast<std::uint8_t>(e.end));
    out.episode_return().push_back(static_cast<float>(e.episode_return));
    out.steps().push_back(static_cast<std::uint32_t>(e.steps));
    out.waypoints_reached().push_back(static_cast<std::uint32_t>(e.waypoints_reached));
    out.final_distance().push_back(static_cast<float>(e.final_distance));
  }
}

}  // namespace skyforge::actor
