#include "skyforge/actor/policy.h"

#include "skyforge/common/checkpoint.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace skyforge::actor {

Policy::Policy(nn::Mlp actor, std::vector<double> mean, std::vector<double> std)
    : actor_(std::move(actor)), mean_(std::move(mean)), std_(std::move(std)) {
  if (mean_.size() != static_cast<std::size_t>(actor_.inputs()) || std_.size() != mean_.size())
    throw std::invalid_argument("Policy: normaliser size does not match the actor's inputs");
}

void Policy::set(std::span<const float> params, std::span<const double> mean, std::span<const double> std) {
  if (params.size() != actor_.num_params() || mean.size() != mean_.size() || std.size() != std_.size())
    throw std::invalid_argument("Policy::set: size mismatch");
  std::copy(params.begin(), params.end(), actor_.params().begin());
  std::copy(mean.begin(), mean.end(), mean_.begin());
  std::copy(std.begin(), std.end(), std_.begin());
}

void Policy::act(std::span<const float> raw_obs, std::size_t n, std::span<float> actions) {
  const int d = obs_dim();
  if (raw_obs.size() != n * static_cast<std::size_t>(d) || actions.size() != n * static_cast<std::size_t>(action_dim()))
    throw std::invalid_argument("Policy::act: size mismatch");
  input_.resize(d, static_cast<Eigen::Index>(n));
  for (std::size_t j = 0; j < n; ++j)
    for (int i = 0; i < d; ++i)
      input_(i, static_cast<Eigen::Index>(j)) =
          static_cast<float>((raw_obs[j * static_cast<std::size_t>(d) + static_cast<std::size_t>(i)] - mean_[static_cast<std::size_t>(i)]) /
                             std_[static_cast<std::size_t>(i)]);
  actor_.forward(input_, ws_);
  const nn::Matrix& y = ws_.output();
  std::copy(y.data(), y.data() + y.size(), actions.begin());
}

ExplorationNoise::ExplorationNoise(const config::Exploration& cfg, std::size_t n, int action_dim, double dt)
    : cfg_(cfg), action_dim_(action_dim), dt_(dt), std_(cfg.std()), x_(n * static_cast<std::size_t>(action_dim), 0.0) {
  if (cfg.kind() == config::Exploration::AGENT_DEFAULT)
    throw std::invalid_argument("ExplorationNoise: resolve the AGENT_DEFAULT kind first");
}

void ExplorationNoise::reset(std::size_t env) {
  const auto a = static_cast<std::size_t>(action_dim_);
  std::fill(x_.begin() + static_cast<std::ptrdiff_t>(env * a), x_.begin() + static_cast<std::ptrdiff_t>((env + 1) * a), 0.0);
}

config::NoiseState ExplorationNoise::save_state() const {
  config::NoiseState s;
  s.set_std(std_);
  s.mutable_x()->Add(x_.begin(), x_.end());
  return s;
}

void ExplorationNoise::restore_state(const config::NoiseState& s) {
  if (static_cast<std::size_t>(s.x_size()) != x_.size())
    throw CheckpointError("exploration noise state for " + std::to_string(s.x_size()) + " action values, expected " +
                          std::to_string(x_.size()));
  if (!std::isfinite(s.std()) || s.std() < 0) throw CheckpointError("exploration noise std is invalid");
  for (double v : s.x())
    if (!std::isfinite(v)) throw CheckpointError("exploration noise state is not finite");
  std_ = s.std();
  x_.assign(s.x().begin(), s.x().end());
}

void ExplorationNoise::apply(std::span<float> actions, Rng& rng) {
  if (actions.size() != x_.size()) throw std::invalid_argument("ExplorationNoise::apply: size mismatch");
  const bool ou = cfg_.kind() == config::Exploration::ORNSTEIN_UHLENBECK;
  const double sqrt_dt = std::sqrt(dt_);
  for (std::size_t i = 0; i < actions.size(); ++i) {
    double noise;
    if (ou) {
      x_[i] += cfg_.mean_attraction() * (0.0 - x_[i]) * dt_ + std_ * sqrt_dt * rng.normal();
      noise = x_[i];
    } else {
      noise = std_ * rng.normal();
    }
    actions[i] = static_cast<float>(std::clamp(static_cast<double>(actions[i]) + noise, -1.0, 1.0));
  }
  if (cfg_.std_decay() > 0) std_ = std::max(cfg_.std_min(), std_ * (1.0 - cfg_.std_decay()));
}

config::Exploration resolve_exploration(const config::Agent& agent) {
  config::Exploration e = agent.exploration();
  if (e.kind() == config::Exploration::AGENT_DEFAULT)
    e.set_kind(agent.algorithm() == config::Agent::DDPG ? config::Exploration::GAUSSIAN
                                                        : config::Exploration::ORNSTEIN_UHLENBECK);
  return e;
}

}  // namespace skyforge::actor
