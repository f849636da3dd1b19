// TD3 and DDPG each learn a small control task to a clear threshold: a 2-D point mass that
// must be brought to the origin and held there. Zero action leaves it where it starts (mean
// distance ~0.77); a learned controller ends within 0.15 on average.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "skyforge/actor/policy.h"
#include "skyforge/common/config.h"
#include "skyforge/learner/td3.h"
#include "skyforge/replay/replay.h"

namespace skyforge::learner {
namespace {

struct PointMass {
  static constexpr int kObs = 4, kAct = 2, kSteps = 100;
  static constexpr double kDt = 0.05, kAccel = 2.0;
  double p[2]{}, v[2]{};
  int t = 0;
  void reset(Rng& rng) {
    p[0] = rng.uniform(-1, 1);
    p[1] = rng.uniform(-1, 1);
    v[0] = v[1] = 0;
    t = 0;
  }
  void observe(float* o) const {
    o[0] = static_cast<float>(p[0]);
    o[1] = static_cast<float>(p[1]);
    o[2] = static_cast<float>(v[0]);
    o[3] = static_cast<float>(v[1]);
  }
  double step(const float* a) {
    for (int i = 0; i < 2; ++i) {
      v[i] += kAccel * std::clamp(static_cast<double>(a[i]), -1.0, 1.0) * kDt;
      p[i] += v[i] * kDt;
    }
    ++t;
    return -std::hypot(p[0], p[1]) - 0.05 * (a[0] * a[0] + a[1] * a[1]);
  }
  bool truncated() const { return t >= kSteps; }
  double distance() const { return std::hypot(p[0], p[1]); }
};

double evaluate(const Td3& agent, int episodes) {
  actor::Policy policy(agent.actor(), std::vector<double>(4, 0.0), std::vector<double>(4, 1.0));
  Rng rng(12345);
  double sum = 0;
  for (int e = 0; e < episodes; ++e) {
    PointMass env;
    env.reset(rng);
    float o[4], a[2];
    while (!env.truncated()) {
      env.observe(o);
      policy.act(o, 1, a);
      env.step(a);
    }
    sum += env.distance();
  }
  return sum / episodes;
}

double train(const std::string& algorithm, std::uint64_t seed) {
  const auto cfg = resolve_experiment("agent { algorithm: " + algorithm +
                                          " actor_hidden: [64, 64] critic_hidden: [64, 64] batch_size: 128 "
                                          "gamma: 0.98 init_scale: 1 exploration { kind: GAUSSIAN std: 0.3 } }",
                                      "test");
  Td3 agent(cfg.agent(), PointMass::kObs, PointMass::kAct, seed);
  replay::ReplayConfig rc;
  rc.capacity = 100000;
  rc.obs_dim = PointMass::kObs;
  rc.action_dim = PointMass::kAct;
  rc.min_size_to_sample = 1000;
  replay::ReplayBuffer buffer(rc);
  actor::Policy policy(agent.actor(), std::vector<double>(4, 0.0), std::vector<double>(4, 1.0));
  actor::ExplorationNoise noise(actor::resolve_exploration(cfg.agent()), 1, PointMass::kAct, PointMass::kDt);
  Rng env_rng(seed), noise_rng(seed + 1), sample_rng(seed + 2);
  PointMass env;
  env.reset(env_rng);
  replay::Batch batch;
  const double before = evaluate(agent, 20);
  for (int step = 0; step < 15000; ++step) {
    float o[4], a[2], o2[4];
    env.observe(o);
    if (step < 1000) {
      a[0] = static_cast<float>(noise_rng.uniform(-1, 1));
      a[1] = static_cast<float>(noise_rng.uniform(-1, 1));
    } else {
      policy.act(o, 1, a);
      noise.apply(a, noise_rng);
    }
    const float r = static_cast<float>(env.step(a));
    env.observe(o2);
    const float done = 0.0f;  // only time limits here: always bootstrap
    buffer.insert(1, o, a, std::span<const float>(&r, 1), o2, std::span<const float>(&done, 1), std::chrono::milliseconds(0));
    if (env.truncated()) env.reset(env_rng);
    if (buffer.sample(128, sample_rng, batch, std::chrono::milliseconds(0)) == replay::Status::kOk) {
      agent.update(batch);
      policy.set(agent.actor().params(), std::vector<double>(4, 0.0), std::vector<double>(4, 1.0));
    }
  }
  const double after = evaluate(agent, 20);
  std::printf("[%s seed %llu] mean final distance: %.3f before training, %.3f after 15k steps\n", algorithm.c_str(),
              static_cast<unsigned long long>(seed), before, after);
  return after;
}

TEST(LearnPointMass, TD3) { EXPECT_LT(train("TD3", 1), 0.15); }
TEST(LearnPointMass, DDPG) { EXPECT_LT(train("DDPG", 1), 0.15); }

}  // namespace
}  // namespace skyforge::learner
