// Replay core: a fixed-capacity ring buffer of transitions with uniform or prioritized
// (sum-tree, as in Ape-X / PER) sampling, and a samples-per-insert rate limiter with a
// minimum size before sampling starts (as Reverb's RateLimiter), so a fast actor can neither
// starve nor flood the learner. Thread-safe (one mutex; blocking calls wait on condition
// variables and always take a timeout). No DDS inside.
//
// Storage is struct-of-arrays in float32: obs, action, reward, next_obs, done (terminated,
// not truncated: a truncated transition still bootstraps) laid out contiguously, capacity x dim.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <optional>
#include <span>
#include <vector>

#include "skyforge/common/rng.h"
#include "skyforge/config/checkpoint.pb.h"
#include "skyforge/config/config.pb.h"
#include "skyforge/replay/rate_limiter.h"

namespace skyforge::replay {

struct ReplayConfig {
  std::size_t capacity = 1'000'000;  // paper: experience buffer length 1e6
  int obs_dim = 13;
  int action_dim = 3;
  bool prioritized = false;
  double priority_exponent = 0.6;        // alpha
  double importance_exponent = 0.4;      // beta (importance-sampling weight correction)
  double initial_priority = 1.0;         // priority of new items (max seen so far if larger)
  // The rate limiter's settings (RateLimiter, rate_limiter.h, has the rule).
  std::size_t min_size_to_sample = 1000;
  double samples_per_insert = 0.0;
  double error_buffer = 1000.0;
};

// The replay settings of an experiment config (replay.*) for transitions of the given sizes.
ReplayConfig replay_config(const config::Replay& cfg, int obs_dim, int action_dim);
// The rate limiter of those settings (the one every ReplayBuffer asks before an insert or sample).
RateLimiter rate_limiter(const ReplayConfig& c);

// A batch of transitions as flat arrays (rows = transitions).
struct Batch {
  std::size_t size = 0;
  int obs_dim = 0, action_dim = 0;
  std::vector<float> obs;       // size * obs_dim
  std::vector<float> action;    // size * action_dim
  std::vector<float> reward;    // size
  std::vector<float> next_obs;  // size * obs_dim
  std::vector<float> done;      // size, 1 = terminal (no bootstrap)
  std::vector<float> weight;    // size, importance-sampling weight (1 for uniform)
  std::vector<std::uint64_t> index;  // slot of each sample, for update_priorities
  // Insert generation of each sampled slot: the global insert number of the transition in it
  // (prioritized replay only; 0 otherwise). (slot, generation) names one stored transition.
  std::vector<std::uint64_t> generation;
  void resize(std::size_t n, int obs_d, int act_d);
};

// Sum-tree over `capacity` leaves: set a leaf's priority, find the leaf by prefix sum, total.
class SumTree {
 public:
  explicit SumTree(std::size_t capacity = 1);
  void set(std::size_t i, double p);
  double get(std::size_t i) const;
  double total() const { return tree_[1]; }
  // Smallest leaf index whose inclusive prefix sum exceeds u, for u in [0, total()).
  std::size_t find(double u) const;
  std::size_t capacity() const { return capacity_; }

 private:
  std::size_t capacity_;
  std::size_t leaves_;          // power of two >= capacity
  std::vector<double> tree_;    // 1-based heap layout, size 2 * leaves_
};

enum class Status { kOk, kTimeout, kClosed };

struct ReplayStats {
  std::uint64_t inserted = 0;
  std::uint64_t sampled = 0;   // transitions sampled
  std::size_t size = 0;
  std::uint64_t insert_waits = 0;  // insert calls that had to wait for the rate limiter
  std::uint64_t sample_waits = 0;  // sample calls that had to wait
};

class ReplayBuffer {
 public:
  explicit ReplayBuffer(const ReplayConfig& cfg);

  // Inserts n transitions (arrays laid out as in Batch). Blocks while the rate limiter says the
  // learner is too far behind, up to `timeout`; kTimeout inserts nothing.
  Status insert(std::size_t n, std::span<const float> obs, std::span<const float> action,
                std::span<const float> reward, std::span<const float> next_obs, std::span<const float> done,
                std::chrono::milliseconds timeout);
  // Samples `n` transitions with the generator `rng` (uniform with replacement, or by priority).
  // Blocks until the minimum size and the rate limiter allow it, up to `timeout`.
  Status sample(std::size_t n, Rng& rng, Batch& out, std::chrono::milliseconds timeout);
  // Sets new priorities (e.g. |TD error| + eps) for sampled slots; ignored when uniform. For a
  // caller that updates before anything else is inserted (the single-process trainer): an index
  // beyond the size throws std::out_of_range, a bad priority std::invalid_argument.
  void update_priorities(std::span<const std::uint64_t> index, std::span<const double> priority);
  // The same for items named by (slot, generation) from a sample that may be old (a remote
  // learner): entries whose slot is beyond the size or has since been overwritten (another
  // generation) are ignored, as Reverb's MutateItems ignores unknown keys. Returns how many
  // were ignored (0 when uniform). Sizes that differ or a bad priority throw std::invalid_argument.
  std::size_t update_priorities(std::span<const std::uint64_t> index, std::span<const std::uint64_t> generation,
                                std::span<const double> priority);
  // Wakes every waiter with kClosed; later calls return kClosed.
  void close();

  std::size_t size() const;
  ReplayStats stats() const;

  // Snapshots: the stored transitions (and priorities), the ring position and the counters the
  // rate limiter runs on. restore_state() refuses a state of other dimensions or a larger
  // size than this buffer's capacity (CheckpointError); a smaller capacity than the state's is
  // refused too, a larger one is fine (the ring then continues at `size`).
  config::ReplayState save_state() const;
  void restore_state(const config::ReplayState& s);  // flat arrays or chunks
  // The same in steps, for a snapshot read chunk by chunk (never whole in memory):
  // restore_begin() checks the header (save_header()'s fields; its own chunks, if any, are
  // ignored) and empties the buffer, restore_chunk() adds the next slot range, restore_end()
  // checks that the ranges covered the header's size and makes the state current. A
  // CheckpointError at any step leaves the buffer empty until the next restore_begin().
  void restore_begin(const config::ReplayState& header);
  void restore_chunk(const config::ReplayChunk& chunk);
  void restore_end();
  // A snapshot that never holds the transitions twice, in two steps: save_header() is
  // save_state() without the transitions (ring position, size, counters: the snapshot's
  // moment), then save_chunk() copies slots [first, first + count) of every array under the
  // lock, one range at a time, while inserts go on. A slot overwritten between the two steps is
  // saved with its newer transition (each transition whole); restore_state() puts the ring back
  // at the header's position, so the first inserts after a reload overwrite those slots again.
  config::ReplayState save_header() const;
  void save_chunk(std::uint64_t first, std::uint64_t count, config::ReplayChunk& out) const;
  // The serialised size of that chunk (what ByteSizeLong() gives once it is filled), known
  // before copying it, for a stream that announces its length first.
  std::size_t chunk_byte_size(std::uint64_t first, std::uint64_t count) const;
  const ReplayConfig& config() const { return cfg_; }

 private:
  bool can_insert_locked(std::size_t n) const;
  config::ReplayState header_locked() const;
  template <class Range>
  void check_range(const Range& r, std::uint64_t count) const;  // restore_state()'s checks of one range
  template <class Range>
  void copy_range_locked(const Range& r, std::uint64_t first);
  bool can_sample_locked(std::size_t n) const;
  // The passes of sample(), under the lock (replay.cpp says what each does).
  double choose_slots_locked(std::size_t n, bool by_priority, Rng& rng, std::uint64_t* index) const;
  void gather_rows_locked(Batch& out) const;
  void fill_weights_locked(bool by_priority, double min_leaf, Batch& out) const;

  ReplayConfig cfg_;
  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::vector<float> obs_, action_, reward_, next_obs_, done_;
  SumTree tree_;
  std::vector<std::uint64_t> generation_;  // per slot, prioritized only (see Batch::generation)
  double max_priority_;
  RateLimiter limiter_;  // asked before every insert and sample
  std::size_t next_ = 0, size_ = 0;
  struct RestoreHeader {  // restore_begin()'s header (scalars only: never the arrays), until restore_end()
    std::uint64_t size, capacity, next, inserted, sampled, insert_waits, sample_waits;
    double max_priority;
  };
  std::optional<RestoreHeader> restoring_;
  std::uint64_t restored_slots_ = 0;
  ReplayStats stats_;
  bool closed_ = false;
};

}  // namespace skyforge::replay
