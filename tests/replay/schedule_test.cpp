// UpdateSchedule: the updates experience pays for, shared by the single-process trainer and the
// replay server. Hand-computed cases for both modes and the minimum-size rule.
#include <gtest/gtest.h>

#include "skyforge/replay/schedule.h"

namespace skyforge::replay {
namespace {

config::Schedule per_episode(int epochs, int max_mb) {
  config::Schedule s;
  s.set_mode(config::Schedule::PER_EPISODE);
  s.set_epochs(epochs);
  s.set_max_minibatches(max_mb);
  return s;
}

TEST(UpdateSchedule, PerEpisodePaysEpochsTimesClampedMinibatchesPerEndedEpisode) {
  UpdateSchedule s(per_episode(3, 100), 256, 1000);
  EXPECT_EQ(s.on_experience(8, 0, 2000), 0u);            // no episode ended
  EXPECT_EQ(s.on_experience(8, 1, 2000), 3u * 7);        // 2000 / 256 = 7 mini-batches per epoch
  EXPECT_EQ(s.on_experience(8, 2, 100000), 2u * 3 * 100);  // clamped at max_minibatches
  EXPECT_EQ(s.scheduled(), 21u + 600u);
}

TEST(UpdateSchedule, NothingIsOwedBelowTheMinimumSize) {
  UpdateSchedule s(per_episode(3, 100), 256, 1000);
  EXPECT_EQ(s.on_experience(8, 5, 999), 0u);
  EXPECT_EQ(s.scheduled(), 0u);
  EXPECT_EQ(s.on_experience(8, 1, 1000), 3u * 3);  // 1000 / 256 = 3
}

TEST(UpdateSchedule, PerStepCarriesFractions) {
  config::Schedule c;
  c.set_mode(config::Schedule::PER_STEP);
  c.set_updates_per_step(0.25);
  UpdateSchedule s(c, 256, 10);
  EXPECT_EQ(s.on_experience(3, 0, 100), 0u);  // 0.75 pending
  EXPECT_EQ(s.on_experience(3, 0, 100), 1u);  // 1.5 -> 1, 0.5 pending
  EXPECT_EQ(s.on_experience(2, 0, 100), 1u);  // 1.0 -> 1
  EXPECT_EQ(s.on_experience(8, 3, 100), 2u);  // episodes do not matter
  EXPECT_EQ(s.scheduled(), 4u);
}

TEST(UpdateSchedule, ServingInManySmallPiecesEqualsOneBigPiece) {
  // The replay sees batches of many steps; the trainer sees one step at a time. With episodes
  // ending at the same sizes the owed totals are equal.
  config::Schedule c;
  c.set_mode(config::Schedule::PER_STEP);
  c.set_updates_per_step(0.3);
  UpdateSchedule a(c, 256, 0), b(c, 256, 0);
  std::uint64_t sa = 0;
  for (int i = 0; i < 64; ++i) sa += a.on_experience(1, 0, 1000);
  EXPECT_EQ(sa, b.on_experience(64, 0, 1000));
}

TEST(UpdateSchedule, ACapBoundsWhatOneBatchAddsAndWouldAddPredictsIt) {
  config::Schedule c;  // PER_EPISODE, epochs 3, max_minibatches 100
  UpdateSchedule s(c, 10, 0);
  EXPECT_EQ(s.would_add(64, 100000, 5000), 100000ull * 300);  // the schedule-inflation attack
  EXPECT_EQ(s.on_experience(64, 100000, 5000, 64 * 40), 64u * 40);
  EXPECT_EQ(s.scheduled(), 64u * 40);
  EXPECT_EQ(s.would_add(64, 2, 5000), 600u);
  EXPECT_EQ(s.on_experience(64, 2, 5000, 64 * 40), 600u);  // under the cap: as before
  EXPECT_EQ(s.scheduled(), 64u * 40 + 600);
  config::Schedule p;
  p.set_mode(config::Schedule::PER_STEP);
  p.set_updates_per_step(0.5);
  UpdateSchedule q(p, 10, 0);
  EXPECT_EQ(q.would_add(3, 0, 100), 1u);  // 1.5: one now, the half carried
  EXPECT_EQ(q.on_experience(3, 0, 100), 1u);
  EXPECT_EQ(q.would_add(1, 0, 100), 1u);  // 0.5 + 0.5
}

}  // namespace
}  // namespace skyforge::replay
