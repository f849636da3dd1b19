// skyforge_replay: the replay server of the distributed system.
//
// Ingest (main thread): takes transition batches, validates every one (schema version,
// dimensions, sizes, finite and sane values), stores the good ones in the replay core, updates
// the running observation normaliser, and advances the update schedule (schedule.*, the same
// UpdateSchedule the single-process trainer runs) by the batch's steps and episode ends.
// Rejected batches are counted and logged rate-limited; nothing of them is stored.
//
// Flow (main thread, every distributed.flow_period_s): publishes ReplayFlow: whether actors may
// publish (the learner's backlog of scheduled-but-unserved updates is at most
// distributed.max_update_backlog) and the last seq ingested from each actor, which bounds what
// an actor may have in flight (distributed.actor_window). Back-pressure thus lives in the
// application, never in DDS reader queues (see docs/DDS.md on KEEP_ALL reader limits).
//
// Serve (second thread): answers the learner's SampleRequests with SampleBatches of at most the
// scheduled-but-unserved number of mini-batches, and applies PriorityUpdates. Both are taken
// only from the learner this replay bound to (PeerBinding: the first participant to send a
// valid request; another one once that one is gone); others are counted as foreign. A priority
// update names items by (replay instance, slot, generation): entries for another instance or
// an overwritten slot are ignored and counted (stale). If this thread fails, the process exits 1.
#include <spdlog/spdlog.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <deque>
#include <map>
#include <mutex>
#include <optional>
#include <filesystem>
#include <memory>
#include <thread>

#include "skyforge/common/checkpoint.h"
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
#include "skyforge/nn/mlp.h"
#include "skyforge/replay/flow_gate.h"
#include "skyforge/replay/replay.h"
#include "skyforge/replay/schedule.h"
#include "skyforge/replay/sequences.h"
#include "skyforge/sim/env.h"

namespace {

namespace sd = skyforge::dds;
namespace msg = skyforge::msg;
using clock_type = std::chrono::steady_clock;
using ms = std::chrono::milliseconds;

// What the ingest and serve threads share besides the (thread-safe) replay core.
struct Shared {
  std::mutex mu;
  std::condition_variable cv;
  skyforge::replay::UpdateSchedule schedule;
  skyforge::nn::RunningNormalizer normalizer;  // over every ingested observation (RUNNING mode)
  bool running_norm = false;
  std::vector<double> static_mean, static_std;  // the environment's (STATIC mode)
  std::uint64_t served = 0;                 // mini-batches sent
  std::uint64_t episodes = 0;
  std::uint64_t rejected_requests = 0, rejected_priorities = 0;
  std::uint64_t stale_priorities = 0, foreign_messages = 0;
  std::uint32_t foreign_writers = 0;
  std::atomic<bool> serve_failed{false};
  std::uint64_t learner_version = 0;        // from the latest request
  skyforge::replay::FlowGate gate;          // accept, learner liveness, the outage cap
  Shared(skyforge::replay::UpdateSchedule s, const skyforge::replay::FlowGate::Config& g)
      : schedule(std::move(s)), gate(g) {}
};

std::chrono::milliseconds to_ms(double seconds) {
  return std::chrono::milliseconds(std::max<long>(1, static_cast<long>(seconds * 1000.0)));
}

// Admits a valid learner message from `from` through `binding`; false (and logged, rate-limited)
// for a foreign participant's.
template <class R1, class R2>
bool from_learner(skyforge::PeerBinding& binding, const skyforge::PeerId& from, const R1& a, const R2& b,
                  sd::RejectLog& foreign_log, const char* what) {
  const bool present = binding.bound() && (a.has_writer_from(binding.peer()) || b.has_writer_from(binding.peer()));
  switch (binding.admit(from, present)) {
    case skyforge::PeerBinding::Verdict::kAccept: return true;
    case skyforge::PeerBinding::Verdict::kBound:
      spdlog::info("replay: bound to learner participant {}", skyforge::to_string(from));
      return true;
    case skyforge::PeerBinding::Verdict::kRebound:
      spdlog::warn("replay: the learner it was bound to is gone; bound to participant {}", skyforge::to_string(from));
      return true;
    case skyforge::PeerBinding::Verdict::kForeign:
      foreign_log.reject(std::string(what) + " from participant " + skyforge::to_string(from) +
                         ", not the bound learner " + skyforge::to_string(binding.peer()));
      return false;
  }
  return false;
}

void serve_loop(sd::Participant& participant, skyforge::replay::ReplayBuffer& buffer, Shared& sh,
                std::uint64_t seed, std::size_t max_pending, std::uint64_t instance) {
  sd::TopicReader<msg::SampleRequest> requests(participant);
  sd::TopicWriter<msg::SampleBatch> batches(participant);
  sd::TopicReader<msg::PriorityUpdate> priorities(participant);
  sd::RejectLog bad_requests("sample request"), bad_priorities("priority update");
  sd::RejectLog foreign_log("message of a foreign participant");
  skyforge::PeerBinding binding;
  skyforge::PeerId from{};
  std::uint64_t stale = 0;
  skyforge::Rng rng(seed);
  skyforge::replay::Batch batch;
  msg::SampleBatch out;
  msg::SampleRequest req;
  msg::PriorityUpdate pu;
  std::deque<msg::SampleRequest> pending;
  const std::uint32_t max_transitions = 1u << 22;
  while (!sd::stop_requested()) {
    while (priorities.take(pu, ms(0), &from)) {
      if (auto why = sd::validate(pu, buffer.config().capacity)) {
        bad_priorities.reject(*why);
        continue;
      }
      if (!from_learner(binding, from, requests, priorities, foreign_log, "priority update")) continue;
      if (pu.replay_instance() != instance)
        stale += pu.index().size();  // for the items of a replay before a restart
      else
        stale += buffer.update_priorities(pu.index(), pu.generation(), pu.priority());
    }
    bad_priorities.count_undecodable(priorities);
    bad_requests.count_undecodable(requests);
    while (requests.take(req, pending.empty() ? ms(20) : ms(0), &from)) {
      if (auto why = sd::validate(req, max_transitions)) {
        bad_requests.reject(*why);
        continue;
      }
      if (!from_learner(binding, from, requests, priorities, foreign_log, "sample request")) continue;
      // A learner re-sends requests that went unanswered (one written before this reader
      // matched it is lost): only the newest requests_in_flight are kept, so repeats add no
      // credit and the queue stays bounded.
      pending.push_back(req);
      while (pending.size() > max_pending) pending.pop_front();
      std::lock_guard<std::mutex> lock(sh.mu);
      sh.learner_version = std::max(sh.learner_version, req.learner_version());
      sh.gate.learner_heard(clock_type::now());
    }
    {
      std::lock_guard<std::mutex> lock(sh.mu);
      sh.rejected_requests = bad_requests.total();
      sh.rejected_priorities = bad_priorities.total();
      sh.stale_priorities = stale;
      sh.foreign_messages = binding.foreign_messages();
      sh.foreign_writers = binding.foreign_writers();
    }
    if (pending.empty()) continue;
    if (batches.matched() == 0) {  // the learner's reader is not there (yet): keep the requests
      std::this_thread::sleep_for(ms(5));
      continue;
    }
    // Serve the oldest request with what the schedule allows (at least one mini-batch).
    std::uint32_t k = 0;
    {
      std::unique_lock<std::mutex> lock(sh.mu);
      sh.cv.wait_for(lock, ms(20), [&] { return sh.schedule.scheduled() > sh.served; });
      // Updates owed while no learner was there are capped (FlowGate): a returning learner
      // resumes the data-to-update ratio instead of replaying the whole outage.
      sh.served = sh.gate.served_for_return(sh.schedule.scheduled(), sh.served);
      const std::uint64_t owed = sh.schedule.scheduled() > sh.served ? sh.schedule.scheduled() - sh.served : 0;
      k = static_cast<std::uint32_t>(std::min<std::uint64_t>(owed, pending.front().num_batches()));
      if (k == 0) {
        sh.gate.learner_heard(clock_type::now());  // its request waits for data: the learner is there
        continue;
      }
      sh.served += k;
      // What the learner normalises with: derived here, once per served batch.
      if (sh.running_norm) {
        out.norm_mean(std::vector<double>(sh.normalizer.mean().begin(), sh.normalizer.mean().end()));
        out.norm_std(sh.normalizer.stddev());
      } else {
        out.norm_mean(sh.static_mean);
        out.norm_std(sh.static_std);
      }
    }
    const msg::SampleRequest r = pending.front();
    pending.pop_front();
    const std::size_t n = static_cast<std::size_t>(k) * r.batch_size();
    if (buffer.sample(n, rng, batch, ms(1000)) != skyforge::replay::Status::kOk) {
      std::lock_guard<std::mutex> lock(sh.mu);
      sh.served -= k;  // not delivered: owed again
      pending.push_front(r);
      continue;
    }
    sd::fill_sample_batch(batch, k, r.batch_size(), out);
    out.request_id(r.request_id());
    out.replay_instance(instance);
    const auto st = buffer.stats();
    out.replay_size(st.size);
    out.inserted(st.inserted);
    while (!sd::stop_requested() && batches.write(out) == sd::WriteResult::kTimeout) {
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"skyforge_replay: the Skyforge replay server (DDS)"};
  sd::ProcessOptions po;
  double duration = 0.0;
  std::string snapshot_dir;
  bool fresh = false;
  sd::add_process_options(app, po);
  app.add_option("--snapshot-dir", snapshot_dir,
                 "Write snapshots of the replay (replay_<n>.ckpt, every distributed.replay_snapshot_period_s and at "
                 "exit) here, and reload the newest at start");
  app.add_flag("--fresh", fresh, "Start empty even if --snapshot-dir holds a snapshot");
  app.add_option("--duration", duration, "Stop after this many seconds (0 = until SIGINT/SIGTERM)")->check(CLI::Range(0.0, 1e9));
  CLI11_PARSE(app, argc, argv);

  return sd::run_process("skyforge_replay", po, [&](const skyforge::config::Experiment& cfg) {
    const auto& dc = cfg.distributed();

    const skyforge::sim::EnvModel model(cfg);
    const skyforge::replay::ReplayConfig rc = skyforge::replay::replay_config(cfg.replay(), model.obs_dim(), 3);
    skyforge::replay::ReplayBuffer buffer(rc);
    skyforge::replay::FlowGate::Config gate;
    gate.max_backlog = dc.max_update_backlog();
    gate.liveness_timeout_s = dc.liveness_timeout_s();
    gate.keep_flying = dc.on_learner_loss() == skyforge::config::Distributed::KEEP_FLYING;
    gate.outage_cap = 4 * dc.max_update_backlog();
    Shared sh(skyforge::replay::UpdateSchedule(cfg.schedule(), cfg.agent().batch_size(), rc.min_size_to_sample), gate);
    sh.running_norm = cfg.normalization().mode() == skyforge::config::Normalization::RUNNING;
    sh.static_mean.assign(model.norm_mean().begin(), model.norm_mean().end());
    sh.static_std.assign(model.norm_std().begin(), model.norm_std().end());
    sh.normalizer = skyforge::nn::RunningNormalizer(sh.static_mean, sh.static_std, cfg.normalization().prior_count());

    // Per actor: the batches stored (below `next` of its instance) and those a written snapshot
    // holds (durable; published in ReplayFlow so actors can forget them).
    skyforge::replay::ActorSequences seqs;
    using Positions = std::map<std::uint32_t, skyforge::replay::ActorSequences::Position>;
    std::mutex durable_mu;
    std::optional<Positions> newly_durable;  // set by the snapshot writer thread once a write is done
    std::uint64_t restored_rejected = 0;
    const double max_updates_per_transition = dc.max_updates_per_transition();

    // Snapshots: the newest valid one is reloaded; a corrupt one is reported and skipped.
    std::unique_ptr<skyforge::CheckpointRotation> snapshots;
    if (!snapshot_dir.empty()) {
      std::error_code ec;
      std::filesystem::create_directories(snapshot_dir, ec);
      if (ec) throw std::runtime_error("cannot create --snapshot-dir " + snapshot_dir + ": " + ec.message());
      snapshots = std::make_unique<skyforge::CheckpointRotation>(snapshot_dir, "replay_", 2);
      auto all = snapshots->list();
      for (auto it = all.rbegin(); it != all.rend() && !fresh; ++it) {
        skyforge::config::ReplaySnapshot snap;
        try {
          const auto t_load = clock_type::now();
          skyforge::read_checkpoint(it->second, "replay", snap);
          buffer.restore_state(snap.replay());
          sh.schedule.restore_state(snap.schedule());
          skyforge::load_normalizer(snap.normalizer(), sh.normalizer, "replay normalizer");
          sh.served = snap.served_updates();
          sh.episodes = snap.episodes();
          restored_rejected = snap.rejected();
          seqs.restore(snap.actors());
          spdlog::info("replay: reloaded {} ({} transitions, {} inserted in all, {} updates served) in {:.0f} ms",
                       it->second, buffer.size(), buffer.stats().inserted, sh.served,
                       1e3 * sd::seconds_since(t_load));
          break;
        } catch (const skyforge::CheckpointError& e) {
          spdlog::error("replay: cannot reload {}: {}", it->second, e.what());
          if (std::next(it) == all.rend())
            throw std::runtime_error("no usable snapshot in " + snapshot_dir + " (start with --fresh to discard them)");
        }
      }
    }

    const std::uint64_t instance = sd::process_instance_id();
    sd::Participant participant(po.domain_options("skyforge_replay"));
    sd::TopicReader<msg::TransitionBatch> reader(participant);
    sd::TopicWriter<msg::ReplayStats> stats_writer(participant);
    sd::TopicWriter<msg::ReplayFlow> flow_writer(participant);
    sd::TransitionLimits limits;
    limits.obs_dim = static_cast<std::uint32_t>(rc.obs_dim);
    limits.action_dim = static_cast<std::uint32_t>(rc.action_dim);
    spdlog::info("replay server on domain {}: capacity {}, obs {} action {}, schedule {}, QoS {} ({})", po.domain,
                 rc.capacity, rc.obs_dim, rc.action_dim, skyforge::config::Schedule::Mode_Name(cfg.schedule().mode()),
                 po.qos_file, po.profile);

    std::thread server([&] {
      try {
        serve_loop(participant, buffer, sh, skyforge::derive_seed(cfg.seed(), 400), dc.requests_in_flight(), instance);
      } catch (const std::exception& e) {
        spdlog::error("replay serve thread failed: {}; stopping (exit status 1)", e.what());
        sh.serve_failed = true;
        sd::stop_flag() = true;
      }
    });
    // If the ingest loop below throws, the serve thread is stopped and joined on the way out.
    struct StopAndJoin {
      std::thread& t;
      skyforge::replay::ReplayBuffer& b;
      ~StopAndJoin() {
        if (!t.joinable()) return;
        sd::stop_flag() = true;
        b.close();
        t.join();
      }
    } stop_server{server, buffer};

    const auto t0 = clock_type::now();
    auto next_stats = t0, last_stats = t0, next_flow = t0;
    std::uint32_t batches_since_flow = 0;
    const std::uint32_t flow_every_batches = std::max<std::uint32_t>(1, dc.actor_window() / 4);
    const auto flow_period = to_ms(dc.flow_period_s());
    const auto stats_period = to_ms(dc.stats_period_s());
    sd::RejectLog bad_batches("transition batch");
    // Everything rejected so far, this process and the snapshot it started from (sh.mu held).
    auto rejected_locked = [&] {
      return restored_rejected + bad_batches.total() + sh.rejected_requests + sh.rejected_priorities;
    };
    // Rates are over this process's life: the baselines start at what a snapshot restored.
    std::uint64_t inserted_at_stats = buffer.stats().inserted, sampled_at_stats = buffer.stats().sampled;
    std::uint64_t refused = 0, capped = 0;
    std::vector<float> done;
    std::vector<double> lags;  // per ingested batch, since the last stats message
    auto first_insert = t0, last_insert = t0;  // for the ingest rate
    std::uint64_t first_count = ~0ull;
    msg::TransitionBatch b;
    msg::ReplayFlow flow;
    flow.schema_version(msg::TYPES_VERSION);
    flow.instance(instance);
    // With KEEP_FLYING, a silent learner does not stop the actors: their transitions are stored
    // (the ring keeps the newest) and the owed updates are capped when it returns (FlowGate).
    auto accepting = [&] {
      std::lock_guard<std::mutex> lock(sh.mu);
      const auto d = sh.gate.decide(sh.schedule.scheduled(), sh.served, clock_type::now());
      if (d.changed)
        spdlog::warn("replay: {}", d.learner_absent ? "no sample request from a learner for a while: learner silent"
                                                    : "learner back");
      return std::pair<bool, std::uint64_t>{d.accept, d.backlog};
    };
    // Snapshot: the state is copied here (the ingest thread owns the schedule, normaliser and
    // sequence numbers; the buffer copy holds its lock briefly), serialised and written by a
    // background thread so ingestion continues; a period is skipped while one is being written.
    std::thread snapshot_writer;
    std::atomic<bool> snapshot_busy{false};
    // The snapshot and the actor positions it holds (durable once written).
    auto take_snapshot = [&] {
      auto snap = std::make_shared<skyforge::config::ReplaySnapshot>();
      snap->set_config(skyforge::to_text(cfg));
      *snap->mutable_replay() = buffer.save_state();
      {
        std::lock_guard<std::mutex> lock(sh.mu);
        *snap->mutable_schedule() = sh.schedule.save_state();
        *snap->mutable_normalizer() = skyforge::save_normalizer(sh.normalizer);
        snap->set_served_updates(sh.served);
        snap->set_episodes(sh.episodes);
        snap->set_rejected(rejected_locked());
      }
      auto positions = std::make_shared<Positions>(seqs.snapshot());
      seqs.save(*snap->mutable_actors(), *positions);
      return std::pair{snap, positions};
    };
    auto write_snapshot = [&](const std::pair<std::shared_ptr<skyforge::config::ReplaySnapshot>,
                                              std::shared_ptr<Positions>>& taken) {
      const auto& snap = taken.first;
      const auto t_w = clock_type::now();
      const std::string path = snapshots->path(snap->replay().inserted());
      skyforge::write_checkpoint(path, "replay", *snap);
      snapshots->prune();
      {
        std::lock_guard<std::mutex> lock(durable_mu);
        newly_durable = *taken.second;
      }
      spdlog::info("replay: snapshot {} ({} transitions) written in {:.0f} ms", path, snap->replay().size(),
                   1e3 * sd::seconds_since(t_w));
    };
    auto snapshot_async = [&] {
      if (!snapshots || snapshot_busy.exchange(true)) return;
      if (snapshot_writer.joinable()) snapshot_writer.join();
      auto taken = take_snapshot();
      snapshot_writer = std::thread([&, taken] {
        try {
          write_snapshot(taken);
        } catch (const std::exception& e) {
          spdlog::error("replay: snapshot failed: {}", e.what());
        }
        snapshot_busy = false;
      });
    };
    // Declared after everything the writer thread uses, so it is joined before they go, also
    // when the loop below throws (a joinable std::thread must not be destroyed).
    struct JoinOnExit {
      std::thread& t;
      ~JoinOnExit() {
        if (t.joinable()) t.join();
      }
    } join_snapshot_writer{snapshot_writer};
    const double snapshot_period = dc.replay_snapshot_period_s();
    auto next_snapshot = t0 + to_ms(snapshot_period);
    auto publish_flow = [&] {
      const auto [ok, backlog] = accepting();
      flow.accept(ok);
      flow.backlog_updates(backlog);
      flow.inserted(buffer.stats().inserted);
      {
        std::lock_guard<std::mutex> lock(durable_mu);
        if (newly_durable) seqs.mark_durable(*newly_durable);
        newly_durable.reset();
      }
      flow.actor_id().clear();
      flow.last_seq().clear();
      flow.actor_instance().clear();
      flow.durable_next().clear();
      flow.durable(snapshots != nullptr);
      for (const auto& [a, pos] : seqs.positions()) {
        if (pos.next == 0) continue;
        flow.actor_id().push_back(a);
        flow.last_seq().push_back(skyforge::replay::ActorSequences::highest(pos));
        flow.actor_instance().push_back(pos.instance);
        flow.durable_next().push_back(seqs.durable_next(a, pos.instance));
      }
      flow_writer.write(flow);
    };
    auto publish_stats = [&](clock_type::time_point now) {
      const auto st = buffer.stats();
      const double dt = std::max(1e-6, std::chrono::duration<double>(now - last_stats).count());
      last_stats = now;
      msg::ReplayStats s;
      s.schema_version(msg::TYPES_VERSION);
      s.size(st.size);
      s.inserted(st.inserted);
      s.sampled(st.sampled);
      s.insert_rate(static_cast<double>(st.inserted - inserted_at_stats) / dt);
      s.sample_rate(static_cast<double>(st.sampled - sampled_at_stats) / dt);
      s.insert_waits(st.insert_waits);
      s.sample_waits(st.sample_waits);
      {
        std::lock_guard<std::mutex> lock(sh.mu);
        s.rejected(rejected_locked());
        s.episodes(sh.episodes);
        s.updates_scheduled(sh.schedule.scheduled());
        s.updates_served(sh.served);
        s.stale_priorities(sh.stale_priorities);
        s.foreign_messages(sh.foreign_messages);
        s.foreign_writers(sh.foreign_writers);
      }
      s.refused(refused);
      s.capped_batches(capped);
      s.accepting(accepting().first);
      if (!lags.empty()) {
        std::sort(lags.begin(), lags.end());
        double sum = 0;
        for (double l : lags) sum += l;
        s.policy_lag_mean(sum / static_cast<double>(lags.size()));
        s.policy_lag_p50(lags[lags.size() / 2]);
        s.policy_lag_p99(lags[std::min(lags.size() - 1, lags.size() * 99 / 100)]);
        s.policy_lag_max(lags.back());
        lags.clear();
      }
      s.actors(static_cast<std::uint32_t>(seqs.positions().size()));
      s.duplicate_batches(seqs.duplicates());
      s.lost_batches(seqs.lost());
      s.uptime_s(std::chrono::duration<double>(now - t0).count());
      stats_writer.write(s);
      inserted_at_stats = st.inserted;
      sampled_at_stats = st.sampled;
    };
    while (!sd::stop_requested()) {
      const auto now = clock_type::now();
      if (duration > 0 && std::chrono::duration<double>(now - t0).count() >= duration) break;
      if (now >= next_stats) {
        publish_stats(now);
        next_stats = now + stats_period;
      }
      if (snapshots && snapshot_period > 0 && now >= next_snapshot) {
        snapshot_async();
        next_snapshot = now + to_ms(snapshot_period);
      }
      // Flow goes out every flow period, and sooner once a quarter of an actor window has been
      // ingested since the last one, so that small batches do not wait for the period.
      if (now >= next_flow || batches_since_flow >= flow_every_batches) {
        publish_flow();
        next_flow = now + flow_period;
        batches_since_flow = 0;
      }
      const bool got = reader.take(b, flow_period);
      bad_batches.count_undecodable(reader);
      if (!got) continue;
      if (const auto why = sd::validate(b, limits)) {
        bad_batches.reject(*why + " (actor " + std::to_string(b.actor_id()) + ", seq " + std::to_string(b.seq()) + ")");
        continue;
      }
      // A batch resent after a restart that is stored already: dropped (counted).
      if (seqs.check(b.actor_id(), b.instance(), b.seq()) == skyforge::replay::ActorSequences::Verdict::kDuplicate)
        continue;
      done.resize(b.count());
      for (std::size_t i = 0; i < done.size(); ++i) done[i] = static_cast<float>(b.done()[i]);
      // Inserts never wait here: actors are throttled through ReplayFlow instead (a blocked
      // ingest thread would only move the queue into DDS). An explicit replay.samples_per_insert
      // limit still applies to the learner's side.
      if (buffer.insert(b.count(), b.obs(), b.action(), b.reward(), b.next_obs(), done, ms(0)) !=
          skyforge::replay::Status::kOk) {
        // Flow control, not bad input: counted apart from the rejects.
        if (refused++ == 0)
          spdlog::warn("replay: a batch refused by the samples-per-insert limiter (replay.error_buffer too small?)");
        continue;
      }
      seqs.stored(b.actor_id(), b.instance(), b.seq());
      ++batches_since_flow;
      last_insert = clock_type::now();
      if (first_count == ~0ull) {
        first_insert = last_insert;
        first_count = b.count();
      }
      {
        std::lock_guard<std::mutex> lock(sh.mu);
        // Transitions = environment steps (with agent.n_step > 1, n - 1 fewer per truncated
        // episode: the steps that could not bootstrap n steps ahead are not sent).
        const std::size_t steps = b.count();
        const auto cap = static_cast<std::uint64_t>(max_updates_per_transition * static_cast<double>(steps));
        if (sh.schedule.would_add(steps, b.episodes(), buffer.size()) > cap) {
          if (capped++ == 0)
            spdlog::warn("replay: a batch of {} transitions from actor {} claims {} ended episodes: its updates are "
                         "capped at {} (distributed.max_updates_per_transition)",
                         steps, b.actor_id(), b.episodes(), cap);
        }
        sh.schedule.on_experience(steps, b.episodes(), buffer.size(), cap);
        sh.episodes += b.episodes();
        if (sh.learner_version > 0)
          lags.push_back(static_cast<double>(sh.learner_version) - static_cast<double>(b.policy_version()));
        if (sh.running_norm && !sh.normalizer.frozen(cfg.normalization().freeze_after()))
          sh.normalizer.update(b.obs(), b.count());
      }
      sh.cv.notify_all();
    }
    sd::stop_flag() = true;
    buffer.close();
    server.join();
    if (snapshot_writer.joinable()) snapshot_writer.join();
    if (snapshots) write_snapshot(take_snapshot());  // a clean stop loses nothing
    publish_stats(clock_type::now());
    const auto st = buffer.stats();
    const double ingest_s = std::chrono::duration<double>(last_insert - first_insert).count();
    const double row_bytes = (2.0 * rc.obs_dim + rc.action_dim + 2) * sizeof(float);
    spdlog::info("replay server stopping: {} transitions stored, {} sampled, {} batches rejected, {} refused by "
                 "the limiter, {} capped; ingest {:.0f} "
                 "transitions/s over {:.1f} s; storage {:.1f} MiB for {} slots ({} B each), peak RSS {:.1f} MiB",
                 st.inserted, st.sampled, bad_batches.total(), refused, capped,
                 ingest_s > 0 ? static_cast<double>(st.inserted - first_count) / ingest_s : 0.0, ingest_s,
                 row_bytes * static_cast<double>(rc.capacity) / (1 << 20), rc.capacity, row_bytes, sd::peak_rss_mib());
    return sh.serve_failed ? 1 : 0;
  });
}
