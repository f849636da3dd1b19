// skyforge_learner as a module: LearnerNode owns the learner's topic endpoints and its cores
// (learner::Td3, CurriculumController, RunRecorder, Mirror augmentation). It trains TD3 or DDPG
// (the same Td3 core as skyforge_train) on mini-batches served by skyforge_replay, and drives
// the run:
//   - keeps distributed.requests_in_flight SampleRequests outstanding (credit-based flow: the
//     replay answers each with as many mini-batches as the update schedule owes);
//   - publishes the actor weights (with the replay's observation normaliser) every
//     distributed.weights_every_updates updates, transient-local so late actors get them;
//   - runs the curriculum controller on the episodes the actors report (and on its periodic
//     test-protocol evaluations) and publishes the stage;
//   - writes the run directory (metrics, episodes, evaluations, policy checkpoints and its own
//     state for --resume) and LearnerStats; stops at trainer.total_steps environment steps over
//     all actors (or trainer.max_wall_time_s, or trainer.stop_at_success).
#pragma once

#include <chrono>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "skyforge/actor/rollout.h"
#include "skyforge/common/liveness.h"
#include "skyforge/common/rng.h"
#include "skyforge/config/checkpoint.pb.h"
#include "skyforge/config/config.pb.h"
#include "skyforge/dds/dds.h"
#include "skyforge/dds/process.h"
#include "skyforge/dds/topics.h"
#include "skyforge/learner/actor_steps.h"
#include "skyforge/learner/augment.h"
#include "skyforge/learner/cadence.h"
#include "skyforge/learner/curriculum.h"
#include "skyforge/learner/evaluation.h"
#include "skyforge/learner/request_credit.h"
#include "skyforge/learner/run_recorder.h"
#include "skyforge/learner/td3.h"
#include "skyforge/replay/replay.h"
#include "skyforge/sim/batch_env.h"
#include "skyforge/sim/env.h"

namespace skyforge::learner_node {

using clock_type = std::chrono::steady_clock;

// One actor id as the learner sees it: its step count, policy version and heartbeat.
struct ActorView {
  learner::ActorSteps steps;
  std::uint64_t total() const { return steps.total(); }
  void report(std::uint64_t inst, std::uint64_t env_steps) { steps.report(inst, env_steps); }
  std::uint64_t policy_version = 0;
  double lag_at_report = 0;  // learner policy version minus policy_version when the stats arrived
  bool has_stats = false;
  // ActorStats is the actor's heartbeat; silence is counted from its first one.
  std::optional<Liveness> live;
};


class LearnerNode {
 public:
  struct Options {
    std::string run_dir;      // empty: trainer.run_dir or runs/<name>
    std::string resume_path;  // a learner_<updates>.ckpt or a run directory (its newest); empty: fresh
  };
  LearnerNode(const config::Experiment& cfg, const dds::ProcessOptions& po, const Options& opt);
  int run();  // 0 done, 130 interrupted

 private:
  bool load_resume(const std::string& path);  // fills ckpt_, resume_file_; false without --resume
  void publish_weights();
  void publish_stage();
  double wall() const;
  config::PolicySnapshot snapshot() const;
  void save_state();
  void run_eval();
  void take_episodes();
  void take_actor_stats();
  void check_liveness();
  void request_samples();
  void take_samples();
  void train_on(const msg::SampleBatch& sb);
  void cadence(clock_type::time_point now);
  void print_progress();
  std::string startup_phase() const;
  void publish_evaluation(const learner::InRunEvaluation& e);
  void publish_stats(clock_type::time_point now);
  std::uint64_t total_env_steps() const;
  void policy_lag(double& mean, double& max) const;

  const config::Experiment cfg_;
  const config::Distributed dc_;
  const config::Trainer tc_;
  const std::string run_dir_;
  const sim::EnvModel model_;
  const int obs_dim_, act_dim_;
  learner::Td3 agent_;
  learner::CurriculumController curriculum_;
  std::vector<double> norm_mean_, norm_std_;
  const bool prioritized_;
  const std::uint32_t batch_size_;
  config::LearnerCheckpoint ckpt_;
  std::string resume_file_;
  const bool resumed_;
  learner::RunRecorder rec_;
  const std::uint64_t instance_;

  dds::Participant participant_;
  dds::TopicWriter<msg::PolicyWeights> weights_writer_;
  dds::TopicWriter<msg::CurriculumStage> stage_writer_;
  dds::TopicWriter<msg::LearnerStats> stats_writer_;
  dds::TopicWriter<msg::SampleRequest> request_writer_;
  dds::TopicWriter<msg::PriorityUpdate> priority_writer_;
  // For the dashboard only: null when it cannot be created (a secure run whose permissions,
  // made before the topic existed, lack skyforge/evaluations); the run goes on without it.
  std::unique_ptr<dds::TopicWriter<msg::Evaluation>> eval_writer_;
  dds::TopicReader<msg::SampleBatch> samples_;
  dds::TopicReader<msg::EpisodeBatch> episodes_reader_;
  dds::TopicReader<msg::ActorStats> actor_stats_;
  dds::RejectLog bad_samples_{"sample batch"}, bad_episodes_{"episode batch"}, bad_stats_{"actor stats"};
  const std::uint32_t num_stages_;

  std::uint64_t env_steps_, episodes_, samples_received_ = 0;
  std::map<std::uint32_t, ActorView> actors_;
  std::uint64_t failed_weights_writes_ = 0, failed_priority_writes_ = 0;

  const clock_type::time_point t0_ = clock_type::now();
  const double wall_offset_;
  const double cpu0_;
  clock_type::time_point last_state_ = t0_;
  actor::RecentEpisodes recent_;  // the actors' last 100 finished episodes
  learner::UpdateStats last_update_;
  std::uint64_t replay_size_ = 0;
  bool stop_success_ = false;

  std::uint64_t next_request_id_ = 0, weights_at_ = 0;
  std::uint64_t last_eval_step_ = ~0ull;  // env steps of the last evaluation (run_eval)
  learner::InRunEvaluation last_eval_;     // the newest evaluation, for the end-of-run summary
  learner::RequestCredit credit_{dc_.requests_in_flight(), dc_.request_timeout_s(), t0_};
  double wait_s_ = 0.0, wait_at_stats_ = 0.0;
  clock_type::time_point next_stats_ = t0_, last_stats_ = t0_;
  std::uint64_t updates_at_stats_ = 0, samples_at_stats_ = 0;
  msg::PriorityUpdate pu_;
  replay::Batch batch_;
  std::vector<double> td_error_;
  const learner::Mirror mirror_;
  Rng mirror_rng_;
  learner::Cadence cadence_;  // metrics, evaluation, checkpoints, snapshots, progress: as skyforge_train
};

}  // namespace skyforge::learner_node
