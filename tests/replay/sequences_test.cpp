// ActorSequences: duplicates of resent batches dropped, gaps counted as lost, a restarted actor
// (new instance) starting its own sequence, and what a written snapshot makes durable.
#include "skyforge/replay/sequences.h"

#include <gtest/gtest.h>

namespace skyforge::replay {
namespace {

using V = ActorSequences::Verdict;

void store(ActorSequences& s, std::uint32_t a, std::uint64_t inst, std::uint64_t seq) {
  ASSERT_EQ(s.check(a, inst, seq), V::kNew) << "seq " << seq;
  s.stored(a, inst, seq);
}

TEST(ActorSequences, ResentBatchesAreDuplicatesAndGapsAreLost) {
  ActorSequences s;
  for (std::uint64_t q = 0; q < 5; ++q) store(s, 1, 77, q);
  EXPECT_EQ(s.check(1, 77, 3), V::kDuplicate);
  EXPECT_EQ(s.check(1, 77, 4), V::kDuplicate);
  EXPECT_EQ(s.duplicates(), 2u);
  EXPECT_EQ(s.lost(), 0u);
  EXPECT_EQ(s.check(1, 77, 8), V::kNew);  // 5, 6, 7 missing
  s.stored(1, 77, 8);
  EXPECT_EQ(s.lost(), 3u);
  EXPECT_EQ(s.positions().at(1).next, 5u);
  EXPECT_EQ(s.check(1, 77, 8), V::kDuplicate);
  // The resends fill the holes (a new batch overtook them): nothing lost in the end.
  store(s, 1, 77, 6);
  EXPECT_EQ(s.lost(), 2u);
  store(s, 1, 77, 5);
  store(s, 1, 77, 7);
  EXPECT_EQ(s.lost(), 0u);
  EXPECT_EQ(s.positions().at(1).next, 9u);
  EXPECT_TRUE(s.positions().at(1).ahead.empty());
  // Holes of an instance that is replaced stay lost.
  store(s, 1, 77, 11);
  store(s, 1, 78, 0);
  EXPECT_EQ(s.lost(), 2u);
}

TEST(ActorSequences, ARestartedActorStartsANewSequence) {
  ActorSequences s;
  for (std::uint64_t q = 0; q < 10; ++q) store(s, 2, 5, q);
  store(s, 2, 6, 0);  // new instance: seq 0 is new, nothing lost
  EXPECT_EQ(s.lost(), 0u);
  EXPECT_EQ(s.duplicates(), 0u);
  EXPECT_EQ(s.positions().at(2).instance, 6u);
  store(s, 3, 9, 4);  // an actor first seen at seq 4 (its earlier batches went to another replay)
  EXPECT_EQ(s.lost(), 0u);
}

TEST(ActorSequences, GivesUpOnHolesItCannotTrackAnyMore) {
  ActorSequences s;
  store(s, 1, 3, 0);
  for (std::uint64_t q = 0; q <= ActorSequences::kMaxAhead; ++q) store(s, 1, 3, 10 + q);
  EXPECT_EQ(s.lost(), 9u);  // 1..9 given up
  EXPECT_TRUE(s.positions().at(1).ahead.empty());
  EXPECT_EQ(s.positions().at(1).next, 10 + ActorSequences::kMaxAhead + 1);
}

TEST(ActorSequences, DurableIsWhatTheLastWrittenSnapshotHolds) {
  ActorSequences s;
  for (std::uint64_t q = 0; q < 4; ++q) store(s, 1, 7, q);
  EXPECT_EQ(s.durable_next(1, 7), 0u);  // nothing written yet
  const auto taken = s.snapshot();
  for (std::uint64_t q = 4; q < 6; ++q) store(s, 1, 7, q);  // stored while the snapshot is written
  s.mark_durable(taken);
  EXPECT_EQ(s.durable_next(1, 7), 4u);
  EXPECT_EQ(s.durable_next(1, 8), 0u);  // another instance of actor 1: nothing of it is durable
  EXPECT_EQ(s.durable_next(2, 7), 0u);

  // Round trip through the snapshot form: the restored replay holds (and has on disk) 0..3.
  config::ReplaySnapshot snap;
  s.save(*snap.mutable_actors(), taken);
  ActorSequences r;
  r.restore(snap.actors());
  EXPECT_EQ(r.positions().at(1).next, 4u);
  EXPECT_EQ(r.durable_next(1, 7), 4u);
  // The actor resends 4 and 5 (not covered) and 2 (it had not heard it was durable): 2 is a
  // duplicate, 4 and 5 are new, nothing lost.
  EXPECT_EQ(r.check(1, 7, 2), V::kDuplicate);
  store(r, 1, 7, 4);
  store(r, 1, 7, 5);
  EXPECT_EQ(r.lost(), 0u);
  EXPECT_EQ(r.duplicates(), 1u);
}

}  // namespace
}  // namespace skyforge::replay
