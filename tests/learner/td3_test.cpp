// TD3 / DDPG update mechanics: targets, clipped double-Q, policy delay, soft updates, DDPG's
// single critic, determinism.
#include <gtest/gtest.h>

#include <cstring>

#include "skyforge/common/config.h"
#include "skyforge/learner/td3.h"

namespace skyforge::learner {
namespace {

// The paper arm's agent (Table I: one-step targets, tau 5e-3, the paper's initialisation), which
// the hand-computed targets below assume.
config::Agent agent_cfg(const std::string& extra = "") {
  const auto e =
      resolve_experiment("arm: PAPER agent { actor_hidden: [16, 16] critic_hidden: [16, 16] " + extra + " }", "test");
  return e.agent();
}

replay::Batch random_batch(std::size_t n, int obs_dim, Rng& rng, float done = 0.0f) {
  replay::Batch b;
  b.resize(n, obs_dim, 3);
  for (auto& v : b.obs) v = static_cast<float>(rng.uniform(-1, 1));
  for (auto& v : b.next_obs) v = static_cast<float>(rng.uniform(-1, 1));
  for (auto& v : b.action) v = static_cast<float>(rng.uniform(-1, 1));
  for (auto& v : b.reward) v = static_cast<float>(rng.uniform(-1, 1));
  for (auto& v : b.done) v = done;
  b.weight.clear();
  return b;
}

std::vector<float> copy(std::span<const float> s) { return {s.begin(), s.end()}; }

TEST(Td3, CriticCountsByAlgorithm) {
  Td3 td3(agent_cfg("algorithm: TD3"), 5, 3, 1);
  Td3 ddpg(agent_cfg("algorithm: DDPG"), 5, 3, 1);
  EXPECT_TRUE(td3.is_td3());
  EXPECT_EQ(td3.num_critics(), 2);
  EXPECT_FALSE(ddpg.is_td3());
  EXPECT_EQ(ddpg.num_critics(), 1);
  EXPECT_EQ(td3.actor().outputs(), 3);
  EXPECT_EQ(td3.critic(0).inputs(), 8);
  EXPECT_EQ(td3.actor().num_params(), static_cast<std::size_t>(5 * 16 + 16 + 16 * 16 + 16 + 16 * 3 + 3));
}

TEST(Td3, TerminalTargetIsTheReward) {
  Td3 td3(agent_cfg(), 5, 3, 2);
  Rng rng(3);
  auto b = random_batch(64, 5, rng, 1.0f);
  const UpdateStats st = td3.update(b);
  double mean_r = 0;
  for (float r : b.reward) mean_r += r;
  EXPECT_NEAR(st.mean_target, mean_r / 64, 1e-6);
}

TEST(Td3, ClippedDoubleQTarget) {
  // Without target smoothing the target is exactly r + gamma min(Q1', Q2')(s', mu'(s')).
  Td3 td3(agent_cfg("target_noise_std: 0 gamma: 0.9"), 5, 3, 4);
  Rng rng(5);
  auto b = random_batch(32, 5, rng, 0.0f);
  // Expected, computed from the target networks before the update.
  nn::Workspace wa, wc;
  td3.actor_target().forward(nn::ConstMatrixMap(b.next_obs.data(), 5, 32), wa);
  nn::Matrix in(8, 32);
  in.topRows(5) = nn::ConstMatrixMap(b.next_obs.data(), 5, 32);
  in.bottomRows(3) = wa.output();
  td3.critic_target(0).forward(in, wc);
  nn::Matrix q1 = wc.output();
  td3.critic_target(1).forward(in, wc);
  const nn::Matrix q = q1.cwiseMin(wc.output());
  double expected = 0;
  for (int j = 0; j < 32; ++j) expected += b.reward[static_cast<std::size_t>(j)] + 0.9 * q(0, j);
  expected /= 32;
  const UpdateStats st = td3.update(b);
  EXPECT_NEAR(st.mean_target, expected, 1e-5);
  // The two critics really differ (so min matters).
  EXPECT_GT((q1 - wc.output()).cwiseAbs().maxCoeff(), 1e-3);
}

TEST(Td3, PolicyDelayAndSoftTargetUpdate) {
  Td3 td3(agent_cfg("policy_delay: 2 tau: 0.1"), 5, 3, 6);
  Rng rng(7);
  auto b = random_batch(32, 5, rng);
  const auto actor0 = copy(td3.actor().params());
  const auto target0 = copy(td3.actor_target().params());
  EXPECT_EQ(actor0, target0);  // targets start as copies
  UpdateStats s1 = td3.update(b);
  EXPECT_TRUE(s1.actor_updated);
  const auto actor1 = copy(td3.actor().params());
  EXPECT_NE(actor1, actor0);
  // Soft update with tau 0.1 right after the first actor step.
  const auto target1 = copy(td3.actor_target().params());
  for (std::size_t i = 0; i < actor1.size(); ++i) EXPECT_NEAR(target1[i], 0.9f * target0[i] + 0.1f * actor1[i], 1e-6f);
  UpdateStats s2 = td3.update(b);
  EXPECT_FALSE(s2.actor_updated);
  EXPECT_EQ(copy(td3.actor().params()), actor1);           // delayed: actor untouched
  EXPECT_EQ(copy(td3.actor_target().params()), target1);   // and targets too
  UpdateStats s3 = td3.update(b);
  EXPECT_TRUE(s3.actor_updated);
  EXPECT_EQ(td3.updates(), 3);
  EXPECT_EQ(td3.actor_updates(), 2);
}

// With policy_delay 2 every other update leaves the actor alone (actor_loss 0 there): the
// reported stats carry the last actor-training update's loss, never a 0 that was not measured.
TEST(Td3, ReportedActorLossIsTheLastTrainingUpdates) {
  Td3 td3(agent_cfg("policy_delay: 2"), 5, 3, 14);
  Rng rng(15);
  auto b = random_batch(64, 5, rng);
  UpdateStats reported;
  double last_trained = 0;
  int skipped = 0;
  for (int i = 0; i < 10; ++i) {
    const UpdateStats u = td3.update(b);
    if (u.actor_updated) {
      last_trained = u.actor_loss;
      EXPECT_NE(u.actor_loss, 0.0);
    } else {
      EXPECT_EQ(u.actor_loss, 0.0);  // what the raw stats say
      ++skipped;
    }
    reported = carry_actor_stats(u, reported);
    EXPECT_EQ(reported.actor_loss, last_trained) << "update " << i;
    EXPECT_EQ(reported.critic_loss, u.critic_loss);
    EXPECT_EQ(reported.actor_updated, u.actor_updated);
  }
  EXPECT_EQ(skipped, 5);
}

TEST(Td3, CriticFitsAFixedTarget) {
  Td3 td3(agent_cfg("critic_lr: 0.003"), 5, 3, 8);
  Rng rng(9);
  auto b = random_batch(64, 5, rng, 1.0f);
  const double first = td3.update(b).critic_loss;
  double last = first;
  for (int i = 0; i < 1500; ++i) last = td3.update(b).critic_loss;
  EXPECT_LT(last, 0.02 * first) << first << " -> " << last;
}

TEST(Td3, ActorClimbsTheCritic) {
  // With the critic held (lr ~ 0), the actor's -mean Q loss must fall.
  Td3 td3(agent_cfg("critic_lr: 1e-12 actor_lr: 0.003"), 5, 3, 10);
  Rng rng(11);
  auto b = random_batch(128, 5, rng);
  const double first = td3.update(b).actor_loss;
  double last = first;
  for (int i = 0; i < 200; ++i) last = td3.update(b).actor_loss;
  EXPECT_LT(last, first - 0.05) << first << " -> " << last;
}

TEST(Td3, ReportsPreClipGradientNorm) {
  Td3 td3(agent_cfg("grad_clip: 1"), 5, 3, 12);
  Rng rng(13);
  auto b = random_batch(64, 5, rng);
  for (auto& r : b.reward) r *= 1000.0f;  // huge TD errors
  const UpdateStats st = td3.update(b);
  EXPECT_GT(st.critic_grad_norm, 1.0);  // clipping itself is unit-tested in nn_optim
  for (float p : td3.critic(0).params()) ASSERT_TRUE(std::isfinite(p));
}

TEST(Td3, SameSeedSameBits) {
  auto run = [](std::uint64_t seed) {
    Td3 td3(agent_cfg(), 5, 3, seed);
    Rng rng(14);
    for (int i = 0; i < 20; ++i) {
      auto b = random_batch(32, 5, rng);
      td3.update(b);
    }
    return copy(td3.actor().params());
  };
  const auto a = run(1), b = run(1), c = run(2);
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(0, std::memcmp(a.data(), b.data(), a.size() * sizeof(float)));
  EXPECT_NE(a, c);
}

TEST(Td3, RejectsMismatchedBatch) {
  Td3 td3(agent_cfg(), 5, 3, 1);
  Rng rng(1);
  auto b = random_batch(8, 4, rng);
  EXPECT_THROW(td3.update(b), std::invalid_argument);
}

TEST(Td3, NormalizeBatch) {
  replay::Batch b;
  b.resize(2, 2, 3);
  b.obs = {1, 2, 3, 4};
  b.next_obs = {5, 6, 7, 8};
  const std::vector<double> mean{1, 2}, std{2, 4};
  normalize_batch(b, mean, std);
  EXPECT_FLOAT_EQ(b.obs[2], 1.0f);
  EXPECT_FLOAT_EQ(b.obs[3], 0.5f);
  EXPECT_FLOAT_EQ(b.next_obs[0], 2.0f);
}

}  // namespace
}  // namespace skyforge::learner
