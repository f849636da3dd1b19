#include <gtest/gtest.h>

#include "skyforge/common/config.h"
#include "skyforge/learner/curriculum.h"

namespace skyforge::learner {
namespace {

config::Curriculum cfg(const std::string& extra = "") {
  return resolve_experiment("curriculum { window: 10 promote_success_rate: 0.8 " + extra + " }", "t").curriculum();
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

}  // namespace
}  // namespace skyforge::learner
