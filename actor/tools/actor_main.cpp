// skyforge_actor: one actor process of the distributed system. Flies distributed.envs_per_actor
// simulated quadrotors (sim::BatchEnv) with the newest policy it has received, the exploration
// noise and the current curriculum stage, and publishes what it sees:
//   transitions  -> skyforge/transitions (batches of envs x distributed.steps_per_batch)
//   episodes     -> skyforge/episodes (finished episodes, for the learner's curriculum)
//   ActorStats   -> skyforge/actor_stats (steps/s, returns, policy version, weights latency)
// It reads skyforge/policy_weights and skyforge/curriculum_stage (transient-local: a late
// joiner gets the current ones at once) and skyforge/replay_flow, and publishes a batch only
// while the replay accepts (learner within its backlog) and fewer than
// distributed.actor_window of its batches are in flight (and both the replay's transition reader
// and the learner's episode reader are matched: volatile samples written before would be lost). Weights are polled every environment
// step, also while waiting, so a new policy is applied within one step of its arrival.
// Weights and stages are taken only from the learner this actor bound to (PeerBinding: the
// first participant to send valid ones; another once that one is gone); any other writer's are
// ignored and counted (ActorStats.foreign_writers / foreign_messages).
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <deque>
#include <thread>

#include "skyforge/actor/policy.h"
#include "skyforge/replay/nstep.h"
#include "skyforge/common/config.h"
#include "skyforge/common/log.h"
#include "skyforge/common/peer_binding.h"
#include "skyforge/common/rng.h"
#include "skyforge/dds/bridge.h"
#include "skyforge/dds/dds.h"
#include "skyforge/dds/process.h"
#include "skyforge/dds/topics.h"
#include "skyforge/dds/validate.h"
#include "skyforge/idl/skyforgePubSubTypes.h"
#include "skyforge/sim/batch_env.h"

namespace {

namespace sd = skyforge::dds;
namespace msg = skyforge::msg;
using clock_type = std::chrono::steady_clock;
using ms = std::chrono::milliseconds;

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const auto i = static_cast<std::size_t>(std::min<double>(static_cast<double>(v.size() - 1), q * static_cast<double>(v.size())));
  return v[i];
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"skyforge_actor: a Skyforge actor process (simulated quadrotors, DDS)"};
  sd::ProcessOptions po;
  std::uint32_t actor_id = 0;
  double duration = 0.0;
  sd::add_process_options(app, po);
  app.add_option("--actor-id", actor_id, "This actor's id (0..255): its seed stream and DDS key")->check(CLI::Range(0, 255));
  bool bench_transport = false;
  app.add_flag("--bench-transport", bench_transport,
               "Benchmark: publish synthetic transition batches as fast as the replay's flow allows (with --duration)");
  app.add_option("--duration", duration, "Stop after this many seconds (0 = until SIGINT/SIGTERM)")->check(CLI::Range(0.0, 1e9));
  CLI11_PARSE(app, argc, argv);

  return sd::run_process("skyforge_actor", po, [&](const skyforge::config::Experiment& cfg) {
    const auto& dc = cfg.distributed();
    const std::size_t n = dc.envs_per_actor() > 0 ? dc.envs_per_actor()
                                                  : std::max<std::size_t>(1, cfg.trainer().num_envs() / dc.num_actors());
    const std::size_t steps_per_batch = dc.steps_per_batch();
    const std::uint64_t warmup = cfg.schedule().warmup_steps() / dc.num_actors();
    const std::uint32_t num_stages = static_cast<std::uint32_t>(cfg.curriculum().stage_size());

    skyforge::sim::BatchEnv env(cfg, n, skyforge::derive_seed(cfg.seed(), 1000 + actor_id));
    env.set_stage(static_cast<int>(cfg.curriculum().start_stage()));
    env.reset_all();
    const int obs_dim = env.obs_dim();
    const int act_dim = skyforge::sim::kActionDim;
    skyforge::actor::ExplorationNoise noise(skyforge::actor::resolve_exploration(cfg.agent()), n, act_dim,
                                            env.model().dt());
    skyforge::Rng rng(skyforge::derive_seed(cfg.seed(), 2000 + actor_id));
    skyforge::actor::Policy policy;
    bool have_policy = false;
    std::uint64_t policy_version = 0;

    const std::string name = "skyforge_actor_" + std::to_string(actor_id);
    sd::Participant participant(po.domain_options(name));
    sd::TopicWriter<msg::TransitionBatch> tx(participant);
    sd::TopicWriter<msg::EpisodeBatch> ep_writer(participant);
    sd::TopicWriter<msg::ActorStats> stats_writer(participant);
    sd::TopicReader<msg::PolicyWeights> weights(participant);
    sd::TopicReader<msg::CurriculumStage> stages(participant);
    sd::TopicReader<msg::ReplayFlow> flows(participant);
    spdlog::info("actor {} on domain {}: {} envs x {} steps per batch, stage {}, QoS {} ({})", actor_id, po.domain, n,
                 steps_per_batch, cfg.curriculum().stage(env.stage()).name(), po.qos_file, po.profile);

    sd::TopicReader<msg::LearnerStats> learner_stats(participant);
    sd::RejectLog bad_weights("weights"), bad_stage("curriculum stage"), bad_flow("replay flow");
    sd::RejectLog foreign_log("message of a foreign participant");
    skyforge::PeerBinding learner_binding;
    skyforge::PeerId from{};
    // Admits a valid weights or stage message from `from` (false: a foreign participant's).
    auto from_learner = [&](const char* what) {
      const auto& peer = learner_binding.peer();
      const bool present = learner_binding.bound() && (weights.has_writer_from(peer) || stages.has_writer_from(peer) ||
                                                       learner_stats.has_writer_from(peer));
      switch (learner_binding.admit(from, present)) {
        case skyforge::PeerBinding::Verdict::kAccept: return true;
        case skyforge::PeerBinding::Verdict::kBound:
          spdlog::info("actor {}: bound to learner participant {}", actor_id, skyforge::to_string(from));
          return true;
        case skyforge::PeerBinding::Verdict::kRebound:
          spdlog::warn("actor {}: the learner it was bound to is gone; bound to participant {}", actor_id,
                       skyforge::to_string(from));
          return true;
        case skyforge::PeerBinding::Verdict::kForeign:
          foreign_log.reject(std::string(what) + " from participant " + skyforge::to_string(from) +
                             ", not the bound learner " + skyforge::to_string(peer));
          return false;
      }
      return false;
    };
    std::uint64_t weights_received = 0, learner_instance = 0;
    // Learner liveness: its LearnerStats (every stats_period_s) and weights are its heartbeat.
    auto last_learner = clock_type::now();
    bool learner_lost = false, learner_seen = false;
    const bool pause_without_learner = dc.on_learner_loss() == skyforge::config::Distributed::PAUSE;
    msg::LearnerStats ls;
    auto learner_alive = [&] {
      while (learner_stats.take(ls, ms(0), &from))
        if (ls.schema_version() == msg::TYPES_VERSION && (!learner_binding.bound() || from == learner_binding.peer()))
          last_learner = clock_type::now();
      const bool alive = sd::seconds_since(last_learner) <= dc.liveness_timeout_s();
      if (!alive && !learner_lost)
        spdlog::warn("actor {}: no learner heard for {:.1f} s; {}", actor_id, sd::seconds_since(last_learner),
                     pause_without_learner ? "pausing until it is back" : "flying the last policy");
      if (alive && learner_lost) spdlog::info("actor {}: learner back", actor_id);
      learner_lost = !alive;
      return alive;
    };
    std::vector<double> latencies;  // ms, since the last stats message
    msg::PolicyWeights w;
    msg::CurriculumStage stage_msg;
    auto poll_weights = [&] {
      while (weights.take(w, ms(0), &from)) {
        if (auto why = sd::validate(w, static_cast<std::uint32_t>(obs_dim), static_cast<std::uint32_t>(act_dim))) {
          bad_weights.reject(*why);
          continue;
        }
        if (!from_learner("weights")) continue;
        // A lower version from the same learner is stale; a new learner instance (restarted from
        // its checkpoint, so usually with a lower version) is taken at once.
        if (have_policy && w.instance() == learner_instance && w.version() < policy_version) continue;
        if (have_policy && w.instance() != learner_instance)
          spdlog::info("actor {}: weights from a new learner instance (version {}, was flying {})", actor_id,
                       w.version(), policy_version);
        learner_instance = w.instance();
        last_learner = clock_type::now();
        sd::apply_weights(w, policy);
        const std::uint64_t now = sd::steady_now_ns();
        // The first message may be a transient-local one published long before we started.
        if (have_policy && now >= w.publish_time_ns())
          latencies.push_back(static_cast<double>(now - w.publish_time_ns()) * 1e-6);
        if (!have_policy) spdlog::info("actor {}: first policy, version {}", actor_id, w.version());
        have_policy = true;
        policy_version = w.version();
        ++weights_received;
      }
      bad_weights.count_undecodable(weights);
      bad_stage.count_undecodable(stages);
      while (stages.take(stage_msg, ms(0), &from)) {
        if (auto why = sd::validate(stage_msg, num_stages)) {
          bad_stage.reject(*why);
          continue;
        }
        if (!from_learner("curriculum stage")) continue;
        if (static_cast<int>(stage_msg.stage()) != env.stage()) {
          env.set_stage(static_cast<int>(stage_msg.stage()));
          spdlog::info("actor {}: stage {} ({})", actor_id, stage_msg.stage(), stage_msg.name());
        }
      }
    };

    // Flow control state from the replay.
    const std::uint64_t instance = sd::process_instance_id();
    bool accept = false, durable = false;
    std::uint64_t seq = 0;        // next transition batch
    std::int64_t acked_seq = -1;  // last of our batches the replay ingested
    std::int64_t last_sent = -1;  // last of our batches written to the current replay instance
    std::uint64_t replay_instance = 0, lost_in_flight = 0;
    // Nothing acknowledged is lost: every batch sent is kept until the replay reports it in a
    // snapshot on disk (durable_next), within distributed.actor_retain_transitions; after a replay
    // restart the ones it does not have are resent first (it drops any it has: same seq).
    std::deque<msg::TransitionBatch> retained, resend;
    std::uint64_t retained_transitions = 0, resent = 0, unprotected = 0;
    const std::uint64_t retain_limit = dc.actor_retain_transitions();
    auto last_flow = clock_type::now();
    bool flow_seen = false, warned_replay = false;
    msg::ReplayFlow flow;
    auto poll_flow = [&](ms timeout) {
      bool got = false;
      bad_flow.count_undecodable(flows);
      while (flows.take(flow, got ? ms(0) : timeout)) {
        got = true;
        if (auto why = sd::validate(flow)) {
          bad_flow.reject(*why);
          continue;
        }
        accept = flow.accept();
        durable = flow.durable();
        // Our entry: what the replay holds of this actor process, and what is on its disk.
        std::int64_t held = -1;
        std::uint64_t durable_next = 0;
        for (std::size_t i = 0; i < flow.actor_id().size(); ++i)
          if (flow.actor_id()[i] == actor_id && flow.actor_instance()[i] == instance) {
            held = static_cast<std::int64_t>(flow.last_seq()[i]);
            durable_next = flow.durable_next()[i];
          }
        if (flow.instance() != replay_instance) {
          // A (re)started replay. With snapshots, it holds every batch of ours below durable_next
          // (what its snapshot had): resend what we kept from there (any it holds already it
          // drops). Without, what was in flight to the old one is lost.
          if (replay_instance != 0) {
            resend.clear();
            for (const auto& k : retained)
              if (k.seq() >= durable_next) resend.push_back(k);
            if (durable) {
              spdlog::warn("actor {}: replay restarted; its snapshot holds our batches below {}, we sent up to {}: "
                           "resending {} kept batches", actor_id, durable_next, last_sent, resend.size());
            } else {
              const auto lost = static_cast<std::uint64_t>(std::max<std::int64_t>(0, last_sent - acked_seq));
              lost_in_flight += lost;
              spdlog::warn("actor {}: replay restarted; {} batches in flight to the old one are lost", actor_id, lost);
            }
          }
          replay_instance = flow.instance();
          acked_seq = held;
          last_sent = held;  // nothing in flight to the new instance
        }
        acked_seq = std::max(acked_seq, held);
        // Forget what its disk holds.
        while (!retained.empty() && retained.front().seq() < durable_next) {
          retained_transitions -= retained.front().count();
          retained.pop_front();
        }
        last_flow = clock_type::now();
        flow_seen = true;
        warned_replay = false;
      }
    };

    msg::TransitionBatch batch;
    batch.schema_version(msg::TYPES_VERSION);
    batch.actor_id(actor_id);
    batch.obs_dim(static_cast<std::uint32_t>(obs_dim));
    batch.action_dim(static_cast<std::uint32_t>(act_dim));
    batch.instance(instance);
    msg::EpisodeBatch episodes_msg;
    episodes_msg.actor_id(actor_id);
    episodes_msg.instance(instance);
    std::uint64_t ep_seq = 0, env_steps = 0, episodes = 0;
    std::deque<skyforge::sim::EpisodeSummary> recent;
    std::vector<skyforge::sim::EpisodeSummary> finished;
    std::vector<float> obs, actions(n * act_dim);
    skyforge::sim::BatchStep step;
    // One-step transitions become n-step ones here (agent.n_step), as in the single-process trainer.
    skyforge::replay::NStep nstep(n, obs_dim, act_dim, static_cast<int>(cfg.agent().n_step()), cfg.agent().gamma());
    skyforge::replay::TransitionRows rows;
    std::vector<std::uint8_t> ended_now(n);

    const auto t0 = clock_type::now();
    auto next_stats = t0, last_stats = t0;
    std::uint64_t steps_at_stats = 0;
    double waited_s = 0.0, waited_at_stats = 0.0;
    auto publish_stats = [&](clock_type::time_point now) {
      msg::ActorStats s;
      s.schema_version(msg::TYPES_VERSION);
      s.actor_id(actor_id);
      const double dt = std::max(1e-6, std::chrono::duration<double>(now - last_stats).count());
      s.steps_per_second(static_cast<double>(env_steps - steps_at_stats) / dt);
      s.env_steps(env_steps);
      s.episodes(episodes);
      double ret = 0, succ = 0;
      for (const auto& e : recent) {
        ret += e.episode_return;
        succ += e.end == skyforge::sim::EpisodeEnd::kSuccess;
      }
      s.mean_return(recent.empty() ? 0.0 : ret / static_cast<double>(recent.size()));
      s.success_rate(recent.empty() ? 0.0 : succ / static_cast<double>(recent.size()));
      s.policy_version(policy_version);
      s.stage(static_cast<std::uint32_t>(env.stage()));
      s.num_envs(static_cast<std::uint32_t>(n));
      s.weights_received(weights_received);
      s.weights_rejected(bad_weights.total());
      s.weights_latency_p50_ms(percentile(latencies, 0.5));
      s.weights_latency_p99_ms(percentile(latencies, 0.99));
      s.weights_latency_max_ms(latencies.empty() ? 0.0 : *std::max_element(latencies.begin(), latencies.end()));
      s.flow_wait_fraction((waited_s - waited_at_stats) / dt);
      s.uptime_s(std::chrono::duration<double>(now - t0).count());
      s.instance(instance);
      s.foreign_writers(learner_binding.foreign_writers());
      s.foreign_messages(learner_binding.foreign_messages());
      s.resent_batches(resent);
      s.retained_batches(retained.size());
      s.unprotected_batches(unprotected);
      stats_writer.write(s);
      latencies.clear();
      last_stats = now;
      steps_at_stats = env_steps;
      waited_at_stats = waited_s;
    };
    auto maybe_stats = [&] {
      const auto now = clock_type::now();
      if (now < next_stats) return;
      publish_stats(now);
      next_stats = now + std::chrono::duration_cast<clock_type::duration>(std::chrono::duration<double>(dc.stats_period_s()));
    };
    auto expired = [&] { return duration > 0 && sd::seconds_since(t0) >= duration; };
    // Waits for the replay's permission to publish: accepting, our window not full, and the
    // readers matched (the learner's episode reader too unless `need_learner` is false).
    auto wait_for_flow = [&](bool need_learner) {
      poll_flow(ms(0));
      // The learner must have been there once (its episode reader matched), so that the
      // first episodes reach the curriculum; after that, losing it means keep flying
      // (KEEP_FLYING) or waiting for it (PAUSE).
      auto learner_ok = [&] {
        if (!need_learner) return true;
        if (ep_writer.matched() > 0) learner_seen = true;
        const bool alive = learner_alive();  // logs losing and regaining it in either mode
        if (pause_without_learner) return alive && ep_writer.matched() > 0;
        return learner_seen;
      };
      auto can_publish = [&] {
        const bool learner = learner_ok();  // first: it also keeps the learner's liveness current
        return flow_seen && accept && tx.matched() > 0 && learner &&
               last_sent - acked_seq < static_cast<std::int64_t>(dc.actor_window());
      };
      while (!sd::stop_requested() && !expired() && !can_publish()) {
        const auto w0 = clock_type::now();
        poll_flow(ms(2));
        poll_weights();
        waited_s += sd::seconds_since(w0);
        if (!warned_replay && sd::seconds_since(last_flow) > dc.replay_timeout_s()) {
          spdlog::warn("actor {}: no flow from the replay server for {:.0f} s; holding transitions", actor_id,
                       sd::seconds_since(last_flow));
          warned_replay = true;
        }
        maybe_stats();
      }
    };

    if (bench_transport) {
      // Transport benchmark: the same publishing path (flow gate, writer) with synthetic valid
      // transitions and no simulation or policy, to measure what DDS and the replay sustain.
      const std::size_t count = n * steps_per_batch;
      for (std::size_t i = 0; i < count * obs_dim; ++i) {
        batch.obs().push_back(static_cast<float>(rng.uniform(-1.0, 1.0)));
        batch.next_obs().push_back(static_cast<float>(rng.uniform(-1.0, 1.0)));
      }
      for (std::size_t i = 0; i < count * act_dim; ++i) batch.action().push_back(static_cast<float>(rng.uniform(-1.0, 1.0)));
      batch.reward().assign(count, -1.0f);
      batch.done().assign(count, 0);
      batch.count(static_cast<std::uint32_t>(count));
      batch.episodes(0);
      wait_for_flow(false);
      const auto b0 = clock_type::now();
      std::uint64_t sent = 0;
      while (!sd::stop_requested() && !expired()) {
        wait_for_flow(false);
        if (sd::stop_requested() || expired()) break;
        batch.seq(seq++);
        while (!sd::stop_requested() && tx.write(batch) == sd::WriteResult::kTimeout) {
        }
        last_sent = static_cast<std::int64_t>(batch.seq());
        sent += count;
        env_steps = sent;
        maybe_stats();
      }
      const double secs = sd::seconds_since(b0);
      std::printf("actor %u transport bench: %llu transitions in %llu batches of %zu, %.2f s: %.0f transitions/s, "
                  "%.0f batches/s, %.1f MB/s, waiting for flow %.0f%%\n",
                  actor_id, static_cast<unsigned long long>(sent), static_cast<unsigned long long>(seq), count, secs,
                  static_cast<double>(sent) / secs, static_cast<double>(seq) / secs,
                  static_cast<double>(sent) * (2.0 * obs_dim + act_dim + 2) * 4 / secs / 1e6, 100 * waited_s / secs);
      return 0;
    }


    while (!sd::stop_requested() && !expired()) {
      // Collect one batch: steps_per_batch steps of every environment.
      rows.clear();
      finished.clear();
      std::uint32_t ended = 0;
      for (std::size_t s = 0; s < steps_per_batch && !sd::stop_requested(); ++s) {
        poll_weights();
        while (!have_policy && env_steps >= warmup && !sd::stop_requested() && !expired()) {
          // Past the random warm-up without a policy: wait for the learner's first weights.
          const auto w0 = clock_type::now();
          poll_weights();
          if (!have_policy) std::this_thread::sleep_for(ms(5));
          waited_s += sd::seconds_since(w0);
          maybe_stats();
        }
        if (!have_policy && env_steps >= warmup) break;
        obs.assign(env.observations().begin(), env.observations().end());
        if (!have_policy) {
          for (float& a : actions) a = static_cast<float>(rng.uniform(-1.0, 1.0));
        } else {
          policy.act(obs, n, actions);
          noise.apply(actions, rng);
        }
        env.step(actions, step);
        for (std::size_t i = 0; i < n; ++i) ended_now[i] = step.terminated[i] || step.truncated[i];
        nstep.add(obs, actions, step.reward, step.next_obs, step.terminated, ended_now, rows);
        for (const auto& e : step.finished) {
          noise.reset(e.env);
          recent.push_back(e);
          if (recent.size() > 100) recent.pop_front();
          finished.push_back(e);
        }
        ended += static_cast<std::uint32_t>(step.finished.size());
        episodes += step.finished.size();
        env_steps += n;
      }
      if (rows.count == 0) continue;
      batch.obs(rows.obs);
      batch.action(rows.action);
      batch.reward(rows.reward);
      batch.next_obs(rows.next_obs);
      batch.done().assign(rows.count, 0);
      for (std::size_t i = 0; i < rows.count; ++i) batch.done()[i] = rows.done[i] > 0.5f ? 1 : 0;

      // Batches a restarted replay does not have go first, through the same gate (the gate's
      // own flow poll may be what finds the restart, so this is checked after every opening).
      for (;;) {
        wait_for_flow(true);
        if (resend.empty() || sd::stop_requested() || expired()) break;
        const msg::TransitionBatch k = std::move(resend.front());
        resend.pop_front();
        while (!sd::stop_requested() && tx.write(k) == sd::WriteResult::kTimeout) poll_weights();
        last_sent = static_cast<std::int64_t>(k.seq());
        ++resent;
      }
      if (sd::stop_requested() || expired()) break;
      batch.seq(seq++);
      batch.policy_version(policy_version);
      batch.stage(static_cast<std::uint32_t>(env.stage()));
      batch.episodes(ended);
      batch.count(static_cast<std::uint32_t>(batch.reward().size()));
      while (!sd::stop_requested() && tx.write(batch) == sd::WriteResult::kTimeout) poll_weights();
      last_sent = static_cast<std::int64_t>(batch.seq());
      if (durable && retain_limit > 0) {
        retained.push_back(batch);
        retained_transitions += batch.count();
        while (retained_transitions > retain_limit) {
          retained_transitions -= retained.front().count();
          retained.pop_front();
          if (unprotected++ == 0)
            spdlog::warn("actor {}: more than {} transitions sent and not yet in a replay snapshot: the oldest are no "
                         "longer kept (distributed.actor_retain_transitions)", actor_id, retain_limit);
        }
      }
      if (!finished.empty()) {
        sd::fill_episodes(finished, episodes_msg);
        episodes_msg.seq(ep_seq++);
        episodes_msg.env_steps(env_steps);
        while (!sd::stop_requested() && ep_writer.write(episodes_msg) == sd::WriteResult::kTimeout) {
        }
      }
      maybe_stats();
    }
    publish_stats(clock_type::now());
    spdlog::info("actor {} stopping: {} env steps, {} episodes, {} batches ({} resent to a replay that restarted, {} "
                 "lost in flight to one, {} no longer kept before a snapshot had them), policy version {}, peak RSS "
                 "{:.1f} MiB",
                 actor_id, env_steps, episodes, seq, resent, lost_in_flight, unprotected, policy_version,
                 sd::peak_rss_mib());
    return 0;
  });
}
