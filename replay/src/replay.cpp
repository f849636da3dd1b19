// Replay core: ring buffer (struct-of-arrays float32), uniform / prioritized (sum-tree)
// sampling and a samples-per-insert rate limiter. See replay.h for the semantics.
#include "skyforge/replay/replay.h"

#include "skyforge/common/checkpoint.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <string>

namespace skyforge::replay {

// ----------------------------------------------------------------------------------- Batch

void Batch::resize(std::size_t n, int obs_d, int act_d) {
  const auto od = static_cast<std::size_t>(std::max(obs_d, 0));
  const auto ad = static_cast<std::size_t>(std::max(act_d, 0));
  size = n;
  obs_dim = obs_d;
  action_dim = act_d;
  // std::vector::resize to the current size (or smaller) never reallocates.
  obs.resize(n * od);
  action.resize(n * ad);
  reward.resize(n);
  next_obs.resize(n * od);
  done.resize(n);
  weight.resize(n);
  generation.resize(n);
  index.resize(n);
}

// --------------------------------------------------------------------------------- SumTree

SumTree::SumTree(std::size_t capacity) : capacity_(capacity), leaves_(0) {
  if (capacity == 0) throw std::invalid_argument("SumTree: capacity must be > 0");
  leaves_ = std::bit_ceil(capacity);
  tree_.assign(2 * leaves_, 0.0);
}

void SumTree::set(std::size_t i, double p) {
  if (i >= capacity_) {
    throw std::out_of_range("SumTree::set: index " + std::to_string(i) + " >= capacity " +
                            std::to_string(capacity_));
  }
  if (!(p >= 0.0) || !std::isfinite(p)) {
    throw std::invalid_argument("SumTree::set: priority must be finite and >= 0");
  }
  std::size_t node = leaves_ + i;
  tree_[node] = p;
  // Recompute each ancestor as the sum of its two children (rather than adding a delta), so
  // no rounding error accumulates over many updates: a node is exactly 0 iff its subtree is.
  for (node >>= 1; node >= 1; node >>= 1) tree_[node] = tree_[2 * node] + tree_[2 * node + 1];
}

double SumTree::get(std::size_t i) const {
  if (i >= capacity_) {
    throw std::out_of_range("SumTree::get: index " + std::to_string(i) + " >= capacity " +
                            std::to_string(capacity_));
  }
  return tree_[leaves_ + i];
}

std::size_t SumTree::find(double u) const {
  const double total = tree_[1];
  if (!(total > 0.0)) return 0;  // empty tree: no meaningful answer
  // Clamp u into [0, total) (NaN -> 0).
  if (!(u >= 0.0)) u = 0.0;
  if (u >= total) u = std::nextafter(total, 0.0);
  std::size_t node = 1;
  const double* tree = tree_.data();
  while (node < leaves_) {
    // The 8 great-grandchildren of `node` are contiguous: fetch them now, whichever way the
    // descent goes, so that the cache misses of successive levels overlap.
    if (8 * node + 7 < 2 * leaves_) {
      __builtin_prefetch(tree + 8 * node);
      __builtin_prefetch(tree + 8 * node + 7);
    }
    const std::size_t left = 2 * node;
    const double lsum = tree_[left];
    if (u < lsum) {
      node = left;
    } else if (tree_[left + 1] > 0.0) {
      u -= lsum;
      node = left + 1;
    } else {
      // Floating-point drift: u >= left sum but the right subtree is empty. The left one is
      // then positive (the parent is > 0 and exactly the sum of its children): stay left,
      // at the far end of it.
      u = std::nextafter(lsum, 0.0);
      node = left;
    }
  }
  return node - leaves_;
}

// ---------------------------------------------------------------------------- ReplayBuffer

namespace {

[[noreturn]] void bad_config(const std::string& field, const std::string& what) {
  throw std::invalid_argument("ReplayConfig." + field + " " + what);
}

const ReplayConfig& validated(const ReplayConfig& c) {
  if (c.capacity == 0) bad_config("capacity", "must be > 0");
  if (c.obs_dim <= 0) bad_config("obs_dim", "must be > 0, got " + std::to_string(c.obs_dim));
  if (c.action_dim <= 0) bad_config("action_dim", "must be > 0, got " + std::to_string(c.action_dim));
  if (!(c.priority_exponent >= 0.0) || !std::isfinite(c.priority_exponent)) {
    bad_config("priority_exponent", "must be finite and >= 0");
  }
  if (!(c.importance_exponent >= 0.0) || !std::isfinite(c.importance_exponent)) {
    bad_config("importance_exponent", "must be finite and >= 0");
  }
  if (!(c.initial_priority > 0.0) || !std::isfinite(c.initial_priority)) {
    bad_config("initial_priority", "must be finite and > 0");
  }
  if (c.min_size_to_sample > c.capacity) {
    bad_config("min_size_to_sample", "must be <= capacity (" + std::to_string(c.min_size_to_sample) + " > " +
                                         std::to_string(c.capacity) + ")");
  }
  if (std::isnan(c.samples_per_insert) || std::isinf(c.samples_per_insert)) {
    bad_config("samples_per_insert", "must be finite");
  }
  if (!(c.error_buffer >= 0.0) || !std::isfinite(c.error_buffer)) {
    bad_config("error_buffer", "must be finite and >= 0");
  }
  return c;
}

void check_span(const char* name, std::size_t got, std::size_t want) {
  if (got != want) {
    throw std::invalid_argument(std::string("ReplayBuffer::insert: ") + name + " has " + std::to_string(got) +
                                " floats, expected " + std::to_string(want));
  }
}

// Copies `rows` rows of `dim` floats from src (starting at row `src_row`) into the ring array
// `dst` at slot `slot`, wrapping at `capacity`: at most two memcpy.
void copy_rows_wrapped(std::vector<float>& dst, std::span<const float> src, std::size_t src_row, std::size_t rows,
                       std::size_t slot, std::size_t capacity, std::size_t dim) {
  const std::size_t first = std::min(rows, capacity - slot);
  const float* s = src.data() + src_row * dim;
  std::memcpy(dst.data() + slot * dim, s, first * dim * sizeof(float));
  if (rows > first) std::memcpy(dst.data(), s + first * dim, (rows - first) * dim * sizeof(float));
}

// now + timeout, with the timeout clamped so that "wait forever" values cannot overflow.
std::chrono::steady_clock::time_point deadline_after(std::chrono::milliseconds timeout) {
  constexpr std::chrono::milliseconds kMax = std::chrono::hours(24 * 365);
  return std::chrono::steady_clock::now() + std::min(timeout, kMax);
}

}  // namespace

ReplayBuffer::ReplayBuffer(const ReplayConfig& cfg)
    : cfg_(validated(cfg)),
      obs_(cfg.capacity * static_cast<std::size_t>(cfg.obs_dim)),
      action_(cfg.capacity * static_cast<std::size_t>(cfg.action_dim)),
      reward_(cfg.capacity),
      next_obs_(cfg.capacity * static_cast<std::size_t>(cfg.obs_dim)),
      done_(cfg.capacity),
      tree_(cfg.prioritized ? cfg.capacity : 1),  // one leaf only when uniform
      generation_(cfg.prioritized ? cfg.capacity : 0),
      max_priority_(cfg.initial_priority),
      limiter_(rate_limiter(cfg_)) {}

bool ReplayBuffer::can_insert_locked(std::size_t n) const {
  return limiter_.can_insert(n, size_, stats_.inserted, stats_.sampled);
}

bool ReplayBuffer::can_sample_locked(std::size_t n) const {
  return limiter_.can_sample(n, size_, stats_.inserted, stats_.sampled);
}

RateLimiter rate_limiter(const ReplayConfig& c) {
  return RateLimiter{.min_size_to_sample = c.min_size_to_sample,
                     .samples_per_insert = c.samples_per_insert,
                     .error_buffer = c.error_buffer};
}

Status ReplayBuffer::insert(std::size_t n, std::span<const float> obs, std::span<const float> action,
                            std::span<const float> reward, std::span<const float> next_obs,
                            std::span<const float> done, std::chrono::milliseconds timeout) {
  const auto od = static_cast<std::size_t>(cfg_.obs_dim);
  const auto ad = static_cast<std::size_t>(cfg_.action_dim);
  check_span("obs", obs.size(), n * od);
  check_span("action", action.size(), n * ad);
  check_span("reward", reward.size(), n);
  check_span("next_obs", next_obs.size(), n * od);
  check_span("done", done.size(), n);

  const auto deadline = deadline_after(timeout);
  std::unique_lock lock(mu_);
  if (closed_) return Status::kClosed;
  if (n == 0) return Status::kOk;
  if (!can_insert_locked(n)) {
    ++stats_.insert_waits;
    if (!cv_.wait_until(lock, deadline, [&] { return closed_ || can_insert_locked(n); })) return Status::kTimeout;
  }
  if (closed_) return Status::kClosed;

  const std::size_t cap = cfg_.capacity;
  // More rows than the capacity: only the last `cap` survive; the slots advance as if all were written.
  const std::size_t skip = n > cap ? n - cap : 0;
  const std::size_t rows = n - skip;
  const std::size_t slot = (next_ + skip % cap) % cap;
  copy_rows_wrapped(obs_, obs, skip, rows, slot, cap, od);
  copy_rows_wrapped(action_, action, skip, rows, slot, cap, ad);
  copy_rows_wrapped(reward_, reward, skip, rows, slot, cap, 1);
  copy_rows_wrapped(next_obs_, next_obs, skip, rows, slot, cap, od);
  copy_rows_wrapped(done_, done, skip, rows, slot, cap, 1);
  if (cfg_.prioritized) {
    // New (or overwriting) items get the maximum priority so they are sampled at least once.
    const double leaf = std::pow(max_priority_, cfg_.priority_exponent);
    for (std::size_t k = 0, s = slot; k < rows; ++k, s = (s + 1 == cap) ? 0 : s + 1) {
      tree_.set(s, leaf);
      generation_[s] = stats_.inserted + skip + k;
    }
  }
  next_ = (slot + rows) % cap;
  size_ = std::min(cap, size_ + rows);
  stats_.inserted += n;
  lock.unlock();
  cv_.notify_all();
  return Status::kOk;
}

// Chooses the n slots of a sample into `index` (pass 1 of sample()); returns the smallest leaf
// priority among them when by priority (the importance weights' normaliser), 0 otherwise.
double ReplayBuffer::choose_slots_locked(std::size_t n, bool by_priority, Rng& rng, std::uint64_t* index) const {
  double min_leaf = 0.0;
  if (by_priority) {
    // Stratified: n equal segments of the total priority mass, one uniform draw in each.
    const double segment = tree_.total() / static_cast<double>(n);
    for (std::size_t i = 0; i < n; ++i) {
      const double u = (static_cast<double>(i) + rng.uniform01()) * segment;
      const std::size_t slot = tree_.find(u);  // a leaf with positive priority, slot < size_
      index[i] = slot;
      const double leaf = tree_.get(slot);
      min_leaf = (i == 0) ? leaf : std::min(min_leaf, leaf);
    }
  } else {
    // Uniform with replacement (also the fallback when every priority is zero).
    for (std::size_t i = 0; i < n; ++i) index[i] = rng.uniform_index(size_);
  }
  return min_leaf;
}

// Copies the rows of the slots in out.index into out (pass 2 of sample()), prefetching a few
// rows ahead: the slots are random over a buffer much larger than the caches.
void ReplayBuffer::gather_rows_locked(Batch& out) const {
  const std::size_t n = out.size;
  const std::uint64_t* index = out.index.data();
  const auto od = static_cast<std::size_t>(cfg_.obs_dim);
  const auto ad = static_cast<std::size_t>(cfg_.action_dim);
  const std::size_t obs_bytes = od * sizeof(float), act_bytes = ad * sizeof(float);
  const float* src_o = obs_.data();
  const float* src_a = action_.data();
  const float* src_no = next_obs_.data();
  const float* src_r = reward_.data();
  const float* src_d = done_.data();
  float* o = out.obs.data();
  float* a = out.action.data();
  float* no = out.next_obs.data();
  float* r = out.reward.data();
  float* d = out.done.data();
  constexpr std::size_t kAhead = 8;
  const auto prefetch_row = [&](std::size_t slot) {
    __builtin_prefetch(src_o + slot * od);
    __builtin_prefetch(src_a + slot * ad);
    __builtin_prefetch(src_no + slot * od);
    __builtin_prefetch(src_r + slot);
    __builtin_prefetch(src_d + slot);
  };
  for (std::size_t i = 0; i < std::min(n, kAhead); ++i) prefetch_row(static_cast<std::size_t>(index[i]));
  for (std::size_t i = 0; i < n; ++i) {
    if (i + kAhead < n) prefetch_row(static_cast<std::size_t>(index[i + kAhead]));
    const auto slot = static_cast<std::size_t>(index[i]);
    std::memcpy(o + i * od, src_o + slot * od, obs_bytes);
    std::memcpy(a + i * ad, src_a + slot * ad, act_bytes);
    std::memcpy(no + i * od, src_no + slot * od, obs_bytes);
    r[i] = src_r[slot];
    d[i] = src_d[slot];
  }
}

// The importance-sampling weight and the insert generation of each sampled slot in out.index.
void ReplayBuffer::fill_weights_locked(bool by_priority, double min_leaf, Batch& out) const {
  const std::size_t n = out.size;
  if (by_priority) {
    // w_i = (N * P(i))^-beta with P(i) = leaf_i / total, normalised by the batch maximum (the
    // smallest leaf): w_i / w_max = (leaf_min / leaf_i)^beta; N and total cancel.
    const double beta = cfg_.importance_exponent;
    for (std::size_t i = 0; i < n; ++i) {
      const double leaf = tree_.get(static_cast<std::size_t>(out.index[i]));
      out.weight[i] = static_cast<float>(beta == 0.0 ? 1.0 : std::pow(min_leaf / leaf, beta));
    }
  } else {
    std::fill(out.weight.begin(), out.weight.end(), 1.0f);
  }
  if (cfg_.prioritized)
    for (std::size_t i = 0; i < n; ++i) out.generation[i] = generation_[static_cast<std::size_t>(out.index[i])];
  else
    std::fill(out.generation.begin(), out.generation.end(), 0);
}

Status ReplayBuffer::sample(std::size_t n, Rng& rng, Batch& out, std::chrono::milliseconds timeout) {
  const auto deadline = deadline_after(timeout);
  std::unique_lock lock(mu_);
  if (closed_) return Status::kClosed;
  if (n == 0) {
    out.resize(0, cfg_.obs_dim, cfg_.action_dim);
    return Status::kOk;
  }
  if (!can_sample_locked(n)) {
    ++stats_.sample_waits;
    if (!cv_.wait_until(lock, deadline, [&] { return closed_ || can_sample_locked(n); })) return Status::kTimeout;
  }
  if (closed_) return Status::kClosed;

  if (out.size != n || out.obs_dim != cfg_.obs_dim || out.action_dim != cfg_.action_dim) {
    out.resize(n, cfg_.obs_dim, cfg_.action_dim);
  }
  // Under the lock, so that the slots, their rows and their weights are of one state: choose the
  // slots (by priority when prioritized, unless every priority is zero: uniform then), copy
  // their rows, then their weights and generations.
  const bool by_priority = cfg_.prioritized && tree_.total() > 0.0;
  const double min_leaf = choose_slots_locked(n, by_priority, rng, out.index.data());
  gather_rows_locked(out);
  fill_weights_locked(by_priority, min_leaf, out);
  stats_.sampled += n;
  lock.unlock();
  cv_.notify_all();
  return Status::kOk;
}

void ReplayBuffer::update_priorities(std::span<const std::uint64_t> index, std::span<const double> priority) {
  if (!cfg_.prioritized) return;
  if (index.size() != priority.size()) {
    throw std::invalid_argument("ReplayBuffer::update_priorities: " + std::to_string(index.size()) + " indices but " +
                                std::to_string(priority.size()) + " priorities");
  }
  std::lock_guard lock(mu_);
  for (std::size_t k = 0; k < index.size(); ++k) {
    const double p = priority[k];
    if (!(p >= 0.0) || !std::isfinite(p)) {
      throw std::invalid_argument("ReplayBuffer::update_priorities: priority must be finite and >= 0");
    }
    if (index[k] >= size_) {
      throw std::out_of_range("ReplayBuffer::update_priorities: index " + std::to_string(index[k]) +
                              " >= size " + std::to_string(size_));
    }
  }
  const double alpha = cfg_.priority_exponent;
  for (std::size_t k = 0; k < index.size(); ++k) {
    const double p = priority[k];
    max_priority_ = std::max(max_priority_, p);
    tree_.set(static_cast<std::size_t>(index[k]), std::pow(p, alpha));
  }
}

std::size_t ReplayBuffer::update_priorities(std::span<const std::uint64_t> index,
                                            std::span<const std::uint64_t> generation,
                                            std::span<const double> priority) {
  if (!cfg_.prioritized) return 0;
  if (index.size() != priority.size() || index.size() != generation.size()) {
    throw std::invalid_argument("ReplayBuffer::update_priorities: " + std::to_string(index.size()) + " indices, " +
                                std::to_string(generation.size()) + " generations, " +
                                std::to_string(priority.size()) + " priorities");
  }
  for (const double p : priority)
    if (!(p >= 0.0) || !std::isfinite(p))
      throw std::invalid_argument("ReplayBuffer::update_priorities: priority must be finite and >= 0");
  std::lock_guard lock(mu_);
  const double alpha = cfg_.priority_exponent;
  std::size_t ignored = 0;
  for (std::size_t k = 0; k < index.size(); ++k) {
    if (index[k] >= size_ || generation_[static_cast<std::size_t>(index[k])] != generation[k]) {
      ++ignored;
      continue;
    }
    max_priority_ = std::max(max_priority_, priority[k]);
    tree_.set(static_cast<std::size_t>(index[k]), std::pow(priority[k], alpha));
  }
  return ignored;
}

void ReplayBuffer::close() {
  {
    std::lock_guard lock(mu_);
    closed_ = true;
  }
  cv_.notify_all();
}

std::size_t ReplayBuffer::size() const {
  std::lock_guard lock(mu_);
  return size_;
}

ReplayStats ReplayBuffer::stats() const {
  std::lock_guard lock(mu_);
  ReplayStats s = stats_;
  s.size = size_;
  return s;
}

ReplayConfig replay_config(const config::Replay& cfg, int obs_dim, int action_dim) {
  ReplayConfig r;
  r.capacity = cfg.capacity();
  r.obs_dim = obs_dim;
  r.action_dim = action_dim;
  r.prioritized = cfg.prioritized();
  r.priority_exponent = cfg.priority_exponent();
  r.importance_exponent = cfg.importance_exponent();
  r.min_size_to_sample = cfg.min_size_to_sample();
  r.samples_per_insert = cfg.samples_per_insert();
  r.error_buffer = cfg.error_buffer();
  return r;
}

config::ReplayState ReplayBuffer::save_header() const {
  std::lock_guard lock(mu_);
  return header_locked();
}

config::ReplayState ReplayBuffer::header_locked() const {
  config::ReplayState s;
  s.set_capacity(cfg_.capacity);
  s.set_obs_dim(cfg_.obs_dim);
  s.set_action_dim(cfg_.action_dim);
  s.set_prioritized(cfg_.prioritized);
  s.set_next(next_);
  s.set_size(size_);
  s.set_max_priority(max_priority_);
  s.set_inserted(stats_.inserted);
  s.set_sampled(stats_.sampled);
  s.set_insert_waits(stats_.insert_waits);
  s.set_sample_waits(stats_.sample_waits);
  return s;
}

void ReplayBuffer::save_chunk(std::uint64_t first, std::uint64_t count, config::ReplayChunk& out) const {
  out.Clear();
  out.set_first_slot(first);
  out.set_count(count);
  const auto od = static_cast<std::size_t>(cfg_.obs_dim), ad = static_cast<std::size_t>(cfg_.action_dim);
  auto range = [&](const std::vector<float>& v, std::size_t dim, google::protobuf::RepeatedField<float>* to) {
    to->Add(v.begin() + static_cast<std::ptrdiff_t>(first * dim), v.begin() + static_cast<std::ptrdiff_t>((first + count) * dim));
  };
  std::lock_guard lock(mu_);
  if (first + count > size_) throw std::out_of_range("replay chunk beyond the stored transitions");
  range(obs_, od, out.mutable_obs());
  range(action_, ad, out.mutable_action());
  range(reward_, 1, out.mutable_reward());
  range(next_obs_, od, out.mutable_next_obs());
  range(done_, 1, out.mutable_done());
  if (cfg_.prioritized)
    for (std::uint64_t i = first; i < first + count; ++i) out.add_priority(tree_.get(i));
}

std::size_t ReplayBuffer::chunk_byte_size(std::uint64_t first, std::uint64_t count) const {
  // Key (1 byte: fields 1-8) + varint for the two counters; key + length + data for each
  // non-empty packed array.
  auto packed = [](std::uint64_t bytes) { return bytes == 0 ? 0 : 1 + varint_size(bytes) + bytes; };
  const auto od = static_cast<std::uint64_t>(cfg_.obs_dim), ad = static_cast<std::uint64_t>(cfg_.action_dim);
  return 1 + varint_size(first) + 1 + varint_size(count) + 2 * packed(4 * count * od) + packed(4 * count * ad) +
         2 * packed(4 * count) + (cfg_.prioritized ? packed(8 * count) : 0);
}

config::ReplayState ReplayBuffer::save_state() const {
  std::lock_guard lock(mu_);
  config::ReplayState s = header_locked();
  const auto od = static_cast<std::size_t>(cfg_.obs_dim), ad = static_cast<std::size_t>(cfg_.action_dim);
  s.mutable_obs()->Add(obs_.begin(), obs_.begin() + static_cast<std::ptrdiff_t>(size_ * od));
  s.mutable_action()->Add(action_.begin(), action_.begin() + static_cast<std::ptrdiff_t>(size_ * ad));
  s.mutable_reward()->Add(reward_.begin(), reward_.begin() + static_cast<std::ptrdiff_t>(size_));
  s.mutable_next_obs()->Add(next_obs_.begin(), next_obs_.begin() + static_cast<std::ptrdiff_t>(size_ * od));
  s.mutable_done()->Add(done_.begin(), done_.begin() + static_cast<std::ptrdiff_t>(size_));
  if (cfg_.prioritized)
    for (std::size_t i = 0; i < size_; ++i) s.add_priority(tree_.get(i));
  return s;
}

// One range of a state's transitions (a ReplayState's flat arrays or a ReplayChunk: the same
// field names): sizes of `count` transitions, finite values, priorities >= 0.
template <class Range>
void ReplayBuffer::check_range(const Range& r, std::uint64_t count) const {
  auto fail = [](const std::string& why) { throw CheckpointError("replay state: " + why); };
  const auto od = static_cast<std::uint64_t>(cfg_.obs_dim), ad = static_cast<std::uint64_t>(cfg_.action_dim);
  if (static_cast<std::uint64_t>(r.obs_size()) != count * od ||
      static_cast<std::uint64_t>(r.next_obs_size()) != count * od ||
      static_cast<std::uint64_t>(r.action_size()) != count * ad || static_cast<std::uint64_t>(r.reward_size()) != count ||
      static_cast<std::uint64_t>(r.done_size()) != count ||
      (cfg_.prioritized && static_cast<std::uint64_t>(r.priority_size()) != count))
    fail("array sizes do not match its size of " + std::to_string(count) + " transitions");
  auto finite = [](const auto& field) {
    return std::all_of(field.begin(), field.end(), [](auto v) { return std::isfinite(v); });
  };
  if (!finite(r.obs()) || !finite(r.next_obs()) || !finite(r.action()) || !finite(r.reward()) || !finite(r.done()))
    fail("non-finite transition values");
  if (cfg_.prioritized &&
      (!finite(r.priority()) || std::any_of(r.priority().begin(), r.priority().end(), [](double p) { return p < 0; })))
    fail("invalid priorities");
}

template <class Range>
void ReplayBuffer::copy_range_locked(const Range& r, std::uint64_t first) {
  const auto od = static_cast<std::size_t>(cfg_.obs_dim), ad = static_cast<std::size_t>(cfg_.action_dim);
  const auto at = [](std::vector<float>& v, std::size_t slot, std::size_t dim) {
    return v.begin() + static_cast<std::ptrdiff_t>(slot * dim);
  };
  std::copy(r.obs().begin(), r.obs().end(), at(obs_, first, od));
  std::copy(r.action().begin(), r.action().end(), at(action_, first, ad));
  std::copy(r.reward().begin(), r.reward().end(), at(reward_, first, 1));
  std::copy(r.next_obs().begin(), r.next_obs().end(), at(next_obs_, first, od));
  std::copy(r.done().begin(), r.done().end(), at(done_, first, 1));
  if (!cfg_.prioritized) return;
  for (int i = 0; i < r.priority_size(); ++i) tree_.set(first + static_cast<std::uint64_t>(i), r.priority(i));
}

void ReplayBuffer::restore_state(const config::ReplayState& s) {
  restore_begin(s);
  if (s.chunks_size() > 0) {
    if (s.obs_size() != 0 || s.action_size() != 0 || s.reward_size() != 0 || s.next_obs_size() != 0 ||
        s.done_size() != 0 || s.priority_size() != 0)
      throw CheckpointError("replay state: both flat arrays and chunks");
    for (const auto& c : s.chunks()) restore_chunk(c);
  } else {
    check_range(s, s.size());
    std::lock_guard lock(mu_);
    copy_range_locked(s, 0);
    restored_slots_ = s.size();
  }
  restore_end();
}

void ReplayBuffer::restore_begin(const config::ReplayState& s) {
  auto fail = [](const std::string& why) { throw CheckpointError("replay state: " + why); };
  {
    std::lock_guard lock(mu_);
    restoring_.reset();
    size_ = next_ = 0;
    stats_.size = 0;
    if (cfg_.prioritized) tree_ = SumTree(cfg_.capacity);
  }
  if (s.obs_dim() != cfg_.obs_dim || s.action_dim() != cfg_.action_dim)
    fail("transitions of " + std::to_string(s.obs_dim()) + "/" + std::to_string(s.action_dim()) +
         " observation/action values, this replay stores " + std::to_string(cfg_.obs_dim) + "/" +
         std::to_string(cfg_.action_dim));
  if (s.prioritized() != cfg_.prioritized) fail("prioritized setting differs from this replay's");
  const std::uint64_t n = s.size();
  if (n > s.capacity() || s.next() >= std::max<std::uint64_t>(s.capacity(), 1) || (n < s.capacity() && s.next() != n))
    fail("inconsistent ring position (size " + std::to_string(n) + ", next " + std::to_string(s.next()) +
         ", capacity " + std::to_string(s.capacity()) + ")");
  if (s.inserted() < n) fail("inserted " + std::to_string(s.inserted()) + " is below its size of " + std::to_string(n));
  if (s.capacity() > cfg_.capacity)
    fail("capacity " + std::to_string(s.capacity()) + " is larger than this replay's " + std::to_string(cfg_.capacity));
  if (cfg_.prioritized && (!(s.max_priority() > 0) || !std::isfinite(s.max_priority()))) fail("invalid priorities");
  std::lock_guard lock(mu_);
  restoring_ = RestoreHeader{s.size(),         s.capacity(),     s.next(),         s.inserted(),
                             s.sampled(),      s.insert_waits(), s.sample_waits(), s.max_priority()};
  restored_slots_ = 0;
}

void ReplayBuffer::restore_chunk(const config::ReplayChunk& c) {
  if (!restoring_) throw CheckpointError("replay state: a chunk without a header");
  const std::uint64_t n = restoring_->size, slot = restored_slots_;
  if (c.first_slot() != slot || c.count() > n - slot) {
    restoring_.reset();
    throw CheckpointError("replay state: chunk at slot " + std::to_string(c.first_slot()) + " of " +
                          std::to_string(c.count()) + " transitions does not continue at slot " + std::to_string(slot) +
                          " of " + std::to_string(n));
  }
  try {
    check_range(c, c.count());
  } catch (const CheckpointError&) {
    restoring_.reset();
    throw;
  }
  std::lock_guard lock(mu_);
  copy_range_locked(c, c.first_slot());
  restored_slots_ += c.count();
}

void ReplayBuffer::restore_end() {
  if (!restoring_) throw CheckpointError("replay state: not being restored");
  const RestoreHeader s = *restoring_;
  restoring_.reset();
  const std::uint64_t n = s.size;
  if (restored_slots_ != n)
    throw CheckpointError("replay state: chunks cover " + std::to_string(restored_slots_) + " of its " +
                          std::to_string(n) + " transitions");
  std::lock_guard lock(mu_);
  if (cfg_.prioritized) {
    max_priority_ = s.max_priority;
    // Generations are not saved: a restarted replay is a new instance, so no sample taken
    // before names its items. The restored ones get distinct numbers below every new insert's.
    std::fill(generation_.begin(), generation_.end(), 0);
    for (std::uint64_t i = 0; i < n; ++i) generation_[i] = s.inserted - n + i;
  }
  size_ = n;
  // A full ring of the same capacity continues where it was; otherwise writing resumes after
  // the restored transitions.
  next_ = (n == cfg_.capacity && s.capacity == cfg_.capacity) ? s.next : n % cfg_.capacity;
  stats_.inserted = s.inserted;
  stats_.sampled = s.sampled;
  stats_.insert_waits = s.insert_waits;
  stats_.sample_waits = s.sample_waits;
  stats_.size = size_;
  cv_.notify_all();
}

}  // namespace skyforge::replay
