// Neural-network kernels: batched forward / forward+backward of the paper's actor and critic
// and the small preset, single-sample inference, and the flat-vector optimiser steps.
//
// items_per_second counts samples (batch columns). GFLOP/s counts 2*in*out flops per layer
// per sample for the forward pass and twice that for the backward pass (dW and dx products;
// the benchmark requests dx so the count is exact). BM_fma_peak is this core's single-thread
// fused-multiply-add peak, measured the same way, to read the others against.
#include <benchmark/benchmark.h>

#include <Eigen/Core>
#include <vector>

#include "skyforge/common/rng.h"
#include "skyforge/nn/mlp.h"

namespace skyforge::nn {
namespace {

const MlpSpec kCritic{16, {400, 300}, 1, Output::kLinear};  // paper critic: (s, a) -> Q
const MlpSpec kActor{13, {400, 300}, 3, Output::kTanh};     // paper actor: s -> a
const MlpSpec kSmall{16, {64, 64}, 1, Output::kLinear};     // small preset critic
const MlpSpec kSmallActor{13, {64, 64}, 3, Output::kTanh};  // small preset actor

double forward_flops_per_sample(const Mlp& net) {
  double f = 0;
  for (int l = 0; l < net.num_layers(); ++l) f += 2.0 * net.layer_in(l) * net.layer_out(l);
  return f;
}

Mlp make_net(const MlpSpec& spec) {
  Mlp net(spec);
  Rng rng(1);
  net.init(rng);
  return net;
}

Matrix random_matrix(Eigen::Index rows, Eigen::Index cols, std::uint64_t seed) {
  Rng rng(seed);
  Matrix m(rows, cols);
  for (Eigen::Index i = 0; i < m.size(); ++i) m.data()[i] = static_cast<float>(rng.normal());
  return m;
}

void set_counters(benchmark::State& state, double samples_per_iter, double flops_per_iter) {
  const auto iters = static_cast<double>(state.iterations());
  state.SetItemsProcessed(static_cast<std::int64_t>(iters * samples_per_iter));
  state.counters["GFLOP/s"] = benchmark::Counter(iters * flops_per_iter * 1e-9, benchmark::Counter::kIsRate);
}

void BM_mlp_forward(benchmark::State& state, const MlpSpec& spec) {
  const Mlp net = make_net(spec);
  const Eigen::Index batch = state.range(0);
  const Matrix x = random_matrix(spec.inputs, batch, 2);
  Workspace ws;
  net.forward(x, ws);  // size the workspace
  for (auto _ : state) {
    net.forward(x, ws);
    benchmark::DoNotOptimize(ws.output().data());
    benchmark::ClobberMemory();
  }
  const auto b = static_cast<double>(batch);
  set_counters(state, b, b * forward_flops_per_sample(net));
}

void BM_mlp_forward_backward(benchmark::State& state, const MlpSpec& spec) {
  const Mlp net = make_net(spec);
  const Eigen::Index batch = state.range(0);
  const Matrix x = random_matrix(spec.inputs, batch, 2);
  const Matrix dy = random_matrix(spec.outputs, batch, 3);
  std::vector<float> grad(net.num_params(), 0.0f);
  Matrix dx;
  Workspace ws;
  net.forward(x, ws);
  net.backward(ws, dy, grad, &dx);
  for (auto _ : state) {
    net.forward(x, ws);
    net.backward(ws, dy, grad, &dx);
    benchmark::DoNotOptimize(grad.data());
    benchmark::DoNotOptimize(dx.data());
    benchmark::ClobberMemory();
  }
  const auto b = static_cast<double>(batch);
  set_counters(state, b, 3.0 * b * forward_flops_per_sample(net));
}

void BM_mlp_forward_one(benchmark::State& state, const MlpSpec& spec) {
  const Mlp net = make_net(spec);
  const Matrix x = random_matrix(spec.inputs, 1, 2);
  std::vector<float> out(static_cast<std::size_t>(spec.outputs));
  const std::span<const float> in(x.data(), static_cast<std::size_t>(spec.inputs));
  net.forward_one(in, out);
  for (auto _ : state) {
    net.forward_one(in, out);
    benchmark::DoNotOptimize(out.data());
    benchmark::ClobberMemory();
  }
  set_counters(state, 1.0, forward_flops_per_sample(net));
}

#define SKYFORGE_NET_BENCH(fn)                                                  \
  BENCHMARK_CAPTURE(fn, critic_16_400_300_1, kCritic)->Arg(1)->Arg(256);        \
  BENCHMARK_CAPTURE(fn, actor_13_400_300_3, kActor)->Arg(1)->Arg(256);          \
  BENCHMARK_CAPTURE(fn, small_16_64_64_1, kSmall)->Arg(1)->Arg(256)

SKYFORGE_NET_BENCH(BM_mlp_forward);
SKYFORGE_NET_BENCH(BM_mlp_forward_backward);
BENCHMARK_CAPTURE(BM_mlp_forward_one, actor_13_400_300_3, kActor);
BENCHMARK_CAPTURE(BM_mlp_forward_one, small_actor_13_64_64_3, kSmallActor);

// Flat-vector steps on the paper critic's parameter count (127,401).
std::size_t critic_params() { return Mlp(kCritic).num_params(); }

void BM_adam_step(benchmark::State& state) {
  const std::size_t n = critic_params();
  std::vector<float> params(n), grad(n);
  Rng rng(4);
  for (std::size_t i = 0; i < n; ++i) {
    params[i] = static_cast<float>(rng.normal());
    grad[i] = static_cast<float>(rng.normal(0.0, 1e-2));
  }
  Adam adam(n, AdamConfig{});
  for (auto _ : state) {
    adam.step(params, grad);
    benchmark::DoNotOptimize(params.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()) * static_cast<std::int64_t>(n));
  state.counters["params"] = static_cast<double>(n);
}
BENCHMARK(BM_adam_step);

void BM_clip_grad_norm(benchmark::State& state) {
  const std::size_t n = critic_params();
  std::vector<float> grad(n, 1e-3f);
  for (auto _ : state) {
    benchmark::DoNotOptimize(clip_grad_norm(grad, 1e9f));  // measures the norm; never scales
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()) * static_cast<std::int64_t>(n));
}
BENCHMARK(BM_clip_grad_norm);

void BM_soft_update(benchmark::State& state) {
  const std::size_t n = critic_params();
  std::vector<float> target(n, 1.0f), online(n, 2.0f);
  for (auto _ : state) {
    soft_update(target, online, 5e-3f);
    benchmark::DoNotOptimize(target.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()) * static_cast<std::int64_t>(n));
}
BENCHMARK(BM_soft_update);

// Single-core FMA peak for this build's vector width: 16 independent accumulator chains
// (enough to cover FMA latency x throughput on current cores), no memory traffic.
void BM_fma_peak(benchmark::State& state) {
  using Packet = Eigen::internal::packet_traits<float>::type;
  constexpr int kLanes = static_cast<int>(sizeof(Packet) / sizeof(float));
  constexpr int kChains = 16;
  constexpr int kSteps = 1024;
  Packet acc[kChains];
  for (int i = 0; i < kChains; ++i) acc[i] = Eigen::internal::pset1<Packet>(static_cast<float>(i));
  Packet a = Eigen::internal::pset1<Packet>(0.999f), b = Eigen::internal::pset1<Packet>(1e-4f);
  benchmark::DoNotOptimize(a);
  benchmark::DoNotOptimize(b);
  for (auto _ : state) {
    for (int s = 0; s < kSteps; ++s) {
      for (int i = 0; i < kChains; ++i) acc[i] = Eigen::internal::pmadd(acc[i], a, b);
    }
    for (int i = 0; i < kChains; ++i) benchmark::DoNotOptimize(acc[i]);
  }
  const double flops = 2.0 * kLanes * kChains * kSteps;
  state.counters["GFLOP/s"] = benchmark::Counter(static_cast<double>(state.iterations()) * flops * 1e-9,
                                                 benchmark::Counter::kIsRate);
  state.counters["lanes"] = kLanes;
}
BENCHMARK(BM_fma_peak);

}  // namespace
}  // namespace skyforge::nn
