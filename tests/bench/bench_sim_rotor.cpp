// RotorModel throughput. Every case reports items_per_second = RK4 substeps per second (one
// substep = four evaluations of the 17-state right-hand side), single thread.
//   BM_rotor_rk4_substep          the integrator alone, fixed PWM
//   BM_rotor_control_and_substep  inner attitude loop + mixer + one substep (what step() repeats)
//   BM_rotor_step                 full VehicleModel::step (sim.substeps substeps + bookkeeping)
#include <benchmark/benchmark.h>

#include <cmath>

#include "skyforge/common/config.h"
#include "skyforge/sim/rotor_model.h"

namespace skyforge::sim {
namespace {

struct RotorFixture {
  config::Sim sim =
      load_experiment("", {"arm: PAPER", "sim { model: ROTOR airframe { preset: \"paper_100g\" } }"}).sim();
  RotorModel model{sim};
  double mass = sim.airframe().mass();
  StepInputs in;
  VehicleState state;

  RotorFixture() {
    in.mass = mass;
    in.wind = Vec3(1.0, -0.5, 0.0);  // non-zero air-relative speed: the drag term is exercised
    model.reset(Vec3(0, 0, 1), 0.0, mass, state);
  }
  // A tilted, yawing command that the closed loop holds without diverging.
  AttitudeCommand command() const {
    return {0.1, -0.1, 0.2, mass * sim.gravity() / std::cos(0.14)};
  }
};

void BM_rotor_rk4_substep(benchmark::State& bs) {
  RotorFixture f;
  const std::array<double, 4> pwm = f.state.motor_pwm;  // hover: the state stays bounded
  const double h = f.model.dt() / f.model.substeps();
  for (auto _ : bs) {
    f.model.substep(pwm, f.in, h, f.state);
    benchmark::DoNotOptimize(f.state);
  }
  bs.SetItemsProcessed(bs.iterations());
}
BENCHMARK(BM_rotor_rk4_substep);

void BM_rotor_control_and_substep(benchmark::State& bs) {
  RotorFixture f;
  const AttitudeCommand cmd = f.command();
  const double h = f.model.dt() / f.model.substeps();
  for (auto _ : bs) {
    const std::array<double, 4> pwm = f.model.control(cmd, 6.5, h, f.state);
    f.model.substep(pwm, f.in, h, f.state);
    benchmark::DoNotOptimize(f.state);
  }
  bs.SetItemsProcessed(bs.iterations());
}
BENCHMARK(BM_rotor_control_and_substep);

void BM_rotor_step(benchmark::State& bs) {
  RotorFixture f;
  const AttitudeCommand cmd = f.command();
  for (auto _ : bs) {
    f.model.step(cmd, f.in, f.state);
    benchmark::DoNotOptimize(f.state);
  }
  bs.SetItemsProcessed(bs.iterations() * f.model.substeps());
  bs.counters["substeps_per_step"] = f.model.substeps();
}
BENCHMARK(BM_rotor_step);

}  // namespace
}  // namespace skyforge::sim
