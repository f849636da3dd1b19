// n-step transitions (replay/nstep.h): sums of discounted rewards over n steps, the state n
// steps on, terminations ending the sums early with done = 1, truncations dropping what cannot
// bootstrap with gamma^n, environments kept apart, and n = 1 unchanged.
#include <gtest/gtest.h>

#include <cmath>

#include "skyforge/common/checkpoint.h"
#include "skyforge/replay/nstep.h"

namespace skyforge::replay {
namespace {

// One env, obs = [t], action = [t], reward = 1 + t, next obs = [t + 1].
struct Stream {
  NStep nstep;
  TransitionRows out;
  int t = 0;
  Stream(int n, double gamma) : nstep(1, 1, 1, n, gamma) {}
  void step(bool terminated = false, bool truncated = false) {
    const float obs = static_cast<float>(t), act = static_cast<float>(t), r = 1.0f + static_cast<float>(t),
                next = static_cast<float>(t + 1);
    const std::uint8_t term = terminated, ended = terminated || truncated;
    nstep.add({&obs, 1}, {&act, 1}, {&r, 1}, {&next, 1}, {&term, 1}, {&ended, 1}, out);
    ++t;
  }
};

TEST(NStep, SumsDiscountedRewardsAndBootstrapsFromNStepsOn) {
  Stream s(3, 0.9);
  s.step();
  s.step();
  EXPECT_EQ(s.out.count, 0u);  // not complete yet
  s.step();
  ASSERT_EQ(s.out.count, 1u);
  EXPECT_EQ(s.out.obs[0], 0.0f);
  EXPECT_EQ(s.out.action[0], 0.0f);
  EXPECT_NEAR(s.out.reward[0], 1.0 + 0.9 * 2.0 + 0.81 * 3.0, 1e-5);
  EXPECT_EQ(s.out.next_obs[0], 3.0f);
  EXPECT_EQ(s.out.done[0], 0.0f);
  s.step();
  ASSERT_EQ(s.out.count, 2u);
  EXPECT_EQ(s.out.obs[1], 1.0f);
  EXPECT_NEAR(s.out.reward[1], 2.0 + 0.9 * 3.0 + 0.81 * 4.0, 1e-5);
  EXPECT_EQ(s.out.next_obs[1], 4.0f);
}

TEST(NStep, TerminationFlushesShorterSumsAsTerminal) {
  Stream s(3, 0.5);
  s.step();
  s.step();
  s.step(/*terminated=*/true);  // steps 0, 1, 2; the episode ends at next obs 3
  ASSERT_EQ(s.out.count, 3u);
  EXPECT_NEAR(s.out.reward[0], 1 + 0.5 * 2 + 0.25 * 3, 1e-6);
  EXPECT_NEAR(s.out.reward[1], 2 + 0.5 * 3, 1e-6);
  EXPECT_NEAR(s.out.reward[2], 3, 1e-6);
  for (int k = 0; k < 3; ++k) {
    EXPECT_EQ(s.out.done[k], 1.0f);
    EXPECT_EQ(s.out.next_obs[k], 3.0f);
  }
  // The next episode starts from an empty queue.
  s.step();
  EXPECT_EQ(s.out.count, 3u);
}

TEST(NStep, TruncationKeepsTheFullSumAndDropsTheShorterOnes) {
  Stream s(3, 0.5);
  s.step();
  s.step();
  s.step();  // emits (0)
  s.step(false, /*truncated=*/true);  // (1, 2, 3) complete -> emitted, (2, 3) and (3) dropped
  ASSERT_EQ(s.out.count, 2u);
  EXPECT_EQ(s.out.obs[1], 1.0f);
  EXPECT_EQ(s.out.done[1], 0.0f);
  EXPECT_EQ(s.out.next_obs[1], 4.0f);
  s.step();
  EXPECT_EQ(s.out.count, 2u);
}

TEST(NStep, OneStepIsThePlainStream) {
  Stream s(1, 0.99);
  s.step();
  s.step(true);
  s.step(false, true);
  ASSERT_EQ(s.out.count, 3u);
  EXPECT_EQ(s.out.reward[0], 1.0f);
  EXPECT_EQ(s.out.done[0], 0.0f);
  EXPECT_EQ(s.out.done[1], 1.0f);
  EXPECT_EQ(s.out.done[2], 0.0f);
  EXPECT_EQ(s.out.next_obs[2], 3.0f);
}

TEST(NStep, EnvironmentsAreKeptApartAndStateRoundTrips) {
  NStep a(2, 1, 1, 2, 1.0);
  TransitionRows out;
  const float obs[2] = {0, 10}, act[2] = {0, 10}, r[2] = {1, 100}, next[2] = {1, 11};
  const std::uint8_t none[2] = {0, 0};
  a.add(obs, act, r, next, none, none, out);
  EXPECT_EQ(out.count, 0u);
  NStep b(2, 1, 1, 2, 1.0);
  b.restore_state(a.save_state());
  const float obs2[2] = {1, 11}, r2[2] = {2, 200}, next2[2] = {2, 12};
  TransitionRows out_a, out_b;
  a.add(obs2, act, r2, next2, none, none, out_a);
  b.add(obs2, act, r2, next2, none, none, out_b);
  ASSERT_EQ(out_a.count, 2u);
  EXPECT_EQ(out_a.reward, out_b.reward);
  EXPECT_EQ(out_a.reward[0], 3.0f);    // env 0: 1 + 2
  EXPECT_EQ(out_a.reward[1], 300.0f);  // env 1: 100 + 200
  EXPECT_EQ(out_a.next_obs[1], 12.0f);
  NStep c(3, 1, 1, 2, 1.0);
  EXPECT_THROW(c.restore_state(a.save_state()), CheckpointError);
  EXPECT_THROW(NStep(1, 1, 1, 0, 0.9), std::invalid_argument);
}

}  // namespace
}  // namespace skyforge::replay
