// Actor core: the policy an actor flies (actor network + the observation normaliser shipped
// with it) and the exploration noise. Pure: no DDS, no threads, randomness passed in.
#pragma once

#include <span>
#include <vector>

#include "skyforge/common/rng.h"
#include "skyforge/config/checkpoint.pb.h"
#include "skyforge/config/config.pb.h"
#include "skyforge/nn/mlp.h"

namespace skyforge::actor {

// A deterministic policy: normalise the raw observation with (mean, std), run the actor.
class Policy {
 public:
  Policy() = default;
  Policy(nn::Mlp actor, std::vector<double> mean, std::vector<double> std);

  int obs_dim() const { return actor_.inputs(); }
  int action_dim() const { return actor_.outputs(); }
  const nn::Mlp& network() const { return actor_; }
  std::span<const double> mean() const { return mean_; }
  std::span<const double> std() const { return std_; }
  // Replaces the parameters (same architecture) and the normaliser.
  void set(std::span<const float> params, std::span<const double> mean, std::span<const double> std);

  // n raw observations (obs_dim x n, column-major = one observation after another) -> n actions.
  void act(std::span<const float> raw_obs, std::size_t n, std::span<float> actions);

 private:
  nn::Mlp actor_;
  std::vector<double> mean_, std_;
  nn::Matrix input_;
  nn::Workspace ws_;
};

// Exploration noise for n environments x action_dim, one independent process per environment.
// GAUSSIAN: a + std N(0,1). ORNSTEIN_UHLENBECK (MATLAB's form, sample time dt):
//   x <- x + mean_attraction (0 - x) dt + std sqrt(dt) N(0,1); a + x.
// std decays per step by (1 - std_decay) down to std_min.
class ExplorationNoise {
 public:
  ExplorationNoise() = default;
  // kind must be resolved (not AGENT_DEFAULT): see resolve_exploration().
  ExplorationNoise(const config::Exploration& cfg, std::size_t n, int action_dim, double dt);
  void reset(std::size_t env);  // at an episode start
  // Adds noise to the n x action_dim actions in place and clamps them to [-1, 1].
  void apply(std::span<float> actions, Rng& rng);
  double current_std() const { return std_; }
  std::span<const double> state() const { return x_; }
  // Checkpoints: the decayed std and every process's state (CheckpointError on a size mismatch).
  config::NoiseState save_state() const;
  void restore_state(const config::NoiseState& s);

 private:
  config::Exploration cfg_;
  int action_dim_ = 0;
  double dt_ = 0.01;
  double std_ = 0.1;
  std::vector<double> x_;
};

// The paper's per-agent default (Table I): DDPG Gaussian, TD3 Ornstein-Uhlenbeck.
config::Exploration resolve_exploration(const config::Agent& agent);

}  // namespace skyforge::actor
