// FlowGate with a clock stepped by hand: the backlog limit, learner liveness (none expected
// before its first request), KEEP_FLYING vs PAUSE during an outage, and the cap on what a
// returning learner is owed.
#include "skyforge/replay/flow_gate.h"

#include <gtest/gtest.h>

namespace skyforge::replay {
namespace {

using namespace std::chrono_literals;

FlowGate::Config config(bool keep_flying) {
  FlowGate::Config c;
  c.limits.max_backlog = 600;
  c.liveness_timeout_s = 3.0;
  c.keep_flying = keep_flying;
  c.forgive_beyond = 2400;
  return c;
}

TEST(FlowGate, AcceptsWithinTheBacklogAndExpectsNoLearnerBeforeItsFirstRequest) {
  FlowGate g(config(true));
  const FlowGate::time_point t0{};
  auto d = g.decide(600, 0, t0 + 100s);  // no learner yet: not absent, backlog decides
  EXPECT_TRUE(d.accept);
  EXPECT_FALSE(d.learner_absent);
  EXPECT_EQ(d.backlog, 600u);
  d = g.decide(601, 0, t0 + 200s);
  EXPECT_FALSE(d.accept);
  EXPECT_FALSE(d.learner_absent);
  EXPECT_EQ(g.decide(5, 10, t0).backlog, 0u);  // served ahead (restored counters): no backlog
  FlowGate unlimited(FlowGate::Config{0, 3.0, true, 0});
  EXPECT_TRUE(unlimited.decide(1000000, 0, t0).accept);
}

TEST(FlowGate, KeepFlyingOpensTheGateOnceTheLearnerIsSilentAndPauseDoesNot) {
  for (const bool keep : {true, false}) {
    FlowGate g(config(keep));
    const FlowGate::time_point t0{};
    g.learner_heard(t0);
    auto d = g.decide(5000, 0, t0 + 2900ms);
    EXPECT_FALSE(d.learner_absent);
    EXPECT_FALSE(d.accept);
    d = g.decide(5000, 0, t0 + 3100ms);
    EXPECT_TRUE(d.learner_absent);
    EXPECT_TRUE(d.changed);
    EXPECT_EQ(d.accept, keep) << (keep ? "KEEP_FLYING" : "PAUSE");
    d = g.decide(5000, 0, t0 + 3200ms);
    EXPECT_FALSE(d.changed);
    g.learner_heard(t0 + 4s);  // back
    d = g.decide(5000, 0, t0 + 4100ms);
    EXPECT_FALSE(d.learner_absent);
    EXPECT_TRUE(d.changed);
    EXPECT_FALSE(d.accept);
  }
}

// KEEP_FLYING with an outage backlog: the actors fly ahead of a silent learner until that many
// updates are owed, then pause; nothing is forgiven when it returns.
TEST(FlowGate, KeepFlyingStopsAtTheOutageBacklogAndForgivesNothing) {
  FlowGate::Config c = config(true);
  c.outage_backlog = 20000;
  c.forgive_beyond = 0;
  FlowGate g(c);
  const FlowGate::time_point t0{};
  g.learner_heard(t0);
  EXPECT_TRUE(g.decide(19999, 0, t0 + 4s).accept);   // absent, 19999 owed: fly on
  EXPECT_FALSE(g.decide(20000, 0, t0 + 5s).accept);  // the outage backlog reached: pause
  g.learner_heard(t0 + 6s);
  EXPECT_EQ(g.served_for_return(20100, 0), 0u);  // owed in full
  EXPECT_FALSE(g.decide(20100, 0, t0 + 6100ms).accept);  // and paid before the actors go on
  EXPECT_TRUE(g.decide(20100, 19600, t0 + 9s).accept);
}

TEST(FlowGate, AReturningLearnerIsOwedAtMostTheOutageCapOnce) {
  FlowGate g(config(true));
  const FlowGate::time_point t0{};
  g.learner_heard(t0);
  EXPECT_EQ(g.served_for_return(10000, 0), 0u);  // never absent: owes everything
  g.decide(10000, 0, t0 + 5s);                   // absent
  g.learner_heard(t0 + 6s);
  EXPECT_EQ(g.served_for_return(10000, 100), 10000u - 2400);  // capped at 2400 owed
  EXPECT_EQ(g.served_for_return(20000, 7600), 7600u);         // once per outage
  g.decide(30000, 7600, t0 + 10s);                            // absent again
  EXPECT_EQ(g.served_for_return(9000, 8000), 8000u);          // under the cap: unchanged
}

// A learner that resumed from an older checkpoint than what its predecessor was sent: those
// mini-batches are owed again; a learner within what can be in flight changes nothing; an
// outage's forgiven debt stays forgiven.
TEST(FlowGate, ALearnerThatRolledBackIsOwedWhatItsPredecessorConsumed) {
  EXPECT_EQ(served_for_learner(10'000, 0, 9'800, 256), 10'000u);  // 200 in flight: steady state
  EXPECT_EQ(served_for_learner(10'000, 0, 9'200, 256), 9'456u);   // resumed at 9.2k: 544 owed again
  EXPECT_EQ(served_for_learner(5'000, 0, 9'000, 256), 5'000u);    // a replay behind the learner: unchanged
  EXPECT_EQ(served_for_learner(0, 0, 0, 256), 0u);
  // An outage's debt beyond the cap was forgiven (60k accounted for, never sent): only what
  // was sent and lost with the old learner is owed again, not the forgiven part.
  EXPECT_EQ(served_for_learner(140'000, 60'000, 73'000, 256), 73'256u + 60'000u);
  EXPECT_EQ(served_for_learner(140'000, 60'000, 80'000, 256), 140'000u);
}

}  // namespace
}  // namespace skyforge::replay
