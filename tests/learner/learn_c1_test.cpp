// The shipped recipe (deploy/configs/td3_small.pbtxt on the Skyforge arm) learns target reaching
// on the randomised realistic plant: after 200k environment steps (~55 s here) its policy flies
// the nominal plant (PX4's attitude gains, 30 ms motors) and a slow, late one it barely trained
// on (a 0.25 s attitude loop with a period of command latency and 40 % more mass), each in at
// least 75 % of 50 trials no training episode flew, settled within 3.5 cm, without a crash. The
// earlier recipe (the guidance model's fast inner loop, world-frame attitude actions: what
// td3_small trained until the realistic plant) learns its own plant in 60k steps but misses the
// slow plant. The recipe's own runs reach the sweep's targets in 150-200k steps
// (docs/LEARNING.md, docs/RESULTS.md).
#include <gtest/gtest.h>

#include <cstdio>
#include <string>

#include "../sim/test_util.h"
#include "skyforge/actor/snapshot.h"
#include "skyforge/common/config.h"
#include "skyforge/learner/trainer.h"

#ifndef SKYFORGE_TD3_SMALL
#error "SKYFORGE_TD3_SMALL (deploy/configs/td3_small.pbtxt) must be defined by the build"
#endif

namespace skyforge::learner {
namespace {

constexpr std::uint64_t kTrialSeed = 7777;  // no in-run evaluation flies these trials

// The config `cfg` flying stage 0 on a fixed rotor plant: the attitude response (s), command
// latency (periods) and mass scale given, the rest the model's; calm, no noise.
config::Experiment on_plant(const config::Experiment& cfg, double response, int latency, double mass) {
  config::Experiment e = cfg;
  e.mutable_sim()->set_model(config::Sim::ROTOR);
  config::Plant* p = e.mutable_sim()->mutable_plant();
  auto fix = [](config::Range* r, double v) { r->set_lo(v), r->set_hi(v); };
  fix(p->mutable_attitude_response(), response);
  fix(p->mutable_motor_time_constant(), 0.03);
  fix(p->mutable_command_latency(), latency);
  fix(p->mutable_observation_latency(), 0.0);
  fix(p->mutable_thrust_coeff_scale(), 1), fix(p->mutable_torque_coeff_scale(), 1), fix(p->mutable_inertia_scale(), 1);
  fix(p->mutable_mass_scale(), mass), fix(p->mutable_com_offset(), 0), fix(p->mutable_yaw_torque(), 0);
  fix(p->mutable_initial_yaw(), 0.3);
  config::Stage* st = e.mutable_curriculum()->mutable_stage(0);
  st->clear_wind();
  st->set_noise_accel(0), st->set_noise_position(0), st->set_noise_velocity(0), st->set_noise_attitude(0);
  return e;
}

struct Judged {
  EvalSummary nominal, slow;
};

Judged train_and_judge(const config::Experiment& cfg, const char* name) {
  Trainer t(cfg);
  while (!t.done()) t.iterate();
  const actor::Policy policy = actor::policy_from_snapshot(t.snapshot());
  Judged j{evaluate_stage(on_plant(cfg, 1.0 / 6.5, 0, 1.0), policy, 0, 50, kTrialSeed),
           evaluate_stage(on_plant(cfg, 0.25, 1, 1.4), policy, 0, 50, kTrialSeed)};
  for (const auto& [plant, s] : {std::pair{"nominal", j.nominal}, std::pair{"slow", j.slow}})
    std::printf("%-10s on the %-7s rotor plant: success %.0f%%, settled error %.4f m, crashes %d, peak speed %.2f m/s\n",
                name, plant, 100 * s.success_rate, s.mean_error, s.crashes, s.peak_speed_mps);
  return j;
}

TEST(LearnC1, RandomisedRecipeFliesPlantsTheEarlierRecipeDoesNot) {
  const auto recipe = load_experiment(SKYFORGE_TD3_SMALL, {"trainer { total_steps: 200000 eval_interval_steps: 0 "
                                                           "checkpoint_interval_steps: 0 }"});
  ASSERT_EQ(recipe.arm(), config::Experiment::SKYFORGE);
  ASSERT_EQ(recipe.sim().model(), config::Sim::ROTOR);
  ASSERT_TRUE(recipe.sim().has_plant());
  const Judged now = train_and_judge(recipe, "recipe");
  for (const EvalSummary* s : {&now.nominal, &now.slow}) {
    EXPECT_GE(s->success_rate, 0.75);
    EXPECT_LE(s->mean_error, 0.035);
    EXPECT_EQ(s->crashes, 0);
  }
  // The earlier recipe: the same task and networks on the guidance model's fast inner loop, with
  // the flight command it had (world frame, attitude actions, the last action observed).
  const auto earlier = resolve_experiment(
      "", "test",
      {sim::testing::legacy_mechanics(), "curriculum { enabled: false } agent { caps_temporal: 0 caps_spatial: 0 } "
                                         "trainer { total_steps: 60000 num_envs: 8 eval_interval_steps: 0 "
                                         "checkpoint_interval_steps: 0 }"});
  const Judged before = train_and_judge(earlier, "earlier");
  EXPECT_LT(before.slow.success_rate, 0.5);
}

}  // namespace
}  // namespace skyforge::learner
