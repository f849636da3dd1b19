// skyforge_replay as a module: ReplayNode owns the replay's topic endpoints (from the topic
// table) and its pure cores; every decision lives in those cores:
//   ReplayBuffer (storage, sampling), UpdateSchedule (updates the experience pays for),
//   ActorSequences (which batches of each actor are held and durable), FlowGate (whether actors
//   may publish; learner liveness; the outage cap), PeerBinding (which participant is the
//   learner), RunningNormalizer.
//
// Ingest (ReplayNode::run, the main thread): takes transition batches, validates every one
// (schema version, dimensions, sizes, finite and sane values, episodes <= count), drops resent
// duplicates, stores the good ones, updates the running observation normaliser, and advances the
// update schedule by the batch's steps and episode ends (capped per batch). Rejected batches are
// counted and logged rate-limited; nothing of them is stored. Every distributed.flow_period_s
// (and after a quarter of an actor window) it publishes ReplayFlow: whether actors may publish,
// and per actor the highest seq held and what the last written snapshot holds (durable_next).
// Back-pressure lives in the application, never in DDS reader queues (docs/DDS.md).
//
// Serve (SampleServer, a second thread): answers the learner's SampleRequests with SampleBatches
// of at most the scheduled-but-unserved number of mini-batches, and applies PriorityUpdates named
// by (replay instance, slot, generation); both only from the learner it bound to. If it fails,
// the process exits 1.
//
// Snapshots (--snapshot-dir): copied in the ingest thread, written by a background thread every
// distributed.replay_snapshot_period_s and at a clean stop; the newest valid one is reloaded at
// start.
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "skyforge/common/checkpoint.h"
#include "skyforge/common/peer_binding.h"
#include "skyforge/common/rng.h"
#include "skyforge/config/config.pb.h"
#include "skyforge/dds/dds.h"
#include "skyforge/dds/process.h"
#include "skyforge/dds/topics.h"
#include "skyforge/dds/validate.h"
#include "skyforge/nn/mlp.h"
#include "skyforge/replay/flow_gate.h"
#include "skyforge/replay/replay.h"
#include "skyforge/replay/request_queue.h"
#include "skyforge/replay/schedule.h"
#include "skyforge/replay/sequences.h"

namespace skyforge::replay_node {

using clock_type = std::chrono::steady_clock;

// What the ingest and serve threads share besides the (thread-safe) replay buffer; `mu` guards
// everything but the atomics.
struct Shared {
  std::mutex mu;
  std::condition_variable cv;
  replay::UpdateSchedule schedule;
  replay::FlowGate gate;
  nn::RunningNormalizer normalizer;  // over every ingested observation (RUNNING mode)
  bool running_norm = false;
  std::vector<double> static_mean, static_std;  // the environment's (STATIC mode)
  std::uint64_t served = 0;                     // scheduled updates accounted for: sent, or forgiven
  std::uint64_t episodes = 0;
  std::uint64_t learner_version = 0;            // from the latest request
  std::uint64_t reowed = 0;                     // served updates owed again (learner rollbacks)
  std::uint64_t forgiven = 0;                   // of `served`: an outage's debt beyond the cap, never sent
  // The serve thread's counters, copied here for the stats.
  std::uint64_t rejected_requests = 0, rejected_priorities = 0, stale_priorities = 0, foreign_messages = 0;
  std::uint32_t foreign_writers = 0;
  std::atomic<bool> serve_failed{false};
  Shared(replay::UpdateSchedule s, const replay::FlowGate::Config& g) : schedule(std::move(s)), gate(g) {}
};

// The serve thread: sample requests in, sample batches out, priority updates applied.
class SampleServer {
 public:
  SampleServer(dds::Participant& p, replay::ReplayBuffer& buffer, Shared& sh, std::uint64_t seed,
               std::size_t max_pending, std::uint64_t instance);
  void run();  // until stop is requested

 private:
  void apply_priorities();
  void take_requests();
  void publish_counters();
  void serve_oldest();
  bool from_learner(const PeerId& from, const char* what);
  // What the schedule allows for the oldest request (0: nothing now); sets the normaliser.
  std::uint32_t claim_batches();

  dds::TopicReader<msg::SampleRequest> requests_;
  dds::TopicWriter<msg::SampleBatch> batches_;
  dds::TopicReader<msg::PriorityUpdate> priorities_;
  replay::ReplayBuffer& buffer_;
  Shared& sh_;
  const std::uint64_t instance_;
  dds::RejectLog bad_requests_{"sample request"}, bad_priorities_{"priority update"};
  dds::RejectLog foreign_log_{"message of a foreign participant"};
  PeerBinding binding_;
  std::uint64_t stale_ = 0;
  Rng rng_;
  replay::Batch batch_;
  msg::SampleBatch out_;
  using Requests = replay::RequestQueue<msg::SampleRequest>;
  Requests pending_;
  const std::size_t max_pending_;  // distributed.requests_in_flight
};

class ReplayNode {
 public:
  struct Options {
    std::string snapshot_dir;  // empty: no snapshots
    bool fresh = false;        // ignore the snapshots there
    double duration_s = 0.0;   // 0: until SIGINT/SIGTERM
  };
  ReplayNode(const config::Experiment& cfg, const dds::ProcessOptions& po, const Options& opt);
  ~ReplayNode();  // stops and joins the threads
  ReplayNode(const ReplayNode&) = delete;
  ReplayNode& operator=(const ReplayNode&) = delete;

  int run();  // the ingest loop; the process's exit status

 private:
  using Positions = std::map<std::uint32_t, replay::ActorSequences::Position>;
  using Snapshot = std::pair<std::shared_ptr<config::ReplaySnapshot>, std::shared_ptr<Positions>>;

  std::unique_ptr<CheckpointRotation> open_snapshots();  // and reload the newest valid one
  void start_server();
  void ingest(const msg::TransitionBatch& b);
  void schedule_batch(const msg::TransitionBatch& b);
  void publish_flow();
  void publish_stats(clock_type::time_point now);
  std::pair<bool, std::uint64_t> accepting();
  Snapshot take_snapshot();
  void write_snapshot(const Snapshot& s);
  void snapshot_async();
  void writer_loop();
  void stop_threads();
  std::uint64_t rejected_locked() const;
  void log_stop() const;

  const config::Experiment cfg_;
  const config::Distributed dc_;
  const dds::ProcessOptions po_;
  const Options opt_;
  const replay::ReplayConfig rc_;
  const std::uint64_t instance_;
  replay::ReplayBuffer buffer_;
  Shared sh_;
  replay::ActorSequences seqs_;
  std::uint64_t restored_rejected_ = 0;
  // Opened and the newest valid snapshot reloaded before the participant joins the domain
  // (declaration order: after what it restores, before the endpoints).
  std::unique_ptr<CheckpointRotation> snapshots_;
  // Set by the snapshot writer thread once a write is done: what is durable now.
  std::mutex durable_mu_;
  std::optional<Positions> newly_durable_;

  dds::Participant participant_;
  dds::TopicReader<msg::TransitionBatch> reader_;
  dds::TopicWriter<msg::ReplayStats> stats_writer_;
  dds::TopicWriter<msg::ReplayFlow> flow_writer_;
  dds::TransitionLimits limits_;
  dds::RejectLog bad_batches_{"transition batch"};
  msg::ReplayFlow flow_;
  std::vector<float> done_;

  // Counters and rates.
  clock_type::time_point t0_ = clock_type::now(), last_stats_ = t0_;
  std::uint64_t inserted_at_stats_ = 0, sampled_at_stats_ = 0, refused_ = 0, capped_ = 0;
  std::vector<double> lags_;  // per ingested batch, since the last stats message
  clock_type::time_point first_insert_ = t0_, last_insert_ = t0_;
  std::uint64_t first_count_ = ~0ull;
  std::uint32_t batches_since_flow_ = 0;

  std::thread server_, snapshot_writer_;
  std::atomic<bool> snapshot_busy_{false};
  std::mutex writer_mu_;
  std::condition_variable writer_cv_;
  std::optional<Snapshot> writer_pending_;
  bool writer_stop_ = false;
};

}  // namespace skyforge::replay_node
