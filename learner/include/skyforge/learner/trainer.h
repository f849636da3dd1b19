// Single-process trainer: the simulator's BatchEnv, exploration, replay, the TD3/DDPG learner
// and the curriculum controller in one loop. The distributed system reuses every piece; only
// the transport differs. Pure apart from the replay core's mutex: no clock, no files here
// (skyforge_train adds progress, metrics, checkpoints around it).
#pragma once

#include <cstdint>
#include <deque>
#include <memory>
#include <vector>

#include "skyforge/actor/policy.h"
#include "skyforge/config/checkpoint.pb.h"
#include "skyforge/config/config.pb.h"
#include "skyforge/config/policy.pb.h"
#include "skyforge/learner/augment.h"
#include "skyforge/learner/curriculum.h"
#include "skyforge/learner/evaluation.h"
#include "skyforge/learner/td3.h"
#include "skyforge/nn/mlp.h"
#include "skyforge/replay/nstep.h"
#include "skyforge/replay/replay.h"
#include "skyforge/actor/rollout.h"
#include "skyforge/replay/schedule.h"
#include "skyforge/sim/batch_env.h"

namespace skyforge::learner {

struct TrainerCounters {
  std::uint64_t env_steps = 0;   // environment steps over all envs
  std::uint64_t episodes = 0;
  std::uint64_t updates = 0;
  int stage = 0;
  std::uint64_t promotions = 0;
  // Means over the last 100 finished episodes (error: settled error, see EpisodeSummary).
  double recent_return = 0.0;
  double recent_success = 0.0;
  double recent_error = 0.0;
  UpdateStats last_update;
  std::size_t replay_size = 0;
};

// The checkpoint of a trained agent's policy (actor, the normaliser it was trained with, and
// where in training it was taken), as both trainers write it.
config::PolicySnapshot policy_snapshot(const config::Experiment& cfg, const Td3& agent, std::span<const double> mean,
                                       std::span<const double> std, std::uint64_t env_steps, int stage);

class Trainer {
 public:
  explicit Trainer(const config::Experiment& cfg);

  // One environment step of every env, then the updates the schedule asks for.
  void iterate();
  bool done() const { return counters_.env_steps >= cfg_.trainer().total_steps(); }
  const TrainerCounters& counters() const { return counters_; }
  // Finished training episodes since the last call (for per-episode logs).
  std::vector<sim::EpisodeSummary> take_finished();

  // The test protocol (evaluate_stage) on the current policy.
  EvalSummary evaluate(int stage, int episodes, std::uint64_t seed);
  // The current actor with the current normaliser, as an evaluation flies it (no exploration).
  actor::Policy current_policy() const;
  // Gives the curriculum an evaluation of the current stage (gate EVALUATION); returns true
  // when it promoted (new episodes then start in the next stage).
  bool record_evaluation(const EvalSummary& r);

  const Td3& agent() const { return *agent_; }
  const nn::RunningNormalizer& normalizer() const { return normalizer_; }
  std::vector<double> norm_mean() const;
  std::vector<double> norm_std() const;
  config::PolicySnapshot snapshot() const;
  const config::Experiment& config() const { return cfg_; }

  // The whole training state (TrainerCheckpoint): a Trainer built from the same config and
  // given it continues bit for bit as this one would. Without the replay contents the resumed
  // run refills its replay and is no longer exact.
  config::TrainerCheckpoint save_checkpoint(bool with_replay = true) const;
  // Throws CheckpointError naming what does not fit this trainer's config (check the config
  // first with check_resume_config()). The trainer is unusable after an error.
  void restore_checkpoint(const config::TrainerCheckpoint& ckpt);

 private:
  // Up to n updates (fewer if the replay refuses a sample); returns how many ran.
  std::uint64_t run_updates(std::uint64_t n);
  void sync_policy();
  void update_recent_means();

  config::Experiment cfg_;
  actor::Rollout rollout_;  // environments, exploration noise, n-step transitions, recent episodes
  std::unique_ptr<Td3> agent_;
  replay::ReplayBuffer replay_;
  replay::UpdateSchedule schedule_;
  CurriculumController curriculum_;
  nn::RunningNormalizer normalizer_;
  std::vector<double> static_mean_, static_std_;
  actor::Policy policy_;
  Mirror mirror_;
  Rng explore_rng_, sample_rng_;
  replay::Batch batch_;
  std::vector<double> td_error_;
  TrainerCounters counters_;
};

}  // namespace skyforge::learner
