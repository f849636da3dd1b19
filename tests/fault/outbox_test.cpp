// actor::Outbox: the window, retention until a written snapshot holds a batch, the resend set
// after a replay restart (from the new instance's durable point, before anything new), the
// memory bound, and the loss count when the replay writes no snapshots.
#include "skyforge/actor/outbox.h"

#include <gtest/gtest.h>

namespace skyforge::actor {
namespace {

struct B {
  std::uint64_t s = 0, n = 10;
  std::uint64_t seq() const { return s; }
  std::uint64_t count() const { return n; }
};
using Box = Outbox<B>;

Box::Flow flow(std::uint64_t inst, std::int64_t held, std::uint64_t durable_next, bool durable = true) {
  return Box::Flow{inst, held, durable_next, durable};
}

TEST(Outbox, TheWindowCountsBatchesInFlightToTheCurrentReplay) {
  Box box(1000, 3);
  box.on_flow(flow(7, -1, 0));
  for (std::uint64_t q = 0; q < 3; ++q) {
    EXPECT_TRUE(box.window_open());
    box.sent(B{q});
  }
  EXPECT_FALSE(box.window_open());  // 0, 1, 2 in flight
  box.on_flow(flow(7, 0, 0));
  EXPECT_TRUE(box.window_open());
}

TEST(Outbox, KeepsBatchesUntilASnapshotHoldsThemAndResendsTheRestToANewReplay) {
  Box box(1000, 16);
  box.on_flow(flow(7, -1, 0));
  for (std::uint64_t q = 0; q < 10; ++q) box.sent(B{q});
  box.on_flow(flow(7, 9, 4));  // 0..3 on its disk
  EXPECT_EQ(box.retained(), 6u);
  // The replay dies; the new one restored the snapshot with 0..5 (durable_next 6).
  const auto r = box.on_flow(flow(8, 5, 6));
  EXPECT_TRUE(r.restarted);
  EXPECT_EQ(r.resend, 4u);  // 6, 7, 8, 9
  EXPECT_EQ(r.lost, 0u);
  std::uint64_t expect = 6;
  while (auto b = box.next_resend()) {
    EXPECT_EQ(b->seq(), expect++);
    box.resent(*b);
  }
  EXPECT_EQ(expect, 10u);
  EXPECT_EQ(box.resent_count(), 4u);
  EXPECT_EQ(box.last_sent(), 9);
  box.sent(B{10});
  EXPECT_EQ(box.retained(), 5u);  // 6..10 until the new replay's disk has them
  box.on_flow(flow(8, 10, 11));
  EXPECT_EQ(box.retained(), 0u);
}

TEST(Outbox, ANewReplayThatKnowsNothingOfUsGetsEverythingKept) {
  Box box(1000, 16);
  box.on_flow(flow(7, -1, 0));
  for (std::uint64_t q = 0; q < 5; ++q) box.sent(B{q});
  const auto r = box.on_flow(flow(9, -1, 0));  // started fresh, or before our first batch was in a snapshot
  EXPECT_EQ(r.resend, 5u);
  EXPECT_TRUE(box.window_open());
}

TEST(Outbox, TheMemoryBoundDropsTheOldestAndCountsThem) {
  Box box(30, 100);  // three batches of 10 transitions
  box.on_flow(flow(7, -1, 0));
  EXPECT_FALSE(box.sent(B{0}));
  box.sent(B{1});
  box.sent(B{2});
  EXPECT_TRUE(box.sent(B{3}));   // 0 dropped: the first time
  EXPECT_FALSE(box.sent(B{4}));  // 1 dropped, not reported again
  EXPECT_EQ(box.unprotected(), 2u);
  EXPECT_EQ(box.retained(), 3u);
}

TEST(Outbox, WithoutSnapshotsNothingIsKeptAndWhatWasInFlightIsLost) {
  Box box(1000, 16);
  box.on_flow(flow(7, -1, 0, false));
  for (std::uint64_t q = 0; q < 6; ++q) box.sent(B{q});
  box.on_flow(flow(7, 2, 0, false));
  EXPECT_EQ(box.retained(), 0u);
  const auto r = box.on_flow(flow(8, -1, 0, false));
  EXPECT_EQ(r.resend, 0u);
  EXPECT_EQ(r.lost, 3u);  // 3, 4, 5 were in flight
  EXPECT_EQ(box.lost_in_flight(), 3u);
}

}  // namespace
}  // namespace skyforge::actor
