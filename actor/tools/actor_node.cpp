#include "actor_node.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cstdio>
#include <thread>

#include "skyforge/actor/wire.h"
#include "skyforge/common/stats.h"
#include "skyforge/dds/validate.h"

namespace skyforge::actor_node {
namespace {

using ms = std::chrono::milliseconds;

using stats::percentile;  // linear interpolation between closest ranks (skyforge/common/stats.h)

std::size_t envs_of(const config::Experiment& cfg) {
  const auto& dc = cfg.distributed();
  return dc.envs_per_actor() > 0 ? dc.envs_per_actor()
                                 : std::max<std::size_t>(1, cfg.trainer().num_envs() / dc.num_actors());
}

}  // namespace

ActorNode::ActorNode(const config::Experiment& cfg, const dds::ProcessOptions& po, const Options& opt)
    : cfg_(cfg),
      dc_(cfg.distributed()),
      opt_(opt),
      n_(envs_of(cfg)),
      steps_per_batch_(dc_.steps_per_batch()),
      warmup_(cfg.schedule().warmup_steps() / dc_.num_actors()),
      num_stages_(static_cast<std::uint32_t>(cfg.curriculum().stage_size())),
      instance_(process_instance_id()),
      pause_without_learner_(dc_.on_learner_loss() == config::Distributed::PAUSE),
      rollout_(cfg, n_, derive_seed(cfg.seed(), 1000 + opt.actor_id)),
      obs_dim_(rollout_.env().obs_dim()),
      act_dim_(sim::kActionDim),
      rng_(derive_seed(cfg.seed(), 2000 + opt.actor_id)),
      participant_(po.domain_options("skyforge_actor_" + std::to_string(opt.actor_id))),
      tx_(participant_),
      ep_writer_(participant_),
      stats_writer_(participant_),
      weights_(participant_),
      stages_(participant_),
      flows_(participant_),
      learner_stats_(participant_),
      outbox_(dc_.actor_retain_transitions(), static_cast<std::int64_t>(dc_.actor_window())) {
  batch_.schema_version(msg::TYPES_VERSION);
  batch_.actor_id(opt.actor_id);
  batch_.obs_dim(static_cast<std::uint32_t>(obs_dim_));
  batch_.action_dim(static_cast<std::uint32_t>(act_dim_));
  batch_.instance(instance_);
  episodes_msg_.actor_id(opt.actor_id);
  episodes_msg_.instance(instance_);
  spdlog::info("actor {} on domain {}: {} envs x {} steps per batch, stage {}, QoS {} ({})", opt.actor_id, po.domain,
               n_, steps_per_batch_, cfg.curriculum().stage(rollout_.env().stage()).name(), po.qos_file, po.profile);
}

bool ActorNode::expired() const {
  return opt_.duration_s > 0 && std::chrono::duration<double>(clock_type::now() - t0_).count() >= opt_.duration_s;
}

// ---- from the learner ----

bool ActorNode::from_learner(const PeerId& from, const char* what) {
  const auto& peer = learner_binding_.peer();
  const bool present = learner_binding_.bound() && (weights_.has_writer_from(peer) || stages_.has_writer_from(peer) ||
                                                    learner_stats_.has_writer_from(peer));
  return dds::admit_from_learner(learner_binding_, from, present, foreign_log_, "actor " + std::to_string(opt_.actor_id),
                                 what);
}

void ActorNode::poll_weights() {
  msg::PolicyWeights w;
  PeerId from{};
  while (weights_.take(w, ms(0), &from)) {
    if (auto why = dds::validate(w, static_cast<std::uint32_t>(obs_dim_), static_cast<std::uint32_t>(act_dim_))) {
      bad_weights_.reject(*why);
      continue;
    }
    if (!from_learner(from, "weights")) continue;
    // A lower version from the same learner is stale; a new learner instance (restarted from
    // its checkpoint, so usually with a lower version) is taken at once.
    if (have_policy_ && w.instance() == learner_instance_ && w.version() < policy_version_) continue;
    if (have_policy_ && w.instance() != learner_instance_)
      spdlog::info("actor {}: weights from a new learner instance (version {}, was flying {})", opt_.actor_id,
                   w.version(), policy_version_);
    learner_instance_ = w.instance();
    learner_heard();
    actor::apply_weights(w, policy_);
    const std::uint64_t now = steady_now_ns();
    // The first message may be a transient-local one published long before we started.
    if (have_policy_ && now >= w.publish_time_ns())
      latencies_.push_back(static_cast<double>(now - w.publish_time_ns()) * 1e-6);
    if (!have_policy_) spdlog::info("actor {}: first policy, version {}", opt_.actor_id, w.version());
    have_policy_ = true;
    policy_version_ = w.version();
    ++weights_received_;
  }
  bad_weights_.count_undecodable(weights_);
  poll_stage();
}

void ActorNode::poll_stage() {
  msg::CurriculumStage s;
  PeerId from{};
  bad_stage_.count_undecodable(stages_);
  while (stages_.take(s, ms(0), &from)) {
    if (auto why = dds::validate(s, num_stages_)) {
      bad_stage_.reject(*why);
      continue;
    }
    if (!from_learner(from, "curriculum stage")) continue;
    if (static_cast<int>(s.stage()) != rollout_.env().stage()) {
      rollout_.env().set_stage(static_cast<int>(s.stage()));
      spdlog::info("actor {}: stage {} ({})", opt_.actor_id, s.stage(), s.name());
    }
  }
}

bool ActorNode::learner_alive() {
  msg::LearnerStats ls;
  PeerId from{};
  // The heartbeat goes through the binding too: a restarted learner is bound by its first
  // LearnerStats once the old one is gone, without waiting for its next weights.
  while (learner_stats_.take(ls, ms(0), &from))
    if (ls.schema_version() == msg::TYPES_VERSION && from_learner(from, "learner stats")) learner_heard();
  const auto now = clock_type::now();
  if (learner_live_.check(now) == Liveness::Change::kLost)
    spdlog::warn("actor {}: no learner heard for {:.1f} s; {}", opt_.actor_id, learner_live_.silent_s(now),
                 pause_without_learner_ ? "pausing until it is back" : "flying the last policy");
  return learner_live_.alive();
}

void ActorNode::learner_heard() {
  if (learner_live_.heard(clock_type::now()) == Liveness::Change::kBack)
    spdlog::info("actor {}: learner back", opt_.actor_id);
}

// ---- from the replay ----

void ActorNode::poll_flow(ms timeout) {
  msg::ReplayFlow flow;
  bool got = false;
  bad_flow_.count_undecodable(flows_);
  while (flows_.take(flow, got ? ms(0) : timeout)) {
    got = true;
    if (auto why = dds::validate(flow)) {
      bad_flow_.reject(*why);
      continue;
    }
    accept_ = flow.accept();
    // Our entry: what the replay holds of this actor process, and what is on its disk.
    actor::Outbox<msg::TransitionBatch>::Flow f{flow.instance(), -1, 0, flow.durable()};
    for (std::size_t i = 0; i < flow.actor_id().size(); ++i)
      if (flow.actor_id()[i] == opt_.actor_id && flow.actor_instance()[i] == instance_) {
        f.held = static_cast<std::int64_t>(flow.last_seq()[i]);
        f.durable_next = flow.durable_next()[i];
      }
    const auto r = outbox_.on_flow(f);
    if (r.restarted && f.durable)
      spdlog::warn("actor {}: replay restarted; its snapshot holds our batches below {}, we sent up to {}: resending "
                   "{} kept batches", opt_.actor_id, f.durable_next, outbox_.last_sent(), r.resend);
    else if (r.restarted)
      spdlog::warn("actor {}: replay restarted; {} batches in flight to the old one are lost", opt_.actor_id, r.lost);
    last_flow_ = clock_type::now();
    flow_seen_ = true;
    warned_replay_ = false;
  }
}

// The learner must have been there once (its episode reader matched), so that the first
// episodes reach the curriculum; after that, losing it means keep flying (KEEP_FLYING) or
// waiting for it (PAUSE).
bool ActorNode::learner_ok(bool need_learner) {
  if (!need_learner) return true;
  if (ep_writer_.matched() > 0) learner_seen_ = true;
  const bool alive = learner_alive();  // logs losing and regaining it in either mode
  if (pause_without_learner_) return alive && ep_writer_.matched() > 0;
  return learner_seen_;
}

bool ActorNode::can_publish(bool need_learner) {
  const bool learner = learner_ok(need_learner);  // first: it also keeps the learner's liveness current
  return flow_seen_ && accept_ && tx_.matched() > 0 && learner && outbox_.window_open();
}

// Waits for the replay's permission to publish: accepting, our window not full, and the readers
// matched (the learner's episode reader too unless `need_learner` is false).
void ActorNode::wait_for_flow(bool need_learner) {
  poll_flow(ms(0));
  while (!done() && !can_publish(need_learner)) {
    const auto w0 = clock_type::now();
    poll_flow(ms(2));
    poll_weights();
    waited_s_ += seconds_since(w0);
    if (!warned_replay_ && seconds_since(last_flow_) > dc_.replay_timeout_s()) {
      spdlog::warn("actor {}: no flow from the replay server for {:.0f} s; holding transitions", opt_.actor_id,
                   seconds_since(last_flow_));
      warned_replay_ = true;
    }
    maybe_stats();
  }
}

// A writer blocked by a slow reader keeps the weights and the stats flowing: an actor that waits
// stays visible on the monitor instead of going silent.
void ActorNode::write(const msg::TransitionBatch& b) {
  while (!stop_requested() && tx_.write(b) == dds::WriteResult::kTimeout) {
    poll_weights();
    maybe_stats();
  }
}

// ---- stats ----

void ActorNode::publish_stats(clock_type::time_point now) {
  msg::ActorStats s;
  s.schema_version(msg::TYPES_VERSION);
  s.actor_id(opt_.actor_id);
  const double dt = std::max(1e-6, std::chrono::duration<double>(now - last_stats_).count());
  s.steps_per_second(static_cast<double>(env_steps_ - steps_at_stats_) / dt);
  s.env_steps(env_steps_);
  s.episodes(episodes_);
  s.mean_return(rollout_.recent().mean_return());
  s.success_rate(rollout_.recent().success_rate());
  s.policy_version(policy_version_);
  s.stage(static_cast<std::uint32_t>(rollout_.env().stage()));
  s.num_envs(static_cast<std::uint32_t>(n_));
  s.weights_received(weights_received_);
  s.weights_rejected(bad_weights_.total());
  s.weights_latency_p50_ms(percentile(latencies_, 0.5));
  s.weights_latency_p99_ms(percentile(latencies_, 0.99));
  s.weights_latency_max_ms(latencies_.empty() ? 0.0 : *std::max_element(latencies_.begin(), latencies_.end()));
  s.flow_wait_fraction((waited_s_ - waited_at_stats_) / dt);
  s.uptime_s(std::chrono::duration<double>(now - t0_).count());
  s.instance(instance_);
  s.foreign_writers(learner_binding_.foreign_writers());
  s.foreign_messages(learner_binding_.foreign_messages());
  s.resent_batches(outbox_.resent_count());
  s.retained_batches(outbox_.retained());
  s.unprotected_batches(outbox_.unprotected());
  stats_writer_.write(s);
  latencies_.clear();
  last_stats_ = now;
  steps_at_stats_ = env_steps_;
  waited_at_stats_ = waited_s_;
}

void ActorNode::maybe_stats() {
  const auto now = clock_type::now();
  if (now < next_stats_) return;
  publish_stats(now);
  next_stats_ = now + std::chrono::duration_cast<clock_type::duration>(std::chrono::duration<double>(dc_.stats_period_s()));
}

// ---- flying ----

// Past the random warm-up without a policy: wait for the learner's first weights.
void ActorNode::wait_for_policy() {
  while (!have_policy_ && env_steps_ >= warmup_ && !done()) {
    const auto w0 = clock_type::now();
    poll_weights();
    if (!have_policy_) std::this_thread::sleep_for(ms(5));
    waited_s_ += seconds_since(w0);
    maybe_stats();
  }
}

void ActorNode::step_once() {
  rollout_.step(have_policy_ ? &policy_ : nullptr, rng_);
  episodes_ += rollout_.last_step().finished.size();
  env_steps_ += n_;
}

bool ActorNode::collect() {
  rollout_.rows().clear();
  rollout_.finished().clear();
  for (std::size_t s = 0; s < steps_per_batch_ && !stop_requested(); ++s) {
    poll_weights();
    wait_for_policy();
    if (!have_policy_ && env_steps_ >= warmup_) break;
    step_once();
  }
  return rollout_.rows().count > 0;
}

void ActorNode::publish(std::uint32_t ended) {
  const auto& rows = rollout_.rows();
  batch_.obs(rows.obs);
  batch_.action(rows.action);
  batch_.reward(rows.reward);
  batch_.next_obs(rows.next_obs);
  batch_.done().assign(rows.count, 0);
  for (std::size_t i = 0; i < rows.count; ++i) batch_.done()[i] = rows.done[i] > 0.5f ? 1 : 0;
  // Batches a restarted replay does not have go first, through the same gate (the gate's own
  // flow poll may be what finds the restart, so this is checked after every opening).
  for (;;) {
    wait_for_flow(true);
    if (done()) return;
    auto k = outbox_.next_resend();
    if (!k) break;
    write(*k);
    outbox_.resent(*k);
  }
  batch_.seq(seq_++);
  batch_.policy_version(policy_version_);
  batch_.stage(static_cast<std::uint32_t>(rollout_.env().stage()));
  batch_.episodes(ended);
  batch_.count(static_cast<std::uint32_t>(batch_.reward().size()));
  write(batch_);
  if (outbox_.sent(batch_))
    spdlog::warn("actor {}: more than {} transitions sent and not yet in a replay snapshot: the oldest are no longer "
                 "kept (distributed.actor_retain_transitions)", opt_.actor_id, dc_.actor_retain_transitions());
  if (const auto& finished = rollout_.finished(); !finished.empty()) {
    actor::fill_episodes(finished, episodes_msg_);
    episodes_msg_.seq(ep_seq_++);
    episodes_msg_.env_steps(env_steps_);
    while (!stop_requested() && ep_writer_.write(episodes_msg_) == dds::WriteResult::kTimeout) maybe_stats();
  }
}

int ActorNode::run() {
  if (opt_.bench_transport) return run_transport_bench();
  while (!done()) {
    const std::uint64_t episodes_before = episodes_;
    if (!collect()) continue;
    publish(static_cast<std::uint32_t>(episodes_ - episodes_before));
    maybe_stats();
  }
  publish_stats(clock_type::now());
  spdlog::info("actor {} stopping: {} env steps, {} episodes, {} batches ({} resent to a replay that restarted, {} "
               "lost in flight to one, {} no longer kept before a snapshot had them), policy version {}, peak RSS "
               "{:.1f} MiB",
               opt_.actor_id, env_steps_, episodes_, seq_, outbox_.resent_count(), outbox_.lost_in_flight(),
               outbox_.unprotected(), policy_version_, peak_rss_mib());
  return 0;
}

// Transport benchmark: the same publishing path (flow gate, writer) with synthetic valid
// transitions and no simulation or policy, to measure what DDS and the replay sustain.
int ActorNode::run_transport_bench() {
  const std::size_t count = n_ * steps_per_batch_;
  for (std::size_t i = 0; i < count * static_cast<std::size_t>(obs_dim_); ++i) {
    batch_.obs().push_back(static_cast<float>(rng_.uniform(-1.0, 1.0)));
    batch_.next_obs().push_back(static_cast<float>(rng_.uniform(-1.0, 1.0)));
  }
  for (std::size_t i = 0; i < count * static_cast<std::size_t>(act_dim_); ++i)
    batch_.action().push_back(static_cast<float>(rng_.uniform(-1.0, 1.0)));
  batch_.reward().assign(count, -1.0f);
  batch_.done().assign(count, 0);
  batch_.count(static_cast<std::uint32_t>(count));
  batch_.episodes(0);
  wait_for_flow(false);
  const auto b0 = clock_type::now();
  std::uint64_t sent = 0;
  while (!done()) {
    wait_for_flow(false);
    if (done()) break;
    batch_.seq(seq_++);
    while (!stop_requested() && tx_.write(batch_) == dds::WriteResult::kTimeout) {
    }
    outbox_.sent(batch_);
    sent += count;
    env_steps_ = sent;
    maybe_stats();
  }
  const double secs = seconds_since(b0);
  std::printf("actor %u transport bench: %llu transitions in %llu batches of %zu, %.2f s: %.0f transitions/s, "
              "%.0f batches/s, %.1f MB/s, waiting for flow %.0f%%\n",
              opt_.actor_id, static_cast<unsigned long long>(sent), static_cast<unsigned long long>(seq_), count, secs,
              static_cast<double>(sent) / secs, static_cast<double>(seq_) / secs,
              static_cast<double>(sent) * (2.0 * obs_dim_ + act_dim_ + 2) * 4 / secs / 1e6, 100 * waited_s_ / secs);
  return 0;
}

}  // namespace skyforge::actor_node
