// Many environments stepped in one call: what actors run. Environment i draws its randomness
// from its own stream, derive_seed(seed, i), so a batch of N is N independent, reproducible
// environments, and stepping the batch is bit-identical to stepping each one alone.
//
// Episodes reset automatically: when environment i's episode ends during step(), next_obs
// holds its final observation (for the transition) and observations() already holds the first
// observation of its next episode (for the next action).
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "skyforge/config/checkpoint.pb.h"
#include "skyforge/sim/env.h"

namespace skyforge::sim {

struct EpisodeSummary {
  std::size_t env = 0;
  int stage = 0;
  double episode_return = 0.0;
  int steps = 0;
  EpisodeEnd end = EpisodeEnd::kNone;
  std::size_t waypoints_reached = 0;
  std::size_t waypoints = 0;
  double final_distance = 0.0;  // to the last tracked target, m
  double settled_error = 0.0;   // success: mean distance over the final hold; else final_distance
  double mass_start = 0.0, mass_end = 0.0;
};

struct BatchStep {
  std::vector<float> next_obs;           // n * obs_dim, raw
  std::vector<float> reward;             // n
  std::vector<std::uint8_t> terminated;  // n
  std::vector<std::uint8_t> truncated;   // n
  std::vector<EpisodeSummary> finished;  // episodes that ended in this step
};

class BatchEnv {
 public:
  BatchEnv(const config::Experiment& cfg, std::size_t n, std::uint64_t seed);

  std::size_t size() const { return states_.size(); }
  int obs_dim() const { return model_.obs_dim(); }
  const EnvModel& model() const { return model_; }
  const EnvState& state(std::size_t i) const { return states_[i]; }

  // Stage used for every episode that starts from now on (running episodes finish in theirs);
  // with curriculum.earlier_stage_fraction that share of training episodes runs a uniformly
  // chosen earlier stage instead.
  void set_stage(int stage);
  int stage() const { return stage_; }
  void set_reset_options(const ResetOptions& opt) { reset_opt_ = opt; }
  // Resets every environment now.
  void reset_all();

  // actions: n * kActionDim normalised actions. Fills `out` (resized as needed).
  void step(std::span<const float> actions, BatchStep& out);
  // Current raw observations, n * obs_dim (after any automatic resets).
  std::span<const float> observations() const { return obs_; }

  // Checkpoints: every environment's episode state and random stream, and the current
  // observations, so stepping on from a restored batch gives the same bits as never stopping.
  // restore_state() checks the batch size and observation size (CheckpointError).
  config::BatchEnvState save_state() const;
  void restore_state(const config::BatchEnvState& s);

 private:
  void reset_one(std::size_t i);

  EnvModel model_;
  std::vector<EnvState> states_;
  std::vector<Rng> rngs_;
  std::vector<float> obs_;
  ResetOptions reset_opt_;
  int stage_;
  double earlier_fraction_;
};

}  // namespace skyforge::sim
