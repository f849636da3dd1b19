#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <iostream>
#include <stdexcept>
#include <string>
#include <vector>

#include "skyforge/common/rng.h"
#include "skyforge/nn/mlp.h"

// Heap-allocation counter for the steady-state checks below: malloc interposed in this test
// binary (glibc; operator new and Eigen's aligned allocator both end in malloc). Not under
// sanitizers, which interpose malloc themselves.
#if defined(__GLIBC__) && !defined(__SANITIZE_ADDRESS__) && !defined(__SANITIZE_THREAD__)
#define SKYFORGE_COUNT_MALLOC 1
#include <atomic>
namespace {
std::atomic<long> g_mallocs{0};
}  // namespace
extern "C" void* __libc_malloc(std::size_t size);
extern "C" void* malloc(std::size_t size) {
  g_mallocs.fetch_add(1, std::memory_order_relaxed);
  return __libc_malloc(size);
}
#endif

namespace skyforge::nn {
namespace {

using MatrixD = Eigen::MatrixXd;

Matrix random_matrix(Rng& rng, Eigen::Index rows, Eigen::Index cols, double std = 1.0) {
  Matrix m(rows, cols);
  for (Eigen::Index j = 0; j < cols; ++j)
    for (Eigen::Index i = 0; i < rows; ++i) m(i, j) = static_cast<float>(rng.normal(0.0, std));
  return m;
}

// Independent reference forward pass in double, written straight from the documented layout
// (W_l column-major out x in, then b_l; ReLU hidden, tanh/linear output), with plain loops.
MatrixD reference_forward(const Mlp& net, const std::vector<double>& p, const MatrixD& x) {
  MatrixD a = x;
  std::size_t off = 0;
  for (int l = 0; l < net.num_layers(); ++l) {
    const int in = net.layer_in(l), out = net.layer_out(l);
    MatrixD z(out, a.cols());
    for (Eigen::Index s = 0; s < a.cols(); ++s) {
      for (int o = 0; o < out; ++o) {
        double acc = p[off + static_cast<std::size_t>(out) * static_cast<std::size_t>(in) + static_cast<std::size_t>(o)];
        for (int i = 0; i < in; ++i) {
          acc += p[off + static_cast<std::size_t>(i) * static_cast<std::size_t>(out) + static_cast<std::size_t>(o)] *
                 a(i, s);
        }
        const bool last = l == net.num_layers() - 1;
        if (!last) acc = std::max(acc, 0.0);
        if (last && net.spec().output == Output::kTanh) acc = std::tanh(acc);
        z(o, s) = acc;
      }
    }
    a = z;
    off += static_cast<std::size_t>(out) * static_cast<std::size_t>(in) + static_cast<std::size_t>(out);
  }
  return a;
}

std::vector<double> params_double(const Mlp& net) {
  return std::vector<double>(net.params().begin(), net.params().end());
}

double rel_err(double a, double b) {
  const double den = std::max({std::abs(a), std::abs(b), 1e-6});
  return std::abs(a - b) / den;
}

struct GradCheckResult {
  double max_rel_param = 0.0;
  double max_rel_input = 0.0;
  double max_rel_forward = 0.0;
};

// Analytic gradients (float, Mlp::backward) of L = sum(c .* y) against central differences of
// the double-precision reference forward at the same (float-representable) parameters.
GradCheckResult grad_check(const MlpSpec& spec, Eigen::Index batch, std::uint64_t seed) {
  Mlp net(spec);
  Rng rng(seed);
  net.init(rng);
  const Matrix x = random_matrix(rng, spec.inputs, batch);
  const Matrix c = random_matrix(rng, spec.outputs, batch);
  const MatrixD xd = x.cast<double>(), cd = c.cast<double>();

  Workspace ws;
  net.forward(x, ws);
  std::vector<float> grad(net.num_params(), 0.0f);
  Matrix dx;
  net.backward(ws, c, grad, &dx);

  GradCheckResult r;
  std::vector<double> p = params_double(net);
  const MatrixD y_ref = reference_forward(net, p, xd);
  for (Eigen::Index j = 0; j < batch; ++j)
    for (Eigen::Index i = 0; i < spec.outputs; ++i)
      r.max_rel_forward = std::max(r.max_rel_forward, rel_err(ws.output()(i, j), y_ref(i, j)));

  auto loss = [&](const std::vector<double>& pp, const MatrixD& xx) {
    return (reference_forward(net, pp, xx).array() * cd.array()).sum();
  };
  const double eps = 1e-6;
  for (std::size_t k = 0; k < p.size(); ++k) {
    const double saved = p[k];
    p[k] = saved + eps;
    const double lp = loss(p, xd);
    p[k] = saved - eps;
    const double lm = loss(p, xd);
    p[k] = saved;
    const double fd = (lp - lm) / (2 * eps);
    r.max_rel_param = std::max(r.max_rel_param, rel_err(grad[k], fd));
  }
  for (Eigen::Index j = 0; j < batch; ++j) {
    for (Eigen::Index i = 0; i < spec.inputs; ++i) {
      MatrixD xp = xd, xm = xd;
      xp(i, j) += eps;
      xm(i, j) -= eps;
      const double fd = (loss(p, xp) - loss(p, xm)) / (2 * eps);
      r.max_rel_input = std::max(r.max_rel_input, rel_err(dx(i, j), fd));
    }
  }
  return r;
}

void expect_grads_ok(const MlpSpec& spec, Eigen::Index batch, const char* name) {
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    const GradCheckResult r = grad_check(spec, batch, seed);
    std::cout << "[grad-check] " << name << " batch=" << batch << " seed=" << seed
              << " max_rel_err params=" << r.max_rel_param << " input=" << r.max_rel_input
              << " forward-vs-double=" << r.max_rel_forward << "\n";
    EXPECT_LT(r.max_rel_param, 1e-3) << name << " seed " << seed;
    EXPECT_LT(r.max_rel_input, 1e-3) << name << " seed " << seed;
    EXPECT_LT(r.max_rel_forward, 1e-4) << name << " seed " << seed;
  }
}

const MlpSpec kSmallLinear{5, {7, 6}, 3, Output::kLinear};
const MlpSpec kSmallTanh{5, {7, 6}, 3, Output::kTanh};

TEST(MlpSpec, RejectsInvalidSpecs) {
  EXPECT_THROW(Mlp(MlpSpec{0, {4}, 1, Output::kLinear}), std::invalid_argument);
  EXPECT_THROW(Mlp(MlpSpec{-3, {4}, 1, Output::kLinear}), std::invalid_argument);
  EXPECT_THROW(Mlp(MlpSpec{3, {4}, 0, Output::kLinear}), std::invalid_argument);
  EXPECT_THROW(Mlp(MlpSpec{3, {4, 0}, 1, Output::kLinear}), std::invalid_argument);
  EXPECT_THROW(Mlp(MlpSpec{3, {-1}, 1, Output::kTanh}), std::invalid_argument);
  try {
    Mlp bad(MlpSpec{3, {4, 0}, 1, Output::kLinear});
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("hidden layer 1"), std::string::npos) << e.what();
  }
  EXPECT_NO_THROW(Mlp(MlpSpec{3, {}, 2, Output::kLinear}));  // no hidden layer: affine map
}

TEST(Mlp, ParameterLayout) {
  const Mlp net(kSmallLinear);
  EXPECT_EQ(net.num_layers(), 3);
  EXPECT_EQ(net.num_params(), 5u * 7 + 7 + 7 * 6 + 6 + 6 * 3 + 3);
  EXPECT_EQ(net.weight_offset(0), 0u);
  EXPECT_EQ(net.bias_offset(0), 35u);
  EXPECT_EQ(net.weight_offset(1), 42u);
  EXPECT_EQ(net.bias_offset(1), 84u);
  EXPECT_EQ(net.weight_offset(2), 90u);
  EXPECT_EQ(net.bias_offset(2), 108u);
  EXPECT_EQ(net.layer_in(1), 7);
  EXPECT_EQ(net.layer_out(1), 6);
  for (float v : net.params()) EXPECT_EQ(v, 0.0f);  // zero until init()
}

// in 2 -> hidden 2 (ReLU) -> out 1. W0 is asymmetric so a row/column-major mix-up shows.
//   W0 = [1 -1; 2 1], b0 = [0.5, -1], W1 = [1 -2], b1 = 0.25
Mlp hand_net(Output out) {
  Mlp net(MlpSpec{2, {2}, 1, out});
  const std::vector<float> p = {1, 2, -1, 1,  // W0 column-major
                                0.5f, -1,     // b0
                                1, -2,        // W1
                                0.25f};       // b1
  std::copy(p.begin(), p.end(), net.params().begin());
  return net;
}

TEST(Mlp, KnownValueForward) {
  // x=(1,2):  z0=(1-2+0.5, 2+2-1)=(-0.5,3) -> relu (0,3)   -> y = 0 - 6 + 0.25 = -5.75
  // x=(3,-1): z0=(3+1+0.5, 6-1-1)=(4.5,4)  -> relu (4.5,4) -> y = 4.5 - 8 + 0.25 = -3.25
  // x=(-1,0): z0=(-1+0.5, -2-1)=(-0.5,-3)  -> relu (0,0)   -> y = 0.25
  Matrix x(2, 3);
  x << 1, 3, -1,  //
      2, -1, 0;
  const float expect[3] = {-5.75f, -3.25f, 0.25f};
  const Mlp lin = hand_net(Output::kLinear);
  Workspace ws;
  lin.forward(x, ws);
  ASSERT_EQ(ws.output().rows(), 1);
  ASSERT_EQ(ws.output().cols(), 3);
  for (int j = 0; j < 3; ++j) EXPECT_FLOAT_EQ(ws.output()(0, j), expect[j]);
  // Hidden activations (ReLU clipping visible).
  EXPECT_FLOAT_EQ(ws.act[1](0, 0), 0.0f);
  EXPECT_FLOAT_EQ(ws.act[1](1, 0), 3.0f);
  EXPECT_FLOAT_EQ(ws.act[1](0, 1), 4.5f);
  EXPECT_FLOAT_EQ(ws.act[1](1, 2), 0.0f);

  const Mlp th = hand_net(Output::kTanh);
  th.forward(x, ws);
  for (int j = 0; j < 3; ++j) EXPECT_NEAR(ws.output()(0, j), std::tanh(expect[j]), 1e-6);

  float out = 0;
  for (int j = 0; j < 3; ++j) {
    const float in[2] = {x(0, j), x(1, j)};
    lin.forward_one(in, std::span<float>(&out, 1));
    EXPECT_FLOAT_EQ(out, expect[j]);
  }
}

TEST(Mlp, KnownValueBackward) {
  // Linear hand net, x=(3,-1), dy=1: delta1 = 1; dW1 = a1^T = (4.5, 4); db1 = 1;
  // delta0 = W1^T * 1 = (1, -2) (both units active); dW0 = delta0 x^T = [3 -1; -6 2];
  // db0 = (1, -2); dx = W0^T delta0 = (1*1 + 2*-2, -1*1 + 1*-2) = (-3, -3).
  const Mlp net = hand_net(Output::kLinear);
  Matrix x(2, 1);
  x << 3, -1;
  Workspace ws;
  net.forward(x, ws);
  std::vector<float> g(net.num_params(), 0.0f);
  Matrix dx;
  net.backward(ws, Matrix::Ones(1, 1), g, &dx);
  const std::vector<float> expect = {3, -6, -1, 2, 1, -2, 4.5f, 4, 1};
  for (std::size_t k = 0; k < g.size(); ++k) EXPECT_FLOAT_EQ(g[k], expect[k]) << k;
  EXPECT_FLOAT_EQ(dx(0, 0), -3.0f);
  EXPECT_FLOAT_EQ(dx(1, 0), -3.0f);
  // x=(1,2): hidden unit 0 is clipped (z=-0.5), so its incoming weights get no gradient.
  x << 1, 2;
  net.forward(x, ws);
  std::fill(g.begin(), g.end(), 0.0f);
  net.backward(ws, Matrix::Ones(1, 1), g, nullptr);
  EXPECT_EQ(g[0], 0.0f);  // W0(0,0)
  EXPECT_EQ(g[2], 0.0f);  // W0(0,1)
  EXPECT_EQ(g[4], 0.0f);  // b0(0)
  EXPECT_FLOAT_EQ(g[1], -2.0f);  // W0(1,0) = delta(1) * x0 = -2 * 1
  EXPECT_FLOAT_EQ(g[3], -4.0f);  // W0(1,1) = -2 * 2
}

TEST(MlpGradient, LinearOutputSingleSample) { expect_grads_ok(kSmallLinear, 1, "linear"); }
TEST(MlpGradient, TanhOutputSingleSample) { expect_grads_ok(kSmallTanh, 1, "tanh"); }
TEST(MlpGradient, LinearOutputBatch) { expect_grads_ok(kSmallLinear, 6, "linear"); }
TEST(MlpGradient, TanhOutputBatch) { expect_grads_ok(kSmallTanh, 6, "tanh"); }
TEST(MlpGradient, NoHiddenLayer) { expect_grads_ok(MlpSpec{4, {}, 2, Output::kTanh}, 3, "affine-tanh"); }
TEST(MlpGradient, DeeperNet) { expect_grads_ok(MlpSpec{3, {9, 8, 5}, 2, Output::kLinear}, 4, "deep-linear"); }

// The same check through the float implementation itself (forward() in float, central
// differences with eps 1e-3, loss accumulated in double). Float rounding of the outputs puts
// ~2e-4 of absolute noise on these differences, so gradients far below the largest one are
// compared against 5% of the largest instead of their own size.
TEST(MlpGradient, FloatCentralDifferencesAgree) {
  for (const MlpSpec& spec : {kSmallLinear, kSmallTanh}) {
    Mlp net(spec);
    Rng rng(11);
    net.init(rng);
    const Matrix x = random_matrix(rng, spec.inputs, 4);
    const Matrix c = random_matrix(rng, spec.outputs, 4);
    Workspace ws;
    net.forward(x, ws);
    std::vector<float> grad(net.num_params(), 0.0f);
    net.backward(ws, c, grad, nullptr);
    auto loss = [&] {
      Workspace w2;
      net.forward(x, w2);
      return (w2.output().cast<double>().array() * c.cast<double>().array()).sum();
    };
    const float eps = 1e-3f;
    double max_rel = 0, max_abs_grad = 0;
    for (float g : grad) max_abs_grad = std::max(max_abs_grad, static_cast<double>(std::abs(g)));
    for (std::size_t k = 0; k < net.num_params(); ++k) {
      float& p = net.params()[k];
      const float saved = p;
      p = saved + eps;
      const double lp = loss();
      p = saved - eps;
      const double lm = loss();
      p = saved;
      const double h = static_cast<double>(saved + eps) - static_cast<double>(saved - eps);
      const double fd = (lp - lm) / h;
      const double den = std::max({std::abs(fd), static_cast<double>(std::abs(grad[k])), 0.05 * max_abs_grad});
      max_rel = std::max(max_rel, std::abs(fd - static_cast<double>(grad[k])) / den);
    }
    std::cout << "[grad-check] float-FD " << (spec.output == Output::kTanh ? "tanh" : "linear")
              << " max_rel_err=" << max_rel << "\n";
    EXPECT_LT(max_rel, 1e-2);
  }
}

TEST(MlpBackward, AddsIntoGrad) {
  Mlp net(kSmallTanh);
  Rng rng(5);
  net.init(rng);
  const Matrix x = random_matrix(rng, 5, 8);
  const Matrix dy = random_matrix(rng, 3, 8);
  Workspace ws;
  net.forward(x, ws);
  std::vector<float> once(net.num_params(), 0.0f);
  net.backward(ws, dy, once, nullptr);
  std::vector<float> twice(net.num_params(), 0.0f);
  net.backward(ws, dy, twice, nullptr);
  net.backward(ws, dy, twice, nullptr);
  std::vector<float> offset(net.num_params(), 1.5f);
  net.backward(ws, dy, offset, nullptr);
  double nonzero = 0;
  for (std::size_t k = 0; k < once.size(); ++k) {
    EXPECT_NEAR(twice[k], 2.0f * once[k], 1e-6f * (1.0f + std::abs(once[k]))) << k;
    EXPECT_NEAR(offset[k], 1.5f + once[k], 1e-6f * (1.0f + std::abs(once[k]))) << k;
    nonzero += once[k] != 0.0f;
  }
  EXPECT_GT(nonzero, 0.8 * static_cast<double>(once.size()));
}

TEST(MlpBackward, BatchGradientIsSumOfPerSampleGradients) {
  Mlp net(kSmallLinear);
  Rng rng(6);
  net.init(rng);
  const Matrix x = random_matrix(rng, 5, 5);
  const Matrix dy = random_matrix(rng, 3, 5);
  Workspace ws;
  net.forward(x, ws);
  std::vector<float> batch_grad(net.num_params(), 0.0f), sum_grad(net.num_params(), 0.0f);
  Matrix dx_batch, dx_one;
  net.backward(ws, dy, batch_grad, &dx_batch);
  for (Eigen::Index j = 0; j < x.cols(); ++j) {
    net.forward(x.col(j), ws);
    net.backward(ws, dy.col(j), sum_grad, &dx_one);
    ASSERT_EQ(dx_one.cols(), 1);
    for (Eigen::Index i = 0; i < 5; ++i) EXPECT_NEAR(dx_one(i, 0), dx_batch(i, j), 1e-5f);
  }
  for (std::size_t k = 0; k < batch_grad.size(); ++k) EXPECT_NEAR(batch_grad[k], sum_grad[k], 1e-5f) << k;
}

TEST(MlpBackward, RejectsMismatchedShapes) {
  Mlp net(kSmallLinear);
  Workspace ws;
  std::vector<float> g(net.num_params());
  EXPECT_THROW(net.backward(ws, Matrix::Zero(3, 2), g, nullptr), std::invalid_argument);  // no forward yet
  net.forward(Matrix::Zero(5, 2), ws);
  EXPECT_THROW(net.backward(ws, Matrix::Zero(3, 3), g, nullptr), std::invalid_argument);
  EXPECT_THROW(net.backward(ws, Matrix::Zero(2, 2), g, nullptr), std::invalid_argument);
  std::vector<float> short_g(net.num_params() - 1);
  EXPECT_THROW(net.backward(ws, Matrix::Zero(3, 2), short_g, nullptr), std::invalid_argument);
  EXPECT_THROW(net.forward(Matrix::Zero(4, 2), ws), std::invalid_argument);
  std::vector<float> in(5), out(2);
  EXPECT_THROW(net.forward_one(in, out), std::invalid_argument);
}

void expect_forward_one_matches(const MlpSpec& spec, std::uint64_t seed) {
  Mlp net(spec);
  Rng rng(seed);
  net.init(rng);
  Workspace ws;
  std::vector<float> out(static_cast<std::size_t>(spec.outputs));
  double max_rel = 0;
  for (int trial = 0; trial < 20; ++trial) {
    const Matrix x = random_matrix(rng, spec.inputs, 1, 2.0);
    net.forward(x, ws);
    net.forward_one(std::span<const float>(x.data(), static_cast<std::size_t>(x.size())), out);
    for (int i = 0; i < spec.outputs; ++i) {
      const double a = ws.output()(i, 0), b = out[static_cast<std::size_t>(i)];
      const double rel = std::abs(a - b) / std::max(std::abs(a), 1e-6);
      max_rel = std::max(max_rel, rel);
      EXPECT_LE(rel, 1e-6) << "output " << i << ": " << a << " vs " << b;
    }
  }
  std::cout << "[forward_one] max rel diff vs forward(): " << max_rel << "\n";
}

TEST(MlpForwardOne, MatchesBatchedForwardOnOneColumn) {
  expect_forward_one_matches(MlpSpec{13, {400, 300}, 3, Output::kTanh}, 1);  // actor (paper)
  expect_forward_one_matches(MlpSpec{16, {400, 300}, 1, Output::kLinear}, 2);  // critic (paper)
  expect_forward_one_matches(MlpSpec{13, {64, 64}, 3, Output::kTanh}, 3);
  expect_forward_one_matches(kSmallLinear, 4);
  // Interleaving networks of different widths on the same thread reuses the scratch safely.
  expect_forward_one_matches(MlpSpec{2, {3}, 1, Output::kTanh}, 5);
  expect_forward_one_matches(MlpSpec{13, {400, 300}, 3, Output::kTanh}, 6);
}

TEST(MlpForward, BatchEqualsColumnByColumn) {
  for (const MlpSpec& spec : {MlpSpec{16, {400, 300}, 1, Output::kLinear}, MlpSpec{13, {64, 64}, 3, Output::kTanh},
                              kSmallTanh}) {
    Mlp net(spec);
    Rng rng(9);
    net.init(rng);
    for (Eigen::Index batch : {Eigen::Index{37}, Eigen::Index{256}}) {
      const Matrix x = random_matrix(rng, spec.inputs, batch);
      Workspace wb, w1;
      net.forward(x, wb);
      // GEMM and GEMV sum in different orders, so compare relative to each output's scale
      // (its largest magnitude over the batch) rather than bit for bit.
      const Eigen::VectorXf scale = wb.output().cwiseAbs().rowwise().maxCoeff();
      double max_rel = 0;
      for (Eigen::Index j = 0; j < batch; ++j) {
        net.forward(x.col(j), w1);
        ASSERT_EQ(w1.output().cols(), 1);
        for (Eigen::Index i = 0; i < spec.outputs; ++i) {
          const double a = wb.output()(i, j), b = w1.output()(i, 0);
          max_rel = std::max(max_rel, std::abs(a - b) / static_cast<double>(scale(i)));
        }
      }
      std::cout << "[batch-invariance] in=" << spec.inputs << " batch=" << batch << " max diff / scale = " << max_rel
                << "\n";
      EXPECT_LT(max_rel, 1e-5) << "batch " << batch;
    }
  }
}

TEST(MlpForward, DeterministicAndWorkspaceReused) {
  Mlp net(MlpSpec{16, {400, 300}, 1, Output::kLinear});
  Rng rng(10);
  net.init(rng);
  const Matrix x = random_matrix(rng, 16, 64);
  Workspace ws;
  net.forward(x, ws);
  const Matrix first = ws.output();
  std::vector<const float*> ptrs;
  for (const Matrix& m : ws.act) ptrs.push_back(m.data());
  net.forward(x, ws);
  ASSERT_EQ(first.size(), ws.output().size());
  EXPECT_EQ(std::memcmp(first.data(), ws.output().data(), sizeof(float) * static_cast<std::size_t>(first.size())), 0);
  for (std::size_t i = 0; i < ptrs.size(); ++i) EXPECT_EQ(ptrs[i], ws.act[i].data()) << "act " << i << " reallocated";
  // Backward workspace is reused too.
  std::vector<float> g(net.num_params(), 0.0f);
  net.backward(ws, Matrix::Ones(1, 64), g, nullptr);
  std::vector<const float*> dptrs;
  for (const Matrix& m : ws.delta) dptrs.push_back(m.data());
  net.forward(x, ws);
  net.backward(ws, Matrix::Ones(1, 64), g, nullptr);
  for (std::size_t i = 0; i < dptrs.size(); ++i) EXPECT_EQ(dptrs[i], ws.delta[i].data()) << "delta " << i;
  // A fresh workspace and a different batch size in between give the same bits.
  Workspace other;
  net.forward(x.leftCols(3), other);
  net.forward(x, other);
  EXPECT_EQ(std::memcmp(first.data(), other.output().data(), sizeof(float) * static_cast<std::size_t>(first.size())), 0);
}

TEST(MlpInit, DeterministicForSeed) {
  const MlpSpec spec{13, {400, 300}, 3, Output::kTanh};
  Mlp a(spec), b(spec), c(spec);
  Rng ra(42), rb(42), rc(43);
  a.init(ra);
  b.init(rb);
  c.init(rc);
  EXPECT_EQ(std::memcmp(a.params().data(), b.params().data(), sizeof(float) * a.num_params()), 0);
  EXPECT_NE(std::memcmp(a.params().data(), c.params().data(), sizeof(float) * a.num_params()), 0);
  EXPECT_EQ(ra, rb);  // consumed the same number of draws
}

struct Stats {
  double mean = 0, var = 0, max_abs = 0;
};
Stats stats(std::span<const float> v) {
  Stats s;
  for (float x : v) s.mean += x;
  s.mean /= static_cast<double>(v.size());
  for (float x : v) {
    s.var += (x - s.mean) * (x - s.mean);
    s.max_abs = std::max(s.max_abs, static_cast<double>(std::abs(x)));
  }
  s.var /= static_cast<double>(v.size());
  return s;
}

TEST(MlpInit, RangeAndStatistics) {
  const MlpSpec spec{16, {400, 300}, 1, Output::kLinear};
  Mlp net(spec);
  Rng rng(7);
  net.init(rng);  // scale 2, biases initialised
  for (int l = 0; l < net.num_layers(); ++l) {
    const double limit = 2.0 / std::sqrt(static_cast<double>(net.layer_in(l)));
    const std::size_t nw = static_cast<std::size_t>(net.layer_in(l)) * static_cast<std::size_t>(net.layer_out(l));
    const auto w = std::span<const float>(net.params()).subspan(net.weight_offset(l), nw);
    const auto b = std::span<const float>(net.params()).subspan(net.bias_offset(l), static_cast<std::size_t>(net.layer_out(l)));
    const Stats s = stats(w);
    EXPECT_LE(s.max_abs, limit) << "layer " << l;
    EXPECT_LE(stats(b).max_abs, limit) << "layer " << l;
    if (nw >= 1000) {  // enough samples for tight moments
      EXPECT_GT(s.max_abs, 0.99 * limit) << "layer " << l;
      EXPECT_NEAR(s.var, limit * limit / 3.0, 0.1 * limit * limit / 3.0) << "layer " << l;
      EXPECT_NEAR(s.mean, 0.0, 0.05 * limit) << "layer " << l;
    }
  }
  // Biases zero when not initialised; output layer with its own scale.
  Mlp actor(MlpSpec{13, {400, 300}, 3, Output::kTanh});
  Rng rng2(8);
  actor.init(rng2, 2.0f, false, 0.003f);
  for (int l = 0; l < actor.num_layers(); ++l) {
    const bool last = l == actor.num_layers() - 1;
    const double limit = (last ? 0.003 : 2.0) / std::sqrt(static_cast<double>(actor.layer_in(l)));
    const std::size_t nw = static_cast<std::size_t>(actor.layer_in(l)) * static_cast<std::size_t>(actor.layer_out(l));
    const Stats s = stats(std::span<const float>(actor.params()).subspan(actor.weight_offset(l), nw));
    EXPECT_LE(s.max_abs, limit) << "layer " << l;
    EXPECT_GT(s.max_abs, 0.95 * limit) << "layer " << l;
    EXPECT_NEAR(s.var, limit * limit / 3.0, 0.1 * limit * limit / 3.0) << "layer " << l;
    for (int i = 0; i < actor.layer_out(l); ++i)
      EXPECT_EQ(actor.params()[actor.bias_offset(l) + static_cast<std::size_t>(i)], 0.0f);
  }
  EXPECT_THROW(actor.init(rng2, 0.0f), std::invalid_argument);
  EXPECT_THROW(actor.init(rng2, 2.0f, true, -1.0f), std::invalid_argument);
}

#ifdef SKYFORGE_COUNT_MALLOC
TEST(MlpAllocation, SteadyStateDoesNotAllocate) {
  // forward_one: no heap allocation once the thread's scratch has been sized (paper actor).
  Mlp actor(MlpSpec{13, {400, 300}, 3, Output::kTanh});
  Rng rng(12);
  actor.init(rng);
  std::vector<float> in(13, 0.5f), out(3);
  actor.forward_one(in, out);
  long before = g_mallocs.load();
  for (int i = 0; i < 10; ++i) actor.forward_one(in, out);
  EXPECT_EQ(g_mallocs.load() - before, 0) << "forward_one allocated";
  // forward/backward with an unchanged batch size: the workspace is reused. (Small net: for
  // large products Eigen's GEMM may take its packing buffers from the heap when they exceed
  // EIGEN_STACK_ALLOCATION_LIMIT; that is Eigen's, not the workspace's.)
  Mlp small(MlpSpec{16, {64, 64}, 1, Output::kLinear});
  small.init(rng);
  for (Eigen::Index batch : {Eigen::Index{1}, Eigen::Index{256}}) {
    const Matrix x = random_matrix(rng, 16, batch), dy = random_matrix(rng, 1, batch);
    Workspace ws;
    std::vector<float> g(small.num_params(), 0.0f);
    Matrix dx;
    small.forward(x, ws);
    small.backward(ws, dy, g, &dx);
    before = g_mallocs.load();
    for (int i = 0; i < 3; ++i) {
      small.forward(x, ws);
      small.backward(ws, dy, g, &dx);
    }
    EXPECT_EQ(g_mallocs.load() - before, 0) << "forward/backward allocated at batch " << batch;
  }
}
#endif

TEST(Mlp, EigenRunsSingleThreaded) { EXPECT_EQ(Eigen::nbThreads(), 1); }

}  // namespace
}  // namespace skyforge::nn
