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
  c.outage_cap = 2400;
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

}  // namespace
}  // namespace skyforge::replay
