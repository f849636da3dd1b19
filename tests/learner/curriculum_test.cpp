#include <gtest/gtest.h>

#include "skyforge/common/config.h"
#include "skyforge/learner/curriculum.h"

namespace skyforge::learner {
namespace {

// The paper arm's curriculum: promotion on the rolling success of training episodes.
config::Curriculum cfg(const std::string& extra = "") {
  return resolve_experiment("arm: PAPER curriculum { window: 10 promote_success_rate: 0.8 " + extra + " }", "t")
      .curriculum();
}

// The Skyforge arm's gate: promotion on test-protocol evaluations of the current stage.
config::Curriculum eval_cfg(const std::string& extra = "") {
  return resolve_experiment("arm: SKYFORGE curriculum { gate: EVALUATION promote_evals: 3 promote_success_rate: 0.9 "
                            "window: 10 " + extra + " }", "t")
      .curriculum();
}

TEST(Curriculum, PromotesWhenWindowSuccessReachesThreshold) {
  CurriculumController c(cfg());
  EXPECT_EQ(c.stage(), 0);
  EXPECT_EQ(c.num_stages(), 4);
  for (int i = 0; i < 9; ++i) EXPECT_FALSE(c.record(0, true));  // window not full yet
  EXPECT_EQ(c.stage(), 0);
  EXPECT_TRUE(c.record(0, true));  // 10/10
  EXPECT_EQ(c.stage(), 1);
  EXPECT_EQ(c.window_fill(), 0u);  // window restarts at the new stage
}

TEST(Curriculum, SlidingWindowAndStaleEpisodes) {
  CurriculumController c(cfg());
  for (int i = 0; i < 10; ++i) c.record(0, i % 2 == 0);  // 50 %
  EXPECT_DOUBLE_EQ(c.success_rate(), 0.5);
  // Each new success pushes out the oldest entry (alternately a success and a failure).
  for (int i = 0; i < 5; ++i) EXPECT_FALSE(c.record(0, true));
  EXPECT_NEAR(c.success_rate(), 0.7, 1e-12);
  EXPECT_TRUE(c.record(0, true));
  EXPECT_EQ(c.stage(), 1);
  EXPECT_FALSE(c.record(0, true));  // an episode that started in the old stage is ignored
  EXPECT_EQ(c.window_fill(), 0u);
}

TEST(Curriculum, StopsAtLastStageAndCanBeDisabled) {
  CurriculumController c(cfg("start_stage: 3"));
  for (int i = 0; i < 50; ++i) EXPECT_FALSE(c.record(3, true));
  EXPECT_EQ(c.stage(), 3);
  EXPECT_TRUE(c.at_last_stage());
  CurriculumController off(cfg("enabled: false"));
  for (int i = 0; i < 50; ++i) EXPECT_FALSE(off.record(0, true));
  EXPECT_EQ(off.stage(), 0);
}

TEST(Curriculum, Restore) {
  CurriculumController c(cfg());
  c.restore(2, {true, false, true});
  EXPECT_EQ(c.stage(), 2);
  EXPECT_NEAR(c.success_rate(), 2.0 / 3.0, 1e-12);
  EXPECT_THROW(c.restore(7, {}), std::invalid_argument);
}

TEST(CurriculumEvaluationGate, TrainingEpisodesNeverPromote) {
  CurriculumController c(eval_cfg());
  EXPECT_TRUE(c.gated_by_evaluation());
  for (int i = 0; i < 100; ++i) EXPECT_FALSE(c.record(0, true));  // a full window at 100 %
  EXPECT_EQ(c.stage(), 0);
  EXPECT_DOUBLE_EQ(c.success_rate(), 1.0);  // still tracked (for the logs)
  EXPECT_EQ(c.evaluations_passed(), 0);
  // The paper's gate ignores evaluations.
  CurriculumController paper(cfg());
  EXPECT_FALSE(paper.gated_by_evaluation());
  for (int i = 0; i < 5; ++i) EXPECT_FALSE(paper.record_evaluation(0, 1.0));
  EXPECT_EQ(paper.stage(), 0);
}

TEST(CurriculumEvaluationGate, PromotesAfterPromoteEvalsPassingEvaluationsInARow) {
  CurriculumController c(eval_cfg());  // 3 in a row at >= 0.9
  EXPECT_FALSE(c.record_evaluation(0, 0.95));
  EXPECT_FALSE(c.record_evaluation(0, 0.9));  // the threshold itself passes
  EXPECT_EQ(c.evaluations_passed(), 2);
  EXPECT_FALSE(c.record_evaluation(0, 0.89));  // a failing one resets the count
  EXPECT_EQ(c.evaluations_passed(), 0);
  EXPECT_FALSE(c.record_evaluation(0, 1.0));
  EXPECT_FALSE(c.record_evaluation(0, 1.0));
  EXPECT_EQ(c.stage(), 0);
  EXPECT_TRUE(c.record_evaluation(0, 1.0));  // third in a row
  EXPECT_EQ(c.stage(), 1);
  EXPECT_EQ(c.evaluations_passed(), 0);  // counting starts again at the new stage
  EXPECT_EQ(c.window_fill(), 0u);
  // Evaluations of other stages (the old one, a later one) neither count nor reset.
  EXPECT_FALSE(c.record_evaluation(1, 1.0));
  EXPECT_FALSE(c.record_evaluation(0, 1.0));
  EXPECT_FALSE(c.record_evaluation(2, 0.0));
  EXPECT_FALSE(c.record_evaluation(0, 0.0));
  EXPECT_EQ(c.evaluations_passed(), 1);
  EXPECT_FALSE(c.record_evaluation(1, 1.0));
  EXPECT_TRUE(c.record_evaluation(1, 1.0));
  EXPECT_EQ(c.stage(), 2);
}

TEST(CurriculumEvaluationGate, StopsAtTheLastStageAndWhenDisabled) {
  CurriculumController last(eval_cfg("start_stage: 3"));
  for (int i = 0; i < 10; ++i) EXPECT_FALSE(last.record_evaluation(3, 1.0));
  EXPECT_EQ(last.stage(), 3);
  CurriculumController off(eval_cfg("enabled: false"));
  for (int i = 0; i < 10; ++i) EXPECT_FALSE(off.record_evaluation(0, 1.0));
  EXPECT_EQ(off.stage(), 0);
}

TEST(CurriculumEvaluationGate, SaveAndRestoreKeepTheCount) {
  CurriculumController c(eval_cfg());
  c.record(0, true);
  EXPECT_FALSE(c.record_evaluation(0, 1.0));
  EXPECT_FALSE(c.record_evaluation(0, 1.0));
  const config::CurriculumState saved = c.save_state();
  EXPECT_EQ(saved.evals_passed(), 2);
  CurriculumController back(eval_cfg());
  back.restore_state(saved);
  EXPECT_EQ(back.stage(), 0);
  EXPECT_EQ(back.evaluations_passed(), 2);
  EXPECT_EQ(back.window_fill(), 1u);
  EXPECT_TRUE(back.record_evaluation(0, 1.0));  // the third in a row, across the restore
  EXPECT_EQ(back.stage(), 1);
  // A count from a fresh controller is 0; a negative one is refused.
  CurriculumController fresh(eval_cfg());
  fresh.restore_state(fresh.save_state());
  EXPECT_EQ(fresh.evaluations_passed(), 0);
  config::CurriculumState bad = saved;
  bad.set_evals_passed(-1);
  EXPECT_ANY_THROW(back.restore_state(bad));
}

}  // namespace
}  // namespace skyforge::learner
