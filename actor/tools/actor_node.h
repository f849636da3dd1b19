// skyforge_actor as a module: ActorNode owns one actor's topic endpoints and its cores:
//   sim::BatchEnv (distributed.envs_per_actor quadrotors), actor::Policy and ExplorationNoise,
//   replay::NStep (n-step transitions, as in the single-process trainer), actor::Outbox (the
//   window of batches in flight, kept until a replay snapshot holds them, resent after a replay
//   restart), PeerBinding (which participant is the learner).
// It flies the newest policy it has received with the exploration noise in the current
// curriculum stage and publishes what it sees:
//   transitions  -> skyforge/transitions (batches of envs x distributed.steps_per_batch)
//   episodes     -> skyforge/episodes (finished episodes, for the learner's curriculum)
//   ActorStats   -> skyforge/actor_stats (steps/s, returns, policy version, weights latency)
// It reads skyforge/policy_weights and skyforge/curriculum_stage (transient-local: a late joiner
// gets the current ones at once; only from the learner it bound to; any other writer's are
// ignored and counted) and skyforge/replay_flow, and publishes a batch only while the replay
// accepts, its window is open, and both the replay's transition reader and the learner's episode
// reader are matched (volatile samples written before would be lost). Weights are polled every
// environment step, also while waiting, so a new policy is applied within one step.
#pragma once

#include <chrono>
#include <cstdint>
#include <deque>
#include <string>
#include <vector>

#include "skyforge/actor/rollout.h"
#include "skyforge/common/liveness.h"
#include "skyforge/actor/outbox.h"
#include "skyforge/actor/policy.h"
#include "skyforge/common/peer_binding.h"
#include "skyforge/common/rng.h"
#include "skyforge/config/config.pb.h"
#include "skyforge/dds/dds.h"
#include "skyforge/dds/process.h"
#include "skyforge/dds/topics.h"
#include "skyforge/replay/nstep.h"
#include "skyforge/sim/batch_env.h"

namespace skyforge::actor_node {

using clock_type = std::chrono::steady_clock;

class ActorNode {
 public:
  struct Options {
    std::uint32_t actor_id = 0;
    double duration_s = 0.0;       // 0: until SIGINT/SIGTERM
    bool bench_transport = false;  // synthetic batches through the same publishing path
  };
  ActorNode(const config::Experiment& cfg, const dds::ProcessOptions& po, const Options& opt);
  int run();

 private:
  int run_transport_bench();
  // One batch of steps_per_batch steps of every environment into rows_ (false: stopped first).
  bool collect();
  void step_once();
  void publish(std::uint32_t ended);
  void wait_for_policy();
  bool from_learner(const PeerId& from, const char* what);
  void poll_weights();
  void poll_stage();
  void poll_flow(std::chrono::milliseconds timeout);
  bool learner_alive();
  void learner_heard();
  bool learner_ok(bool need_learner);
  bool can_publish(bool need_learner);
  void wait_for_flow(bool need_learner);
  void write(const msg::TransitionBatch& b);
  void publish_stats(clock_type::time_point now);
  void maybe_stats();
  bool expired() const;
  bool done() const { return stop_requested() || expired(); }

  const config::Experiment cfg_;
  const config::Distributed dc_;
  const Options opt_;
  const std::size_t n_, steps_per_batch_;
  const std::uint64_t warmup_;
  const std::uint32_t num_stages_;
  const std::uint64_t instance_;
  const bool pause_without_learner_;

  actor::Rollout rollout_;  // environments, exploration noise, n-step transitions, recent episodes
  const int obs_dim_, act_dim_;
  Rng rng_;
  actor::Policy policy_;
  bool have_policy_ = false;
  std::uint64_t policy_version_ = 0, weights_received_ = 0, learner_instance_ = 0;

  dds::Participant participant_;
  dds::TopicWriter<msg::TransitionBatch> tx_;
  dds::TopicWriter<msg::EpisodeBatch> ep_writer_;
  dds::TopicWriter<msg::ActorStats> stats_writer_;
  dds::TopicReader<msg::PolicyWeights> weights_;
  dds::TopicReader<msg::CurriculumStage> stages_;
  dds::TopicReader<msg::ReplayFlow> flows_;
  dds::TopicReader<msg::LearnerStats> learner_stats_;
  dds::RejectLog bad_weights_{"weights"}, bad_stage_{"curriculum stage"}, bad_flow_{"replay flow"};
  dds::RejectLog foreign_log_{"message of a foreign participant"};
  PeerBinding learner_binding_;

  // Learner liveness: its LearnerStats (every stats_period_s) and weights are its heartbeat.
  Liveness learner_live_{dc_.liveness_timeout_s(), clock_type::now()};
  bool learner_seen_ = false;
  std::vector<double> latencies_;  // ms, since the last stats message

  // Flow control from the replay, and the batches kept for it.
  actor::Outbox<msg::TransitionBatch> outbox_;
  bool accept_ = false, flow_seen_ = false, warned_replay_ = false;
  clock_type::time_point last_flow_ = clock_type::now();
  std::uint64_t seq_ = 0;  // next transition batch

  msg::TransitionBatch batch_;
  msg::EpisodeBatch episodes_msg_;
  std::uint64_t ep_seq_ = 0, env_steps_ = 0, episodes_ = 0;

  const clock_type::time_point t0_ = clock_type::now();
  clock_type::time_point next_stats_ = t0_, last_stats_ = t0_;
  std::uint64_t steps_at_stats_ = 0;
  double waited_s_ = 0.0, waited_at_stats_ = 0.0;
};

}  // namespace skyforge::actor_node
