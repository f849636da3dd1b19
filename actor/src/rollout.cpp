#include "skyforge/actor/rollout.h"

namespace skyforge::actor {

void RecentEpisodes::add(const sim::EpisodeSummary& e) {
  window_.push_back(e);
  if (window_.size() > capacity_) window_.pop_front();
}

double RecentEpisodes::mean_return() const {
  double s = 0;
  for (const auto& e : window_) s += e.episode_return;
  return window_.empty() ? 0.0 : s / static_cast<double>(window_.size());
}

double RecentEpisodes::success_rate() const {
  double s = 0;
  for (const auto& e : window_) s += e.end == sim::EpisodeEnd::kSuccess;
  return window_.empty() ? 0.0 : s / static_cast<double>(window_.size());
}

double RecentEpisodes::mean_error() const {
  double s = 0;
  for (const auto& e : window_) s += e.settled_error;
  return window_.empty() ? 0.0 : s / static_cast<double>(window_.size());
}

Rollout::Rollout(const config::Experiment& cfg, std::size_t num_envs, std::uint64_t env_seed)
    : n_(num_envs),
      env_(cfg, num_envs, env_seed),
      noise_(resolve_exploration(cfg.agent()), num_envs, sim::kActionDim, env_.model().dt()),
      nstep_(num_envs, env_.obs_dim(), sim::kActionDim, static_cast<int>(cfg.agent().n_step()), cfg.agent().gamma()),
      ended_(num_envs),
      actions_(num_envs * sim::kActionDim) {
  env_.set_stage(static_cast<int>(cfg.curriculum().start_stage()));
  env_.reset_all();
}

void Rollout::step(Policy* policy, Rng& rng) {
  obs_.assign(env_.observations().begin(), env_.observations().end());
  if (!policy) {
    for (float& a : actions_) a = static_cast<float>(rng.uniform(-1.0, 1.0));
  } else {
    policy->act(obs_, n_, actions_);
    noise_.apply(actions_, rng);
  }
  env_.step(actions_, step_);
  for (std::size_t i = 0; i < n_; ++i) ended_[i] = step_.terminated[i] || step_.truncated[i];
  nstep_.add(obs_, actions_, step_.reward, step_.next_obs, step_.terminated, ended_, rows_);
  for (const sim::EpisodeSummary& e : step_.finished) {
    noise_.reset(e.env);
    recent_.add(e);
    finished_.push_back(e);
  }
}

}  // namespace skyforge::actor
