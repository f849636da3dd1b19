// The printing recipe (deploy/configs/print.pbtxt) learns to follow a moving reference with the
// nozzle: after a short training (300k environment steps, single process, about 90 s here) its
// policy flies 20 random training-like parts that no training episode flew, on the model's own
// plant in calm air, to the end of the reference in at least 18 (measured: 20, none crashed or
// lost the reference), at least half with the tip's mean error within 5 cm (measured: 20 of 20;
// 15 of 20 with the reference's earlier 0.5 m/s^2 and 5 m/s^3) and those within 3 cm on average
// (measured: 1.9 cm), where the untrained policy (which holds still while the reference leaves)
// loses the reference on every one. (Before the mirror augmentation reflected the reference's
// slots the same training gave 3 of 20.)
#include <gtest/gtest.h>

#include <cstdio>

#include "skyforge/actor/snapshot.h"
#include "skyforge/common/config.h"
#include "skyforge/learner/trainer.h"

#ifndef SKYFORGE_PRINT_CONFIG
#error "SKYFORGE_PRINT_CONFIG (deploy/configs/print.pbtxt) must be defined by the build"
#endif

namespace skyforge::learner {
namespace {

constexpr std::uint64_t kTrialSeed = 7777;  // no in-run evaluation flies these trials

config::Experiment calm_nominal(const config::Experiment& cfg) {
  config::Experiment e = cfg;
  *e.mutable_sim()->mutable_plant() = nominal_plant(e);
  config::Stage* st = e.mutable_curriculum()->mutable_stage(0);
  st->clear_wind();
  st->set_noise_accel(0), st->set_noise_position(0), st->set_noise_velocity(0), st->set_noise_attitude(0);
  return e;
}

TEST(LearnPrint, ShortTrainingTracksTheReference) {
  const auto cfg = load_experiment(SKYFORGE_PRINT_CONFIG, {"trainer { total_steps: 300000 eval_interval_steps: 0 "
                                                           "checkpoint_interval_steps: 0 }"});
  Trainer t(cfg);
  const actor::Policy untrained = actor::policy_from_snapshot(t.snapshot());
  while (!t.done()) t.iterate();
  const actor::Policy trained = actor::policy_from_snapshot(t.snapshot());
  const config::Experiment judge = calm_nominal(cfg);
  const EvalSummary before = evaluate_stage(judge, untrained, 0, 20, kTrialSeed);
  const EvalSummary after = evaluate_stage(judge, trained, 0, 20, kTrialSeed);
  for (const auto& [name, s] : {std::pair{"untrained", before}, std::pair{"trained", after}})
    std::printf("%-9s: success %.0f%%, tip mean error %.4f m (successes), crashes %d, out of range %d\n", name,
                100 * s.success_rate, s.mean_error, s.crashes, s.out_of_range);
  EXPECT_EQ(before.successes, 0);
  EXPECT_EQ(before.out_of_range + before.crashes, 20);
  EXPECT_LE(after.crashes + after.out_of_range, 2);
  EXPECT_GE(after.success_rate, 0.5);
  EXPECT_LT(after.mean_error, 0.03);
}

}  // namespace
}  // namespace skyforge::learner
