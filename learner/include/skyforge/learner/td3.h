// TD3 (Fujimoto et al. 2018) and DDPG (Lillicrap et al. 2016) on flat-buffer Eigen networks.
// One class: DDPG is the single-critic, no-smoothing, no-delay special case, so both share
// every line of plumbing.
//
// update() takes a batch whose observations are already normalised (see normalize_batch) and:
//   a'  = clip(mu_targ(s') + clip(N(0, target_noise_std), -clip, clip), -1, 1)   (TD3; DDPG: mu_targ(s'))
//   y   = r + gamma^n (1 - done) min_i Q_i,targ(s', a')                        (DDPG: one critic)
//         (n = agent.n_step: r is then the discounted sum of n rewards, s' the state n steps on)
//   critic loss  L_i = 1/2 mean_b w_b (Q_i(s, a) - y)^2   (w: importance weights, 1 if uniform)
//   every policy_delay updates: actor loss = -mean_b Q_1(s, mu(s)) (+ the CAPS smoothness terms
//   agent.caps_*: temporal |mu(s) - mu(s')|^2 and spatial |mu(s) - mu(s + e)|^2), then soft
//   target updates
// Gradients are clipped per network to L2 norm grad_clip (the paper's gradient threshold).
// Pure: no clock; the only randomness (target smoothing) comes from its own Rng. With
// agent.threads 2 the twin critics (their targets' forward passes, then their regressions,
// the actor step riding with critic 1's) run side by side on a TaskPair; each works on its own
// buffers, so the result is the same bits as with one thread.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "skyforge/common/parallel.h"
#include "skyforge/common/rng.h"
#include "skyforge/config/checkpoint.pb.h"
#include "skyforge/config/config.pb.h"
#include "skyforge/nn/mlp.h"
#include "skyforge/replay/replay.h"

namespace skyforge::learner {

struct UpdateStats {
  double critic_loss = 0.0;   // mean over critics
  double actor_loss = 0.0;    // -mean Q (only when the actor was updated)
  double mean_q = 0.0;        // mean Q_1(s, a) over the batch
  double mean_target = 0.0;   // mean y
  double critic_grad_norm = 0.0;  // before clipping (first critic)
  double actor_grad_norm = 0.0;
  bool actor_updated = false;
  double smoothness_loss = 0.0;   // the CAPS terms of the actor's loss (when the actor was updated)
};

// What to report after update `now`: its stats, with the actor's loss and gradient norm those
// of the last update that trained the actor (`before` carries them), since TD3 trains the actor
// only every policy_delay-th update and the others leave 0 there: a sampled report would
// otherwise read 0 half the time or, sampled in step with the delay, always.
inline UpdateStats carry_actor_stats(UpdateStats now, const UpdateStats& before) {
  if (!now.actor_updated) {
    now.actor_loss = before.actor_loss;
    now.actor_grad_norm = before.actor_grad_norm;
  }
  return now;
}

class Td3 {
 public:
  Td3(const config::Agent& cfg, int obs_dim, int action_dim, std::uint64_t seed);

  // One gradient update on a normalised batch. td_error (optional, batch size) receives
  // |y - Q_1(s, a)| for prioritized replay.
  UpdateStats update(const replay::Batch& batch, std::vector<double>* td_error = nullptr);

  bool is_td3() const { return twin_; }
  std::int64_t updates() const { return updates_; }
  std::int64_t actor_updates() const { return actor_updates_; }
  const nn::Mlp& actor() const { return actor_; }
  const nn::Mlp& actor_target() const { return actor_target_; }
  int num_critics() const { return static_cast<int>(critics_.size()); }
  const nn::Mlp& critic(int i) const { return critics_[static_cast<std::size_t>(i)]; }
  const nn::Mlp& critic_target(int i) const { return critic_targets_[static_cast<std::size_t>(i)]; }

  // Checkpoints: networks, targets, optimizer moments, the smoothing RNG and the counters.
  // restore_state() checks the algorithm and every size against this agent's config and
  // throws CheckpointError naming the mismatch; on error the agent is unchanged.
  config::AgentState save_state() const;
  void restore_state(const config::AgentState& s);

 private:
  void build_critic_input(std::span<const float> obs, const nn::Matrix& actions, std::size_t n, nn::Matrix& out) const;
  // Regression step of critic i on the batch (targets y_ ready); records its loss and grad norm.
  void critic_step(std::size_t i, const replay::Batch& b, std::vector<double>* td_error);
  // Deterministic policy gradient through critic 0 (after its step).
  void actor_step(const replay::Batch& b, UpdateStats& st);
  void add_smoothness(const replay::Batch& b, UpdateStats& st);
  // Runs f(0), f(1), ... for every critic: side by side for two critics on the TaskPair.
  template <class F>
  void for_each_critic(F&& f);

  // Critic scratch: one per critic with two threads (they work at once), one shared otherwise.
  struct CriticWork {
    nn::Workspace ws, ws_target;
    nn::Matrix dq;
    nn::AlignedVector grad;
  };

  config::Agent cfg_;
  int obs_dim_, action_dim_;
  bool twin_;
  Rng rng_;
  nn::Mlp actor_, actor_target_;
  std::vector<nn::Mlp> critics_, critic_targets_;
  nn::Adam actor_opt_;
  std::vector<nn::Adam> critic_opts_;
  std::int64_t updates_ = 0, actor_updates_ = 0;
  std::shared_ptr<TaskPair> pair_;  // shared by copies (restore_state builds one)
  bool parallel_ = false;
  std::vector<double> loss_, grad_norm_;  // per critic, of the last update
  double mean_q0_ = 0.0;
  // Scratch, reused between updates.
  std::vector<CriticWork> work_;
  nn::Workspace ws_actor_, ws_actor_target_, ws_actor_critic_, ws_caps_next_, ws_caps_near_;
  nn::Matrix next_act_, act_, q_in_, q_next_in_, q_actor_in_, dq_actor_, dx_, y_, dy_actor_, caps_diff_, caps_near_in_;
  nn::AlignedVector grad_actor_, grad_discard_;
};

// Normalises batch.obs and batch.next_obs in place with (mean, std).
void normalize_batch(replay::Batch& batch, std::span<const double> mean, std::span<const double> std);

}  // namespace skyforge::learner
