#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <stdexcept>
#include <vector>

#include "skyforge/common/rng.h"
#include "skyforge/nn/mlp.h"

namespace skyforge::nn {
namespace {

// Adam, lr 0.1, beta1 0.9, beta2 0.999, eps 1e-8, p0 = (1, -0.5, 2), grads
//   g1 = (0.5, -2, 0), g2 = (0.1, 1, 3), g3 = (-0.2, 0.5, -1).
// Step 1: m = 0.1 g1 = (0.05, -0.2, 0), v = 0.001 g1^2 = (0.00025, 0.004, 0);
//   m_hat = m / 0.1 = g1, v_hat = v / 0.001 = g1^2, so every parameter with a non-zero
//   gradient moves by lr * g / (|g| + eps) = lr * sign(g) (bias correction at work; without it
//   the step would be 0.1 * 0.05 / sqrt(0.00025) = 0.316 lr): p1 = (0.9, -0.4, 2.0).
// Step 2: m = (0.055, -0.08, 0.3), v = (0.00025975, 0.004996, 0.009);
//   bc1 = 1 - 0.81 = 0.19, bc2 = 1 - 0.998001 = 0.001999;
//   p0: m_hat = 0.289473684, v_hat = 0.129939970, step = 0.1 * 0.289473684 / 0.360471871 = 0.080304094
//   p2 = (0.819695906, -0.373366297, 1.925586318).
// Step 3: m = (0.0295, -0.022, 0.17), v = (0.00029949025, 0.005241004, 0.009991);
//   p3 = (0.785260532, -0.367227410, 1.891229052).
TEST(Adam, HandComputedSteps) {
  AdamConfig cfg;
  cfg.lr = 0.1f;
  Adam adam(3, cfg);
  std::vector<float> p = {1.0f, -0.5f, 2.0f};
  const std::vector<std::vector<float>> grads = {{0.5f, -2.0f, 0.0f}, {0.1f, 1.0f, 3.0f}, {-0.2f, 0.5f, -1.0f}};
  const std::vector<std::vector<double>> expect_p = {{0.900000002, -0.400000001, 2.000000000},
                                                     {0.819695906, -0.373366297, 1.925586318},
                                                     {0.785260532, -0.367227410, 1.891229052}};
  const std::vector<std::vector<double>> expect_m = {{0.05, -0.2, 0.0}, {0.055, -0.08, 0.3}, {0.0295, -0.022, 0.17}};
  const std::vector<std::vector<double>> expect_v = {
      {0.00025, 0.004, 0.0}, {0.00025975, 0.004996, 0.009}, {0.00029949025, 0.005241004, 0.009991}};
  for (std::size_t t = 0; t < 3; ++t) {
    adam.step(p, grads[t]);
    EXPECT_EQ(adam.steps(), static_cast<std::int64_t>(t + 1));
    for (std::size_t i = 0; i < 3; ++i) {
      EXPECT_NEAR(p[i], expect_p[t][i], 2e-6) << "step " << t + 1 << " param " << i;
      EXPECT_NEAR(adam.m()[i], expect_m[t][i], 1e-7 + 1e-6 * std::abs(expect_m[t][i]));
      // 1 - 0.999f is 0.00099998713, 1.3e-5 relative away from the decimal 0.001 used above.
      EXPECT_NEAR(adam.v()[i], expect_v[t][i], 1e-9 + 2.5e-5 * std::abs(expect_v[t][i]));
    }
  }
}

TEST(Adam, FirstStepIsLrTimesSignOfGradient) {
  // Bias correction: whatever the gradient's magnitude, step 1 moves each parameter by ~lr.
  Adam adam(4, AdamConfig{});  // lr 1e-3
  std::vector<float> p = {0.0f, 0.0f, 0.0f, 0.0f};
  const std::vector<float> g = {1e-4f, -3.0f, 250.0f, -0.02f};
  adam.step(p, g);
  EXPECT_NEAR(p[0], -1e-3 * 1e-4 / (1e-4 + 1e-8), 1e-9);  // eps is visible for a tiny gradient
  EXPECT_NEAR(p[1], 1e-3f, 1e-8f);
  EXPECT_NEAR(p[2], -1e-3f, 1e-8f);
  EXPECT_NEAR(p[3], 1e-3f, 1e-8f);
}

TEST(Adam, RestoreContinuesIdentically) {
  const std::size_t n = 257;
  Rng rng(1);
  std::vector<float> p(n), q;
  for (auto& x : p) x = static_cast<float>(rng.normal());
  Adam a(n, AdamConfig{});
  std::vector<float> g(n);
  for (int t = 0; t < 3; ++t) {
    for (auto& x : g) x = static_cast<float>(rng.normal());
    a.step(p, g);
  }
  q = p;
  Adam b(n, AdamConfig{});
  b.restore(a.m(), a.v(), a.steps());
  EXPECT_EQ(b.steps(), 3);
  for (int t = 0; t < 2; ++t) {
    for (auto& x : g) x = static_cast<float>(rng.normal());
    a.step(p, g);
    b.step(q, g);
  }
  EXPECT_EQ(std::memcmp(p.data(), q.data(), n * sizeof(float)), 0);
  EXPECT_EQ(std::memcmp(a.m().data(), b.m().data(), n * sizeof(float)), 0);
  EXPECT_EQ(std::memcmp(a.v().data(), b.v().data(), n * sizeof(float)), 0);
  EXPECT_EQ(a.steps(), b.steps());
}

TEST(Adam, RejectsSizeMismatch) {
  Adam adam(3, AdamConfig{});
  std::vector<float> p(3), g(4), m(2);
  EXPECT_THROW(adam.step(p, g), std::invalid_argument);
  EXPECT_THROW(adam.restore(m, p, 1), std::invalid_argument);
  EXPECT_THROW(adam.restore(p, p, -1), std::invalid_argument);
  EXPECT_EQ(adam.steps(), 0);
}

TEST(ClipGradNorm, ClipsToMaxNormKeepingDirection) {
  std::vector<float> g = {3.0f, 4.0f};
  EXPECT_FLOAT_EQ(clip_grad_norm(g, 1.0f), 5.0f);
  EXPECT_FLOAT_EQ(g[0], 0.6f);
  EXPECT_FLOAT_EQ(g[1], 0.8f);
  // Norm 0.5 is below the threshold: untouched (bit for bit).
  std::vector<float> h = {0.3f, -0.4f};
  const std::vector<float> h0 = h;
  EXPECT_FLOAT_EQ(clip_grad_norm(h, 1.0f), 0.5f);
  EXPECT_EQ(h, h0);
  // Disabled.
  std::vector<float> k = {3.0f, 4.0f};
  EXPECT_FLOAT_EQ(clip_grad_norm(k, 0.0f), 5.0f);
  EXPECT_FLOAT_EQ(clip_grad_norm(k, -1.0f), 5.0f);
  EXPECT_EQ(k, (std::vector<float>{3.0f, 4.0f}));
}

TEST(ClipGradNorm, LargeVectorGlobalNorm) {
  // Global norm over many entries (several internal blocks plus a tail).
  const std::size_t n = 127401;
  Rng rng(2);
  std::vector<float> g(n);
  double ref = 0;
  for (auto& x : g) {
    x = static_cast<float>(rng.normal());
    ref += static_cast<double>(x) * x;
  }
  ref = std::sqrt(ref);
  const std::vector<float> g0 = g;
  const float norm = clip_grad_norm(g, 1.0f);
  EXPECT_NEAR(norm, ref, 1e-5 * ref);
  double after = 0;
  for (float x : g) after += static_cast<double>(x) * x;
  EXPECT_NEAR(std::sqrt(after), 1.0, 1e-5);
  for (std::size_t i = 0; i < n; i += 1000) EXPECT_NEAR(g[i], g0[i] / ref, 1e-6);
}

TEST(SoftUpdate, HandValues) {
  // tau 5e-3: 0.005 * online + 0.995 * target.
  std::vector<float> target = {1.0f, 2.0f, -3.0f, 0.0f};
  const std::vector<float> online = {3.0f, -2.0f, 5.0f, 100.0f};
  soft_update(target, online, 5e-3f);
  EXPECT_NEAR(target[0], 1.01f, 1e-6f);   // 0.015 + 0.995
  EXPECT_NEAR(target[1], 1.98f, 1e-6f);   // -0.01 + 1.99
  EXPECT_NEAR(target[2], -2.96f, 1e-6f);  // 0.025 - 2.985
  EXPECT_NEAR(target[3], 0.5f, 1e-6f);    // 0.5 + 0
  // tau 1 copies exactly, tau 0 leaves the target alone.
  soft_update(target, online, 1.0f);
  EXPECT_EQ(target, online);
  std::vector<float> t2 = {1.0f, 2.0f, 3.0f, 4.0f};
  soft_update(t2, online, 0.0f);
  EXPECT_EQ(t2, (std::vector<float>{1.0f, 2.0f, 3.0f, 4.0f}));
}

TEST(SoftUpdate, RepeatedUpdatesConvergeGeometrically) {
  // After k updates with a fixed online value: target = online + (1 - tau)^k (t0 - online).
  std::vector<float> target(1000, 0.0f);
  const std::vector<float> online(1000, 1.0f);
  for (int k = 0; k < 200; ++k) soft_update(target, online, 5e-3f);
  const double expect = 1.0 - std::pow(0.995, 200);
  for (float t : target) EXPECT_NEAR(t, expect, 1e-5);
}

TEST(SoftUpdate, RejectsBadArguments) {
  std::vector<float> a(3), b(4);
  EXPECT_THROW(soft_update(a, b, 0.5f), std::invalid_argument);
  EXPECT_THROW(soft_update(a, a, 1.5f), std::invalid_argument);
  EXPECT_THROW(soft_update(a, a, -0.1f), std::invalid_argument);
}

}  // namespace
}  // namespace skyforge::nn
