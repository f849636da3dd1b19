#include "replay_node.h"

#include <google/protobuf/text_format.h>
#include <spdlog/spdlog.h>

#include <malloc.h>

#include <algorithm>
#include <filesystem>
#include <stdexcept>

#include "skyforge/common/stats.h"
#include "skyforge/common/config.h"
#include "skyforge/replay/snapshot_file.h"
#include "skyforge/replay/wire.h"
#include "skyforge/sim/env.h"

namespace skyforge::replay_node {
namespace {

using ms = std::chrono::milliseconds;

ms to_ms(double seconds) { return ms(std::max<long>(1, static_cast<long>(seconds * 1000.0))); }

replay::FlowGate::Config gate_config(const config::Distributed& dc) {
  replay::FlowGate::Config g;
  g.limits.max_backlog = dc.max_update_backlog();
  g.liveness_timeout_s = dc.liveness_timeout_s();
  g.keep_flying = dc.on_learner_loss() == config::Distributed::KEEP_FLYING;
  g.outage_backlog = dc.outage_update_backlog();
  g.forgive_beyond = g.outage_backlog == 0 ? 4 * dc.max_update_backlog() : 0;
  return g;
}

// A snapshot holds transitions, priorities and a schedule that mean something only under the
// config that wrote them (capacity, n-step, batch size, updates per step...): the same rule as
// the learner's --resume. Snapshots written before the config was recorded carry none.
void check_snapshot_config(const config::ReplaySnapshot& snap, const config::Experiment& now,
                           const std::string& path) {
  if (!snap.has_config()) {
    spdlog::warn("replay: {} records no config; reloading it unchecked", path);
    return;
  }
  config::Experiment saved;
  if (!google::protobuf::TextFormat::ParseFromString(snap.config(), &saved))
    throw CheckpointError(path + ": its config does not parse");
  try {
    check_resume_config(saved, now);
  } catch (const ConfigMismatch& e) {
    throw ConfigMismatch(path + ": " + e.what() + " (or start the replay with --fresh to discard its snapshots)");
  }
}

replay::ReplayConfig replay_config_of(const config::Experiment& cfg) {
  return replay::replay_config(cfg.replay(), sim::EnvModel(cfg).obs_dim(), sim::kActionDim);
}

}  // namespace

// ------------------------------------------------------------------------------ SampleServer

SampleServer::SampleServer(dds::Participant& p, replay::ReplayBuffer& buffer, Shared& sh, std::uint64_t seed,
                           std::size_t max_pending, std::uint64_t instance)
    : requests_(p), batches_(p), priorities_(p), buffer_(buffer), sh_(sh), instance_(instance), rng_(seed),
      pending_(max_pending), max_pending_(max_pending) {}

bool SampleServer::from_learner(const PeerId& from, const char* what) {
  const auto& peer = binding_.peer();
  const bool present = binding_.bound() && (requests_.has_writer_from(peer) || priorities_.has_writer_from(peer));
  return dds::admit_from_learner(binding_, from, present, foreign_log_, "replay", what);
}

void SampleServer::apply_priorities() {
  msg::PriorityUpdate pu;
  PeerId from{};
  while (priorities_.take(pu, ms(0), &from)) {
    if (auto why = dds::validate(pu, buffer_.config().capacity)) {
      bad_priorities_.reject(*why);
      continue;
    }
    if (!from_learner(from, "priority update")) continue;
    if (pu.replay_instance() != instance_)
      stale_ += pu.index().size();  // for the items of a replay before a restart
    else
      stale_ += buffer_.update_priorities(pu.index(), pu.generation(), pu.priority());
  }
  bad_priorities_.count_undecodable(priorities_);
}

void SampleServer::take_requests() {
  constexpr std::uint32_t kMaxTransitions = 1u << 22;
  msg::SampleRequest req;
  PeerId from{};
  bad_requests_.count_undecodable(requests_);
  while (requests_.take(req, pending_.empty() ? ms(20) : ms(0), &from)) {
    if (auto why = dds::validate(req, kMaxTransitions)) {
      bad_requests_.reject(*why);
      continue;
    }
    if (!from_learner(from, "sample request")) continue;
    pending_.push(req);  // the newest requests_in_flight are kept (RequestQueue)
    std::lock_guard<std::mutex> lock(sh_.mu);
    const std::uint64_t served = sh_.served;
    // (Twice the credit: re-sent requests can be answered as well as the ones they repeat.)
    sh_.served = replay::served_for_learner(served, sh_.forgiven, req.learner_updates(),
                                            2 * max_pending_ * req.num_batches());
    if (sh_.served < served) {
      sh_.reowed += served - sh_.served;
      spdlog::info("replay: the learner reports {} updates, {} served: {} owed again (it resumed from a checkpoint)",
                   req.learner_updates(), served, served - sh_.served);
    }
    sh_.learner_version = req.learner_version();  // a resumed learner's may be lower
    sh_.gate.learner_heard(clock_type::now());
  }
}

void SampleServer::publish_counters() {
  std::lock_guard<std::mutex> lock(sh_.mu);
  sh_.rejected_requests = bad_requests_.total();
  sh_.rejected_priorities = bad_priorities_.total();
  sh_.stale_priorities = stale_;
  sh_.foreign_messages = binding_.foreign_messages();
  sh_.foreign_writers = binding_.foreign_writers();
}

std::uint32_t SampleServer::claim_batches() {
  std::unique_lock<std::mutex> lock(sh_.mu);
  sh_.cv.wait_for(lock, ms(20), [&] { return sh_.schedule.scheduled() > sh_.served; });
  // Updates owed while no learner was there are capped (FlowGate): a returning learner resumes
  // the data-to-update ratio instead of replaying the whole outage.
  const std::uint64_t before = sh_.served;
  sh_.served = sh_.gate.served_for_return(sh_.schedule.scheduled(), sh_.served);
  sh_.forgiven += sh_.served - before;
  const std::uint32_t k = Requests::claim(sh_.schedule.scheduled(), sh_.served, pending_.front().num_batches());
  if (k == 0) {
    sh_.gate.learner_heard(clock_type::now());  // its request waits for data: the learner is there
    return 0;
  }
  sh_.served += k;
  // What the learner normalises with: derived here, once per served batch.
  if (sh_.running_norm) {
    out_.norm_mean(std::vector<double>(sh_.normalizer.mean().begin(), sh_.normalizer.mean().end()));
    out_.norm_std(sh_.normalizer.stddev());
  } else {
    out_.norm_mean(sh_.static_mean);
    out_.norm_std(sh_.static_std);
  }
  return k;
}

// Serves the oldest request with what the schedule allows (at least one mini-batch).
void SampleServer::serve_oldest() {
  const std::uint32_t k = claim_batches();
  if (k == 0) return;
  const msg::SampleRequest r = pending_.pop();
  const std::size_t n = static_cast<std::size_t>(k) * r.batch_size();
  if (buffer_.sample(n, rng_, batch_, ms(1000)) != replay::Status::kOk) {
    std::lock_guard<std::mutex> lock(sh_.mu);
    sh_.served -= k;  // not delivered: owed again
    pending_.requeue(r);
    return;
  }
  replay::fill_sample_batch(batch_, k, r.batch_size(), out_);
  out_.request_id(r.request_id());
  out_.replay_instance(instance_);
  const auto st = buffer_.stats();
  out_.replay_size(st.size);
  out_.inserted(st.inserted);
  while (!stop_requested() && batches_.write(out_) == dds::WriteResult::kTimeout) {
  }
}

void SampleServer::run() {
  while (!stop_requested()) {
    apply_priorities();
    take_requests();
    publish_counters();
    if (pending_.empty()) continue;
    if (batches_.matched() == 0) {  // the learner's reader is not there (yet): keep the requests
      std::this_thread::sleep_for(ms(5));
      continue;
    }
    serve_oldest();
  }
}

// -------------------------------------------------------------------------------- ReplayNode

ReplayNode::ReplayNode(const config::Experiment& cfg, const dds::ProcessOptions& po, const Options& opt)
    : cfg_(cfg),
      dc_(cfg.distributed()),
      po_(po),
      opt_(opt),
      rc_(replay_config_of(cfg)),
      instance_(process_instance_id()),
      buffer_(rc_),
      sh_(replay::UpdateSchedule(cfg.schedule(), cfg.agent().batch_size(), rc_.min_size_to_sample), gate_config(dc_)),
      snapshots_(open_snapshots()),
      participant_(po.domain_options("skyforge_replay")),
      reader_(participant_),
      stats_writer_(participant_),
      flow_writer_(participant_) {
  // Snapshots allocate and free buffer-sized blocks (the state copy, its serialised form).
  // glibc raises its mmap threshold to the size of a freed mmapped block, so later blocks of
  // that size come from the heap and stay resident after free: the resident size stepped up by
  // 3-7 MB at each of the first snapshots (20k transitions; soak_many_actors). A fixed threshold
  // keeps blocks of 1 MiB and more in mmap, returned to the system when freed.
  ::mallopt(M_MMAP_THRESHOLD, 1 << 20);
  limits_.obs_dim = static_cast<std::uint32_t>(rc_.obs_dim);
  limits_.action_dim = static_cast<std::uint32_t>(rc_.action_dim);
  flow_.schema_version(msg::TYPES_VERSION);
  flow_.instance(instance_);
  // Rates are over this process's life: the baselines start at what a snapshot restored.
  inserted_at_stats_ = buffer_.stats().inserted;
  sampled_at_stats_ = buffer_.stats().sampled;
  spdlog::info("replay server on domain {}: capacity {}, obs {} action {}, schedule {}, QoS {} ({})", po.domain,
               rc_.capacity, rc_.obs_dim, rc_.action_dim, config::Schedule::Mode_Name(cfg.schedule().mode()),
               po.qos_file, po.profile);
}

ReplayNode::~ReplayNode() { stop_threads(); }

std::unique_ptr<CheckpointRotation> ReplayNode::open_snapshots() {
  // (Runs in the member initialisers: sh_'s normaliser setup belongs here, before a restore.)
  const sim::EnvModel model(cfg_);
  sh_.running_norm = cfg_.normalization().mode() == config::Normalization::RUNNING;
  sh_.static_mean.assign(model.norm_mean().begin(), model.norm_mean().end());
  sh_.static_std.assign(model.norm_std().begin(), model.norm_std().end());
  sh_.normalizer = nn::RunningNormalizer(sh_.static_mean, sh_.static_std, cfg_.normalization().prior_count());
  if (opt_.snapshot_dir.empty()) return nullptr;
  std::error_code ec;
  std::filesystem::create_directories(opt_.snapshot_dir, ec);
  if (ec) throw std::runtime_error("cannot create --snapshot-dir " + opt_.snapshot_dir + ": " + ec.message());
  auto rotation = std::make_unique<CheckpointRotation>(opt_.snapshot_dir, "replay_", 2);
  // The newest valid one is reloaded; a corrupt one is reported and the previous one tried.
  const auto all = rotation->list();
  for (auto it = all.rbegin(); it != all.rend() && !opt_.fresh; ++it) {
    config::ReplaySnapshot snap;
    try {
      const auto t_load = clock_type::now();
      snap = replay::read_snapshot_file(it->second, buffer_, [&](const config::ReplaySnapshot& got) {
        check_snapshot_config(got, cfg_, it->second);
      });
      sh_.schedule.restore_state(snap.schedule());
      load_normalizer(snap.normalizer(), sh_.normalizer, "replay normalizer");
      sh_.served = snap.served_updates();
      sh_.forgiven = snap.forgiven_updates();
      sh_.episodes = snap.episodes();
      restored_rejected_ = snap.rejected();
      seqs_.restore(snap.actors());
      spdlog::info("replay: reloaded {} ({} transitions, {} inserted in all, {} updates served) in {:.0f} ms",
                   it->second, buffer_.size(), buffer_.stats().inserted, sh_.served, 1e3 * seconds_since(t_load));
      break;
    } catch (const ConfigMismatch&) {
      throw;  // every older snapshot has the same config: not a corruption to step over
    } catch (const CheckpointError& e) {
      spdlog::error("replay: cannot reload {}: {}", it->second, e.what());
      if (std::next(it) == all.rend())
        throw std::runtime_error("no usable snapshot in " + opt_.snapshot_dir + " (start with --fresh to discard them)");
    }
  }
  return rotation;
}

void ReplayNode::start_server() {
  server_ = std::thread([this] {
    try {
      SampleServer(participant_, buffer_, sh_, derive_seed(cfg_.seed(), 400), dc_.requests_in_flight(), instance_)
          .run();
    } catch (const std::exception& e) {
      spdlog::error("replay serve thread failed: {}; stopping (exit status 1)", e.what());
      sh_.serve_failed = true;
      stop_flag() = true;
    }
  });
}

void ReplayNode::stop_threads() {
  stop_flag() = true;
  buffer_.close();
  if (server_.joinable()) server_.join();
  {
    std::lock_guard<std::mutex> lock(writer_mu_);
    writer_stop_ = true;
  }
  writer_cv_.notify_all();
  if (snapshot_writer_.joinable()) snapshot_writer_.join();  // after writing what was pending
}

// Everything rejected so far, this process and the snapshot it started from (sh_.mu held).
std::uint64_t ReplayNode::rejected_locked() const {
  return restored_rejected_ + bad_batches_.total() + sh_.rejected_requests + sh_.rejected_priorities;
}

std::pair<bool, std::uint64_t> ReplayNode::accepting() {
  // With KEEP_FLYING, a silent learner does not stop the actors: their transitions are stored
  // (the ring keeps the newest) and the owed updates are capped when it returns (FlowGate).
  std::lock_guard<std::mutex> lock(sh_.mu);
  const auto d = sh_.gate.decide(sh_.schedule.scheduled(), sh_.served, clock_type::now());
  if (d.changed)
    spdlog::warn("replay: {}", d.learner_absent ? "no sample request from a learner for a while: learner silent"
                                                : "learner back");
  return {d.accept, d.backlog};
}

// The state is copied here (the ingest thread owns the schedule, normaliser and sequence
// numbers; the buffer copy holds its lock briefly), with the actor positions it holds.
// The snapshot's moment, taken on the ingest thread: everything but the transitions (the
// buffer's header, schedule, normaliser, counters) and the actor positions that say which
// batches it holds. The transitions are streamed from the live buffer afterwards.
ReplayNode::Snapshot ReplayNode::take_snapshot() {
  auto snap = std::make_shared<config::ReplaySnapshot>();
  snap->set_config(to_text(cfg_));
  *snap->mutable_replay() = buffer_.save_header();
  {
    std::lock_guard<std::mutex> lock(sh_.mu);
    *snap->mutable_schedule() = sh_.schedule.save_state();
    *snap->mutable_normalizer() = save_normalizer(sh_.normalizer);
    snap->set_served_updates(sh_.served);
    snap->set_forgiven_updates(sh_.forgiven);
    snap->set_episodes(sh_.episodes);
    snap->set_rejected(rejected_locked());
  }
  auto positions = std::make_shared<Positions>(seqs_.snapshot());
  seqs_.save(*snap->mutable_actors(), *positions);
  return {snap, positions};
}

// Streams the snapshot to disk (replay/snapshot_file.h): the small fields, then the buffer's header
// and its transitions as ReplayChunks of kSnapshotChunkSlots slots, each copied under the
// buffer's lock and written before the next is copied. Peak memory: the buffer plus one chunk.
void ReplayNode::write_snapshot(const Snapshot& s) {
  const auto t_w = clock_type::now();
  const std::uint64_t n = s.first->replay().size();
  const std::string path = snapshots_->path(s.first->replay().inserted());
  replay::write_snapshot_file(path, *s.first, buffer_);
  snapshots_->prune();
  {
    std::lock_guard<std::mutex> lock(durable_mu_);
    newly_durable_ = *s.second;
  }
  spdlog::info("replay: snapshot {} ({} transitions) written in {:.0f} ms", path, n, 1e3 * seconds_since(t_w));
}

// Serialised and written by the writer thread so ingestion continues; a period is skipped while
// one is being written. One long-lived writer thread: a thread per snapshot can land in another
// malloc arena each time, each keeping its freed buffer copies mapped (the resident size stepped
// up by ~7-10 MB per new arena at 20k transitions; soak_many_actors).
void ReplayNode::snapshot_async() {
  if (!snapshots_ || snapshot_busy_.exchange(true)) return;
  auto taken = take_snapshot();
  {
    std::lock_guard<std::mutex> lock(writer_mu_);
    writer_pending_ = std::move(taken);
  }
  writer_cv_.notify_one();
}

void ReplayNode::writer_loop() {
  for (;;) {
    Snapshot s;
    {
      std::unique_lock<std::mutex> lock(writer_mu_);
      writer_cv_.wait(lock, [&] { return writer_stop_ || writer_pending_.has_value(); });
      if (!writer_pending_) return;  // stopping, nothing left to write
      s = std::move(*writer_pending_);
      writer_pending_.reset();
    }
    try {
      write_snapshot(s);
    } catch (const std::exception& e) {
      spdlog::error("replay: snapshot failed: {}", e.what());
    }
    snapshot_busy_ = false;
  }
}

void ReplayNode::publish_flow() {
  const auto [ok, backlog] = accepting();
  flow_.accept(ok);
  flow_.backlog_updates(backlog);
  flow_.inserted(buffer_.stats().inserted);
  {
    std::lock_guard<std::mutex> lock(durable_mu_);
    if (newly_durable_) seqs_.mark_durable(*newly_durable_);
    newly_durable_.reset();
  }
  flow_.actor_id().clear();
  flow_.last_seq().clear();
  flow_.actor_instance().clear();
  flow_.durable_next().clear();
  flow_.durable(snapshots_ != nullptr);
  for (const auto& [a, pos] : seqs_.positions()) {
    if (pos.next == 0) continue;
    flow_.actor_id().push_back(a);
    flow_.last_seq().push_back(replay::ActorSequences::highest(pos));
    flow_.actor_instance().push_back(pos.instance);
    flow_.durable_next().push_back(seqs_.durable_next(a, pos.instance));
  }
  flow_writer_.write(flow_);
}

void ReplayNode::publish_stats(clock_type::time_point now) {
  const auto st = buffer_.stats();
  const double dt = std::max(1e-6, std::chrono::duration<double>(now - last_stats_).count());
  last_stats_ = now;
  msg::ReplayStats s;
  s.schema_version(msg::TYPES_VERSION);
  s.size(st.size);
  s.inserted(st.inserted);
  s.sampled(st.sampled);
  s.insert_rate(static_cast<double>(st.inserted - inserted_at_stats_) / dt);
  s.sample_rate(static_cast<double>(st.sampled - sampled_at_stats_) / dt);
  s.insert_waits(st.insert_waits);
  s.sample_waits(st.sample_waits);
  {
    std::lock_guard<std::mutex> lock(sh_.mu);
    s.rejected(rejected_locked());
    s.episodes(sh_.episodes);
    s.updates_scheduled(sh_.schedule.scheduled());
    s.updates_served(sh_.served);
    s.stale_priorities(sh_.stale_priorities);
    s.foreign_messages(sh_.foreign_messages);
    s.foreign_writers(sh_.foreign_writers);
  }
  s.refused(refused_);
  s.capped_batches(capped_);
  s.duplicate_batches(seqs_.duplicates());
  s.lost_batches(seqs_.lost());
  s.accepting(accepting().first);
  if (!lags_.empty()) {
    s.policy_lag_mean(stats::mean(lags_));
    s.policy_lag_p50(stats::percentile(lags_, 0.5));
    s.policy_lag_p99(stats::percentile(lags_, 0.99));
    s.policy_lag_max(*std::max_element(lags_.begin(), lags_.end()));
    lags_.clear();
  }
  s.actors(static_cast<std::uint32_t>(seqs_.positions().size()));
  s.uptime_s(std::chrono::duration<double>(now - t0_).count());
  stats_writer_.write(s);
  inserted_at_stats_ = st.inserted;
  sampled_at_stats_ = st.sampled;
}

// The schedule, episode count, policy lag and normaliser advanced by a stored batch.
void ReplayNode::schedule_batch(const msg::TransitionBatch& b) {
  std::lock_guard<std::mutex> lock(sh_.mu);
  // Transitions = environment steps (with agent.n_step > 1, n - 1 fewer per truncated episode:
  // the steps that could not bootstrap n steps ahead are not sent).
  const std::size_t steps = b.count();
  const auto cap = static_cast<std::uint64_t>(dc_.max_updates_per_transition() * static_cast<double>(steps));
  if (sh_.schedule.would_add(steps, b.episodes(), buffer_.size()) > cap && capped_++ == 0)
    spdlog::warn("replay: a batch of {} transitions from actor {} claims {} ended episodes: its updates are capped at "
                 "{} (distributed.max_updates_per_transition)",
                 steps, b.actor_id(), b.episodes(), cap);
  sh_.schedule.on_experience(steps, b.episodes(), buffer_.size(), cap);
  sh_.episodes += b.episodes();
  if (sh_.learner_version > 0)
    lags_.push_back(static_cast<double>(sh_.learner_version) - static_cast<double>(b.policy_version()));
  if (sh_.running_norm && !sh_.normalizer.frozen(cfg_.normalization().freeze_after()))
    sh_.normalizer.update(b.obs(), b.count());
}

void ReplayNode::ingest(const msg::TransitionBatch& b) {
  if (const auto why = dds::validate(b, limits_)) {
    bad_batches_.reject(*why + " (actor " + std::to_string(b.actor_id()) + ", seq " + std::to_string(b.seq()) + ")");
    return;
  }
  // A batch resent after a restart that is stored already: dropped (counted).
  if (seqs_.check(b.actor_id(), b.instance(), b.seq()) == replay::ActorSequences::Verdict::kDuplicate) return;
  done_.resize(b.count());
  for (std::size_t i = 0; i < done_.size(); ++i) done_[i] = static_cast<float>(b.done()[i]);
  // Inserts never wait here: actors are throttled through ReplayFlow instead (a blocked ingest
  // thread would only move the queue into DDS). An explicit replay.samples_per_insert limit still
  // applies to the learner's side; what it refuses is flow control, counted apart from rejects.
  if (buffer_.insert(b.count(), b.obs(), b.action(), b.reward(), b.next_obs(), done_, ms(0)) != replay::Status::kOk) {
    if (refused_++ == 0)
      spdlog::warn("replay: a batch refused by the samples-per-insert limiter (replay.error_buffer too small?)");
    return;
  }
  seqs_.stored(b.actor_id(), b.instance(), b.seq());
  ++batches_since_flow_;
  last_insert_ = clock_type::now();
  if (first_count_ == ~0ull) {
    first_insert_ = last_insert_;
    first_count_ = b.count();
  }
  schedule_batch(b);
  sh_.cv.notify_all();
}

int ReplayNode::run() {
  start_server();
  if (snapshots_) snapshot_writer_ = std::thread([this] { writer_loop(); });
  const std::uint32_t flow_every_batches = std::max<std::uint32_t>(1, dc_.actor_window() / 4);
  const auto flow_period = to_ms(dc_.flow_period_s());
  const auto stats_period = to_ms(dc_.stats_period_s());
  const double snapshot_period = dc_.replay_snapshot_period_s();
  auto next_stats = t0_, next_flow = t0_, next_snapshot = t0_ + to_ms(snapshot_period);
  msg::TransitionBatch b;
  while (!stop_requested()) {
    const auto now = clock_type::now();
    if (opt_.duration_s > 0 && std::chrono::duration<double>(now - t0_).count() >= opt_.duration_s) break;
    if (now >= next_stats) {
      publish_stats(now);
      next_stats = now + stats_period;
    }
    if (snapshots_ && snapshot_period > 0 && now >= next_snapshot) {
      snapshot_async();
      next_snapshot = now + to_ms(snapshot_period);
    }
    // Flow goes out every flow period, and sooner once a quarter of an actor window has been
    // ingested since the last one, so that small batches do not wait for the period.
    if (now >= next_flow || batches_since_flow_ >= flow_every_batches) {
      publish_flow();
      next_flow = now + flow_period;
      batches_since_flow_ = 0;
    }
    const bool got = reader_.take(b, flow_period);
    bad_batches_.count_undecodable(reader_);
    if (got) ingest(b);
  }
  stop_threads();
  if (snapshots_) write_snapshot(take_snapshot());  // a clean stop loses nothing
  publish_stats(clock_type::now());
  log_stop();
  return sh_.serve_failed ? 1 : 0;
}

void ReplayNode::log_stop() const {
  const auto st = buffer_.stats();
  const double ingest_s = std::chrono::duration<double>(last_insert_ - first_insert_).count();
  const double row_bytes = (2.0 * rc_.obs_dim + rc_.action_dim + 2) * sizeof(float);
  spdlog::info("replay server stopping: {} transitions stored, {} sampled, {} batches rejected, {} refused by the "
               "limiter, {} capped; {} updates served, {} of them owed again after learner rollbacks; ingest {:.0f} "
               "transitions/s over {:.1f} s; storage {:.1f} MiB for {} slots ({} B each), peak RSS {:.1f} MiB",
               st.inserted, st.sampled, bad_batches_.total(), refused_, capped_, sh_.served, sh_.reowed,
               ingest_s > 0 ? static_cast<double>(st.inserted - first_count_) / ingest_s : 0.0, ingest_s,
               row_bytes * static_cast<double>(rc_.capacity) / (1 << 20), rc_.capacity, row_bytes,
               peak_rss_mib());
}

}  // namespace skyforge::replay_node
