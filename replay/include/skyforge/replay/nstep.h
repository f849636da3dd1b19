// n-step transitions (agent.n_step): what both trainers store when the learner bootstraps
// n steps ahead, y = R + gamma^n (1 - done) Q'(s_{t+n}), with R = sum_k gamma^k r_{t+k}.
// One FIFO per environment turns its stream of one-step transitions into
//   (s_t, a_t, R_t^(n), s_{t+n}, done = 0)         once n steps are in,
//   (s_t, a_t, R_t^(k), s_end, done = 1), k <= n   for the last steps before a termination,
// and drops the last n - 1 steps before a truncation (time limit, held success): they would
// bootstrap with gamma^k, k < n, which a stored transition cannot say. n = 1 is the plain
// one-step stream, unchanged. Pure.
#pragma once

#include <cstdint>
#include <deque>
#include <span>
#include <vector>

#include "skyforge/config/checkpoint.pb.h"

namespace skyforge::replay {

// Transitions as flat rows, appended to.
struct TransitionRows {
  std::size_t count = 0;
  std::vector<float> obs, action, reward, next_obs, done;
  void clear();
};

class NStep {
 public:
  NStep() = default;
  NStep(std::size_t envs, int obs_dim, int action_dim, int n, double gamma);
  int n() const { return n_; }

  // One step of every environment: obs, action (envs x dim), reward, next_obs, terminated
  // (no bootstrap) and ended (the episode is over: terminated or truncated). Completed
  // transitions are appended to out.
  void add(std::span<const float> obs, std::span<const float> action, std::span<const float> reward,
           std::span<const float> next_obs, std::span<const std::uint8_t> terminated,
           std::span<const std::uint8_t> ended, TransitionRows& out);

  // Checkpoints: every environment's pending steps (CheckpointError on a size mismatch).
  config::NStepState save_state() const;
  void restore_state(const config::NStepState& s);

 private:
  struct Step {
    std::vector<float> obs, action;
    float reward;
  };
  void emit(std::size_t env, std::size_t first, std::span<const float> next_obs, bool done, TransitionRows& out) const;

  std::size_t envs_ = 0;
  int obs_dim_ = 0, action_dim_ = 0, n_ = 1;
  double gamma_ = 0.99;
  std::vector<std::deque<Step>> pending_;
};

}  // namespace skyforge::replay
