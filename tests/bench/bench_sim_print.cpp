// The printing task's hot paths (sim/reference.h, sim/print.h, the environment's print step):
//  - BM_reference_at: the reference's time law, samples per second (a printing step takes six:
//    the step's two ends, the observation's now and two look-ahead points, the target);
//  - BM_env_step_print: the batched environment on deploy/configs/print.pbtxt's task (the Skyforge
//    arm's rotor plant, 40 substeps per step, C4's wind and noise, random training parts, resets
//    included), flying the payload-tuned PID as the base of a zero residual; items = env steps;
//  - BM_deposition: evaluate_deposition of a ten-layer box wall's bead (15.8 m, sampled every
//    millimetre); items = millimetres of bead.
// Run: build/release/tests/bench_sim --benchmark_filter=print\|reference\|deposition
#include <benchmark/benchmark.h>

#include "skyforge/common/config.h"
#include "skyforge/sim/batch_env.h"
#include "skyforge/sim/print.h"
#include "skyforge/sim/print_task.h"

#ifndef SKYFORGE_PRINT_CONFIG
#error "SKYFORGE_PRINT_CONFIG (deploy/configs/print.pbtxt) must be defined by the build"
#endif

namespace {

using namespace skyforge;

// A box wall as slicers write it: 10 layers of a 0.4 m square, 0.3 mm apart at scale 10.
sim::Toolpath box(double side = 0.4, int layers = 10) {
  std::string g = "G21\nG90\nM82\n";
  double e = 0.0;
  for (int l = 0; l < layers; ++l) {
    g += "G1 Z" + std::to_string(0.003 * (l + 1)) + " F600\nG1 X0 Y0 F6000\n";
    const double pts[4][2] = {{side, 0}, {side, side}, {0, side}, {0, 0}};
    for (const auto& p : pts) {
      e += side;
      g += "G1 X" + std::to_string(p[0]) + " Y" + std::to_string(p[1]) + " E" + std::to_string(e) + " F12\n";
    }
  }
  sim::ToolpathOptions o;
  o.scale = 1000.0;  // metres, F in metres per minute
  return sim::parse_gcode_text(g, o, "box.gcode");
}

void BM_reference_at(benchmark::State& state) {
  const auto cfg = load_experiment(SKYFORGE_PRINT_CONFIG, {});
  const auto ep = sim::part_episode(box(), cfg.print());
  const double T = ep->reference.duration();
  double t = 0.0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(ep->reference.at(t));
    t += 0.0137;
    if (t > T) t -= T;
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_reference_at);

void BM_env_step_print(benchmark::State& state) {
  const auto cfg = load_experiment(SKYFORGE_PRINT_CONFIG, {"env { residual_base: BASE_PID_PAYLOAD }"});
  const auto n = static_cast<std::size_t>(state.range(0));
  sim::BatchEnv env(cfg, n, 1);
  const std::vector<float> zero(n * sim::kActionDim, 0.0f);
  sim::BatchStep out;
  for (auto _ : state) {
    env.step(zero, out);
    benchmark::DoNotOptimize(out.next_obs.data());
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(n));
}
BENCHMARK(BM_env_step_print)->Arg(1)->Arg(16);

void BM_deposition(benchmark::State& state) {
  const sim::Toolpath p = box();
  std::vector<sim::BeadSegment> bead;  // the design moved 3 mm sideways, in 8 mm steps
  double length = 0.0;
  for (const auto& s : p.segments) {
    if (!s.extruding) continue;
    const int k = std::max(1, static_cast<int>(std::ceil(s.length() / 0.008)));
    for (int j = 0; j < k; ++j) {
      sim::BeadSegment b;
      b.a = s.start + (s.end - s.start) * (static_cast<double>(j) / k) + sim::Vec3(0, 0.003, 0);
      b.b = s.start + (s.end - s.start) * (static_cast<double>(j + 1) / k) + sim::Vec3(0, 0.003, 0);
      b.layer = s.layer;
      b.design_kg_per_m = 0.0025;
      b.mass = 0.0025 * (b.b - b.a).norm();
      length += (b.b - b.a).norm();
      bead.push_back(b);
    }
  }
  for (auto _ : state) benchmark::DoNotOptimize(sim::evaluate_deposition(p, bead));
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(length * 1000.0));
}
BENCHMARK(BM_deposition);

}  // namespace
