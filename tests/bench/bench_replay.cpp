// Replay core benchmarks; items_per_second counts transitions (sum-tree ops for BM_sum_tree_*).
// The insert benchmarks also report the memory a ReplayBuffer of capacity 1e6 allocates per
// transition (growth of the heap in use across its constructor, from glibc's mallinfo2; the
// constructor zero-fills, so it is all resident) against the raw transition size
// (2 * obs + action + reward + done floats = 124 B).
#include <benchmark/benchmark.h>
#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <string>
#include <vector>

#include "skyforge/common/checkpoint.h"
#include "skyforge/replay/replay.h"

namespace {

using skyforge::Rng;
using skyforge::replay::Batch;
using skyforge::replay::ReplayBuffer;
using skyforge::replay::ReplayConfig;
using skyforge::replay::Status;
using skyforge::replay::SumTree;
using namespace std::chrono_literals;

constexpr std::size_t kCapacity = 1'000'000;
constexpr int kObs = 13;
constexpr int kAct = 3;
constexpr double kRawBytes = (2.0 * kObs + kAct + 2.0) * sizeof(float);  // 124 B

// Heap bytes in use (small-block arena + mmapped blocks); 0 where unknown.
std::size_t heap_in_use() {
#if defined(__GLIBC__) && (__GLIBC__ > 2 || (__GLIBC__ == 2 && __GLIBC_MINOR__ >= 33))
  const struct mallinfo2 mi = mallinfo2();
  return mi.uordblks + mi.hblkhd;
#else
  return 0;
#endif
}

ReplayConfig bench_config(bool prioritized) {
  ReplayConfig c;
  c.capacity = kCapacity;
  c.obs_dim = kObs;
  c.action_dim = kAct;
  c.prioritized = prioritized;
  c.min_size_to_sample = 1;
  c.samples_per_insert = 0.0;  // no rate limiting: measure the buffer itself
  return c;
}

struct Rows {
  std::vector<float> obs, action, reward, next_obs, done;
  explicit Rows(std::size_t n, Rng& rng)
      : obs(n * kObs), action(n * kAct), reward(n), next_obs(n * kObs), done(n) {
    for (auto* v : {&obs, &action, &reward, &next_obs}) {
      for (auto& x : *v) x = static_cast<float>(rng.normal());
    }
    for (auto& x : done) x = rng.uniform01() < 0.01 ? 1.0f : 0.0f;
  }
  Status insert_into(ReplayBuffer& rb) const {
    return rb.insert(reward.size(), obs, action, reward, next_obs, done, 0ms);
  }
};

void fill(ReplayBuffer& rb, Rng& rng) {
  const Rows chunk(10'000, rng);
  while (rb.size() < kCapacity) chunk.insert_into(rb);
}

void memory_counters(benchmark::State& state, std::size_t heap_bytes) {
  state.counters["B_per_transition"] = static_cast<double>(heap_bytes) / static_cast<double>(kCapacity);
  state.counters["raw_B_per_transition"] = kRawBytes;
}

void BM_replay_insert(benchmark::State& state) {
  const std::size_t heap0 = heap_in_use();
  ReplayBuffer rb(bench_config(false));
  const std::size_t heap = heap_in_use() - heap0;
  Rng rng(1);
  const Rows batch(64, rng);
  for (auto _ : state) {
    const Status s = batch.insert_into(rb);
    benchmark::DoNotOptimize(s);
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()) * 64);
  memory_counters(state, heap);
}
BENCHMARK(BM_replay_insert);

void BM_replay_insert_prioritized(benchmark::State& state) {
  const std::size_t heap0 = heap_in_use();
  ReplayBuffer rb(bench_config(true));
  const std::size_t heap = heap_in_use() - heap0;
  Rng rng(1);
  const Rows batch(64, rng);
  for (auto _ : state) {
    const Status s = batch.insert_into(rb);
    benchmark::DoNotOptimize(s);
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()) * 64);
  memory_counters(state, heap);
}
BENCHMARK(BM_replay_insert_prioritized);

void BM_replay_sample_uniform(benchmark::State& state) {
  ReplayBuffer rb(bench_config(false));
  Rng rng(2);
  fill(rb, rng);
  Batch b;
  for (auto _ : state) {
    const Status s = rb.sample(256, rng, b, 0ms);
    benchmark::DoNotOptimize(s);
    benchmark::DoNotOptimize(b.obs.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()) * 256);
}
BENCHMARK(BM_replay_sample_uniform);

void set_random_priorities(ReplayBuffer& rb, Rng& rng) {
  std::vector<std::uint64_t> idx(kCapacity);
  std::vector<double> p(kCapacity);
  for (std::size_t i = 0; i < kCapacity; ++i) {
    idx[i] = i;
    p[i] = 1e-3 + rng.uniform01() * 10.0;
  }
  rb.update_priorities(idx, p);
}

void BM_replay_sample_prioritized(benchmark::State& state) {
  ReplayBuffer rb(bench_config(true));
  Rng rng(3);
  fill(rb, rng);
  set_random_priorities(rb, rng);
  Batch b;
  for (auto _ : state) {
    const Status s = rb.sample(256, rng, b, 0ms);
    benchmark::DoNotOptimize(s);
    benchmark::DoNotOptimize(b.obs.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()) * 256);
}
BENCHMARK(BM_replay_sample_prioritized);

// The learner's prioritized step: sample 256, then write back 256 new priorities.
void BM_replay_sample_update_prioritized(benchmark::State& state) {
  ReplayBuffer rb(bench_config(true));
  Rng rng(4);
  fill(rb, rng);
  set_random_priorities(rb, rng);
  Batch b;
  std::vector<double> p(256);
  for (auto _ : state) {
    rb.sample(256, rng, b, 0ms);
    for (auto& x : p) x = 1e-3 + rng.uniform01();
    rb.update_priorities(b.index, p);
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()) * 256);
}
BENCHMARK(BM_replay_sample_update_prioritized);

void BM_sum_tree_update(benchmark::State& state) {
  SumTree t(kCapacity);
  Rng rng(5);
  for (std::size_t i = 0; i < kCapacity; ++i) t.set(i, rng.uniform01());
  for (auto _ : state) {
    t.set(static_cast<std::size_t>(rng.uniform_index(kCapacity)), rng.uniform01());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()));
}
BENCHMARK(BM_sum_tree_update);

// Replay snapshots of a full 1e6 buffer (what skyforge_replay and trainer checkpoints write):
// the copy out of the buffer (the part that holds its lock), the sealed bytes (CRC-32C and
// protobuf), and parsing plus restoring them. items_per_second counts transitions.
void BM_replay_snapshot_copy(benchmark::State& state) {
  ReplayBuffer rb(bench_config(state.range(0) != 0));
  Rng rng(6);
  fill(rb, rng);
  for (auto _ : state) {
    auto st = rb.save_state();
    benchmark::DoNotOptimize(st);
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * kCapacity));
}
BENCHMARK(BM_replay_snapshot_copy)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

void BM_replay_snapshot_seal(benchmark::State& state) {
  ReplayBuffer rb(bench_config(false));
  Rng rng(7);
  fill(rb, rng);
  const auto st = rb.save_state();
  std::size_t bytes = 0;
  for (auto _ : state) {
    const std::string sealed = skyforge::seal_checkpoint("replay", st);
    bytes = sealed.size();
    benchmark::DoNotOptimize(sealed.data());
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * kCapacity));
  state.counters["MB"] = static_cast<double>(bytes) / 1e6;
}
BENCHMARK(BM_replay_snapshot_seal)->Unit(benchmark::kMillisecond);

void BM_replay_snapshot_restore(benchmark::State& state) {
  ReplayBuffer rb(bench_config(false));
  Rng rng(8);
  fill(rb, rng);
  const std::string sealed = skyforge::seal_checkpoint("replay", rb.save_state());
  ReplayBuffer target(bench_config(false));
  for (auto _ : state) {
    skyforge::config::ReplayState st;
    skyforge::open_checkpoint(sealed, "replay", st, "bench");
    target.restore_state(st);
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * kCapacity));
}
BENCHMARK(BM_replay_snapshot_restore)->Unit(benchmark::kMillisecond);

// The streamed snapshot skyforge_replay writes and reloads (save_header + save_chunk of
// 8192-slot ranges, each serialised into one reused buffer; restore_begin/chunk/end from the
// chunks): what it costs without the disk, and the most it holds beside the buffer at a time
// (counter extra_MB: one chunk and its bytes, against the whole state the flat path copies).
constexpr std::uint64_t kChunkSlots = 8192;

void BM_replay_snapshot_stream_out(benchmark::State& state) {
  ReplayBuffer rb(bench_config(state.range(0) != 0));
  Rng rng(9);
  fill(rb, rng);
  skyforge::config::ReplayChunk chunk;
  std::string bytes;
  std::size_t extra = 0;
  for (auto _ : state) {
    const auto head = rb.save_header();
    for (std::uint64_t first = 0; first < head.size(); first += kChunkSlots) {
      rb.save_chunk(first, std::min(kChunkSlots, head.size() - first), chunk);
      bytes.clear();
      chunk.AppendToString(&bytes);
      extra = std::max(extra, bytes.size() + chunk.SpaceUsedLong());
      benchmark::DoNotOptimize(bytes.data());
    }
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * kCapacity));
  state.counters["extra_MB"] = static_cast<double>(extra) / 1e6;
}
BENCHMARK(BM_replay_snapshot_stream_out)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

void BM_replay_snapshot_stream_in(benchmark::State& state) {
  ReplayBuffer rb(bench_config(false));
  Rng rng(10);
  fill(rb, rng);
  const auto head = rb.save_header();
  std::vector<std::string> chunks;  // the serialised chunks, as they lie in the file
  skyforge::config::ReplayChunk chunk;
  for (std::uint64_t first = 0; first < head.size(); first += kChunkSlots) {
    rb.save_chunk(first, std::min(kChunkSlots, head.size() - first), chunk);
    chunks.push_back(chunk.SerializeAsString());
  }
  ReplayBuffer target(bench_config(false));
  for (auto _ : state) {
    target.restore_begin(head);
    for (const auto& c : chunks) {
      chunk.Clear();
      chunk.ParseFromString(c);
      target.restore_chunk(chunk);
    }
    target.restore_end();
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * kCapacity));
}
BENCHMARK(BM_replay_snapshot_stream_in)->Unit(benchmark::kMillisecond);

void BM_sum_tree_find(benchmark::State& state) {
  SumTree t(kCapacity);
  Rng rng(6);
  for (std::size_t i = 0; i < kCapacity; ++i) t.set(i, rng.uniform01());
  const double total = t.total();
  for (auto _ : state) benchmark::DoNotOptimize(t.find(rng.uniform01() * total));
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()));
}
BENCHMARK(BM_sum_tree_find);

}  // namespace
