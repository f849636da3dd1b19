// The one rollout loop of both trainers (the single-process Trainer and the distributed
// ActorNode), as RLtools' off-policy runner serves every loop: act in every environment
// (uniform random actions in [-1, 1] without a policy, i.e. during the warm-up; else the policy
// plus exploration noise), step the batch, turn the step into n-step transitions (done =
// terminated only: a truncation still bootstraps), reset each ended episode's noise, and keep
// the finished episodes (since the caller last took them) and a window of the last 100 for the
// recent means. Pure: the random generator is the caller's, no clock.
#pragma once

#include <cstddef>
#include <cstdint>
#include <deque>
#include <span>
#include <vector>

#include "skyforge/actor/policy.h"
#include "skyforge/common/rng.h"
#include "skyforge/config/config.pb.h"
#include "skyforge/replay/nstep.h"
#include "skyforge/sim/batch_env.h"

namespace skyforge::actor {

// The last `capacity` finished episodes and their means (what "recent" means in every log and
// stats message).
class RecentEpisodes {
 public:
  explicit RecentEpisodes(std::size_t capacity = 100) : capacity_(capacity) {}
  void add(const sim::EpisodeSummary& e);
  void clear() { window_.clear(); }
  bool empty() const { return window_.empty(); }
  std::size_t size() const { return window_.size(); }
  const std::deque<sim::EpisodeSummary>& episodes() const { return window_; }
  // Means over the window (0 when empty): return, share of successes, settled error.
  double mean_return() const;
  double success_rate() const;
  double mean_error() const;

 private:
  std::size_t capacity_;
  std::deque<sim::EpisodeSummary> window_;
};

class Rollout {
 public:
  // num_envs environments of the experiment, seeded with env_seed, at the curriculum's start
  // stage and reset; exploration and n-step settings from cfg.agent().
  Rollout(const config::Experiment& cfg, std::size_t num_envs, std::uint64_t env_seed);

  // One step of every environment; `policy` null: uniform random actions. Draws from `rng`.
  // Appends the step's transitions to rows() and its finished episodes to finished().
  void step(Policy* policy, Rng& rng);

  // The observations the last step's actions were taken on (num_envs x obs_dim).
  std::span<const float> acted_on() const { return obs_; }
  const sim::BatchStep& last_step() const { return step_; }
  replay::TransitionRows& rows() { return rows_; }
  std::vector<sim::EpisodeSummary>& finished() { return finished_; }
  const RecentEpisodes& recent() const { return recent_; }
  RecentEpisodes& recent() { return recent_; }

  sim::BatchEnv& env() { return env_; }
  const sim::BatchEnv& env() const { return env_; }
  ExplorationNoise& noise() { return noise_; }
  const ExplorationNoise& noise() const { return noise_; }
  replay::NStep& nstep() { return nstep_; }
  const replay::NStep& nstep() const { return nstep_; }
  std::size_t size() const { return n_; }

 private:
  std::size_t n_;
  sim::BatchEnv env_;
  ExplorationNoise noise_;
  replay::NStep nstep_;
  sim::BatchStep step_;
  replay::TransitionRows rows_;
  std::vector<std::uint8_t> ended_;
  std::vector<float> obs_, actions_;
  std::vector<sim::EpisodeSummary> finished_;
  RecentEpisodes recent_;
};

}  // namespace skyforge::actor
