// Learner throughput: TD3 and DDPG updates per second at batch 256 for the paper's 400-300
// networks and the small 64-64 preset (the paper arm's update: policy delay 1), with the
// achieved GFLOP/s, next to this core's measured single-precision FMA peak (BM_fma_peak); and
// the Skyforge arm's update (64-64, batch 128, 19 observations, policy delay 2) on one and two
// threads (agent.threads: the twin critics side by side).
// Run: build/release/tests/bench_learner --benchmark_min_time=2
#include <benchmark/benchmark.h>
#include <immintrin.h>

#include <cstdio>
#include <cstring>

#include "skyforge/common/config.h"
#include "skyforge/learner/td3.h"
#include "skyforge/sim/env.h"

namespace {

using namespace skyforge;

// Flops of one forward pass per sample: 2 * in * out per layer.
double forward_flops(int in, const std::vector<int>& hidden, int out) {
  double f = 0;
  int prev = in;
  for (int h : hidden) {
    f += 2.0 * prev * h;
    prev = h;
  }
  return f + 2.0 * prev * out;
}

// One mini-batch of uniform [-1, 1] observations, actions and rewards, no terminals.
replay::Batch random_batch(std::size_t n, int obs, int act) {
  Rng rng(2);
  replay::Batch b;
  b.resize(n, obs, act);
  for (auto* v : {&b.obs, &b.next_obs, &b.action, &b.reward})
    for (float& x : *v) x = static_cast<float>(rng.uniform(-1, 1));
  for (float& d : b.done) d = 0.0f;
  b.weight.clear();
  return b;
}

void td3_update(benchmark::State& state, const char* algorithm, int width1, int width2) {
  char text[256];
  std::snprintf(text, sizeof text,
                "arm: PAPER agent { algorithm: %s actor_hidden: [%d, %d] critic_hidden: [%d, %d] batch_size: 256 }", algorithm,
                width1, width2, width1, width2);
  const auto cfg = resolve_experiment(text, "bench");
  const int obs = 13, act = 3;
  learner::Td3 agent(cfg.agent(), obs, act, 1);
  const auto b = random_batch(256, obs, act);
  for (auto _ : state) {
    auto st = agent.update(b);
    benchmark::DoNotOptimize(st.critic_loss);
  }
  // Per sample: TD3 = target actor fwd + 2 target critic fwd + 2 x critic (fwd + bwd)
  // + actor fwd + critic fwd + critic bwd (to the input) + actor bwd, with bwd ~ 2 x fwd:
  // 4 Fa + 11 Fc. DDPG (one critic): 4 Fa + 7 Fc.
  const double fa = forward_flops(obs, {width1, width2}, act), fc = forward_flops(obs + act, {width1, width2}, 1);
  const double per_update = 256.0 * (std::strcmp(algorithm, "TD3") == 0 ? 4 * fa + 11 * fc : 4 * fa + 7 * fc);
  state.SetItemsProcessed(state.iterations());
  state.counters["GFLOPS"] = benchmark::Counter(per_update * static_cast<double>(state.iterations()) * 1e-9,
                                                benchmark::Counter::kIsRate);
}

void BM_td3_update_400_300(benchmark::State& s) { td3_update(s, "TD3", 400, 300); }
void BM_td3_update_64_64(benchmark::State& s) { td3_update(s, "TD3", 64, 64); }
void BM_td3_update_256_256(benchmark::State& s) { td3_update(s, "TD3", 256, 256); }
void BM_ddpg_update_400_300(benchmark::State& s) { td3_update(s, "DDPG", 400, 300); }
void BM_ddpg_update_64_64(benchmark::State& s) { td3_update(s, "DDPG", 64, 64); }
BENCHMARK(BM_td3_update_400_300)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_td3_update_64_64)->Unit(benchmark::kMicrosecond)->UseRealTime();
BENCHMARK(BM_td3_update_256_256)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_ddpg_update_400_300)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_ddpg_update_64_64)->Unit(benchmark::kMicrosecond)->UseRealTime();

// The Skyforge arm's update as td3_small trains it, on agent.threads threads.
void BM_td3_update_skyforge(benchmark::State& state) {
  const auto threads = state.range(0);
  const auto cfg = resolve_experiment("agent { threads: " + std::to_string(threads) + " }", "bench");
  const int obs = sim::EnvModel(cfg).obs_dim(), act = sim::kActionDim;
  const auto batch = static_cast<std::size_t>(cfg.agent().batch_size());
  learner::Td3 agent(cfg.agent(), obs, act, 1);
  const auto b = random_batch(batch, obs, act);
  for (auto _ : state) {
    auto st = agent.update(b);
    benchmark::DoNotOptimize(st.critic_loss);
  }
  state.SetItemsProcessed(state.iterations());
  state.SetLabel("batch " + std::to_string(batch) + ", policy delay " + std::to_string(cfg.agent().policy_delay()));
}
BENCHMARK(BM_td3_update_skyforge)->ArgName("threads")->Arg(1)->Arg(2)->Unit(benchmark::kMicrosecond)->UseRealTime();

// Single-core single-precision FMA peak: many independent vector FMA chains, widest ISA built.
void BM_fma_peak(benchmark::State& state) {
#if defined(__AVX512F__)
  using V = __m512;
  constexpr int kLanes = 16;
  auto fma = [](V a, V b, V c) { return _mm512_fmadd_ps(a, b, c); };
  auto set1 = [](float x) { return _mm512_set1_ps(x); };
#elif defined(__FMA__)
  using V = __m256;
  constexpr int kLanes = 8;
  auto fma = [](V a, V b, V c) { return _mm256_fmadd_ps(a, b, c); };
  auto set1 = [](float x) { return _mm256_set1_ps(x); };
#else
  state.SkipWithError("built without FMA (configure with SKYFORGE_NATIVE=ON)");
  return;
#endif
#if defined(__AVX512F__) || defined(__FMA__)
  constexpr int kChains = 12, kReps = 1000;
  V acc[kChains];
  for (int i = 0; i < kChains; ++i) acc[i] = set1(0.001f * static_cast<float>(i));
  const V a = set1(0.999999f), b = set1(1e-7f);
  for (auto _ : state) {
    for (int r = 0; r < kReps; ++r)
      for (int i = 0; i < kChains; ++i) acc[i] = fma(acc[i], a, b);
    benchmark::DoNotOptimize(acc);
  }
  const double flops = 2.0 * kLanes * kChains * kReps;
  state.counters["GFLOPS"] = benchmark::Counter(flops * static_cast<double>(state.iterations()) * 1e-9,
                                                benchmark::Counter::kIsRate);
  state.SetItemsProcessed(state.iterations() * kChains * kReps);
#endif
}
BENCHMARK(BM_fma_peak)->UseRealTime();

}  // namespace
