// Simulator throughput: environment steps per second for both vehicle models, single and
// batched, and the guidance model's raw step, in the paper arm (one step = 0.01 s of flight,
// 10 substeps). The Skyforge arm steps 0.04 s with 40 substeps: four times the work per step.
// Run: build/release/tests/bench_sim --benchmark_min_time=1
#include <benchmark/benchmark.h>

#include "skyforge/common/config.h"
#include "skyforge/sim/batch_env.h"
#include "skyforge/sim/guidance_model.h"

namespace {

using namespace skyforge;

config::Experiment cfg_for(bool rotor) {
  // C4 puts every random source (wind, gusts, noise, payload) in the loop.
  return resolve_experiment("arm: PAPER", "bench", {rotor ? "sim { model: ROTOR }" : "sim { model: GUIDANCE }",
                                          "curriculum { start_stage: 3 }"});
}

void BM_guidance_model_step(benchmark::State& state) {
  const auto cfg = cfg_for(false);
  sim::GuidanceModel model(cfg.sim());
  sim::VehicleState s;
  sim::StepInputs in;
  in.mass = 0.1;
  model.reset(sim::Vec3(0, 0, 2), 0.0, 0.1, s);
  sim::AttitudeCommand c{0.01, -0.01, 0.0, 0.981};
  for (auto _ : state) {
    model.step(c, in, s);
    benchmark::DoNotOptimize(s.position);
    if (s.position.norm() > 100) model.reset(sim::Vec3(0, 0, 2), 0.0, 0.1, s);
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["substeps_per_second"] =
      benchmark::Counter(static_cast<double>(state.iterations()) * cfg.sim().substeps(), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_guidance_model_step);

// Batched environment step (full MDP: wind, deposition, reward, termination, noisy
// observation, auto-reset); items = environment steps.
void env_step(benchmark::State& state, bool rotor) {
  const auto cfg = cfg_for(rotor);
  const auto n = static_cast<std::size_t>(state.range(0));
  sim::BatchEnv env(cfg, n, 1);
  Rng rng(3);
  std::vector<float> actions(n * 3);
  for (std::size_t i = 0; i < n; ++i) {
    actions[i * 3 + 0] = static_cast<float>(rng.uniform(-0.02, 0.02));
    actions[i * 3 + 1] = static_cast<float>(rng.uniform(-0.02, 0.02));
    actions[i * 3 + 2] = -0.80f;
  }
  sim::BatchStep out;
  for (auto _ : state) {
    env.step(actions, out);
    benchmark::DoNotOptimize(out.next_obs.data());
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(n));
}
void BM_env_step_guidance(benchmark::State& state) { env_step(state, false); }
void BM_env_step_rotor(benchmark::State& state) { env_step(state, true); }
BENCHMARK(BM_env_step_guidance)->Arg(1)->Arg(16)->Arg(256);
BENCHMARK(BM_env_step_rotor)->Arg(1)->Arg(16)->Arg(256);

}  // namespace
