#include "skyforge/dds/bridge.h"

#include <algorithm>
#include <chrono>
#include <cstring>

namespace skyforge::dds {

std::uint64_t steady_now_ns() {
  return static_cast<std::uint64_t>(
      std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch()).count());
}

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

void apply_weights(const msg::PolicyWeights& w, actor::Policy& policy) {
  nn::MlpSpec spec;
  const auto& ls = w.layer_sizes();
  spec.inputs = ls.front();
  spec.hidden.assign(ls.begin() + 1, ls.end() - 1);
  spec.outputs = ls.back();
  spec.output = w.output_activation() == 1 ? nn::Output::kTanh : nn::Output::kLinear;
  if (policy.network().num_params() == 0 || !(policy.network().spec() == spec)) {
    policy = actor::Policy(nn::Mlp(spec), std::vector<double>(w.norm_mean().begin(), w.norm_mean().end()),
                           std::vector<double>(w.norm_std().begin(), w.norm_std().end()));
  }
  policy.set(w.params(), w.norm_mean(), w.norm_std());
}

void extract_minibatch(const msg::SampleBatch& b, std::size_t k, replay::Batch& out) {
  const std::size_t n = b.batch_size();
  const int od = static_cast<int>(b.obs_dim()), ad = static_cast<int>(b.action_dim());
  out.resize(n, od, ad);
  const std::size_t o = k * n;
  auto copy = [](const auto& src, std::size_t first, std::size_t count, auto& dst) {
    std::copy_n(src.begin() + static_cast<std::ptrdiff_t>(first), count, dst.begin());
  };
  copy(b.obs(), o * od, n * od, out.obs);
  copy(b.next_obs(), o * od, n * od, out.next_obs);
  copy(b.action(), o * ad, n * ad, out.action);
  copy(b.reward(), o, n, out.reward);
  copy(b.done(), o, n, out.done);
  copy(b.weight(), o, n, out.weight);
  copy(b.index(), o, n, out.index);
  copy(b.generation(), o, n, out.generation);
}

void fill_sample_batch(const replay::Batch& in, std::uint32_t num_batches, std::uint32_t batch_size,
                       msg::SampleBatch& out) {
  out.schema_version(msg::TYPES_VERSION);
  out.num_batches(num_batches);
  out.batch_size(batch_size);
  out.obs_dim(static_cast<std::uint32_t>(in.obs_dim));
  out.action_dim(static_cast<std::uint32_t>(in.action_dim));
  const std::size_t n = static_cast<std::size_t>(num_batches) * batch_size;
  out.obs().assign(in.obs.begin(), in.obs.begin() + static_cast<std::ptrdiff_t>(n * in.obs_dim));
  out.next_obs().assign(in.next_obs.begin(), in.next_obs.begin() + static_cast<std::ptrdiff_t>(n * in.obs_dim));
  out.action().assign(in.action.begin(), in.action.begin() + static_cast<std::ptrdiff_t>(n * in.action_dim));
  out.reward().assign(in.reward.begin(), in.reward.begin() + static_cast<std::ptrdiff_t>(n));
  out.done().assign(in.done.begin(), in.done.begin() + static_cast<std::ptrdiff_t>(n));
  out.weight().assign(in.weight.begin(), in.weight.begin() + static_cast<std::ptrdiff_t>(n));
  out.index().assign(in.index.begin(), in.index.begin() + static_cast<std::ptrdiff_t>(n));
  out.generation().assign(in.generation.begin(), in.generation.begin() + static_cast<std::ptrdiff_t>(n));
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

}  // namespace skyforge::dds
