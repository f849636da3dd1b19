// The distributed learner's per-actor step count (learner/actor_steps.h): an actor restarted
// under its id adds to the total instead of resetting it, late messages of a retired instance
// are ignored, and a learner restored from a checkpoint continues the count of an actor that
// kept flying (the over-count once found: a restored learner added a restarted actor's earlier
// steps again) as well as of one that restarted while the learner was away.
#include <gtest/gtest.h>

#include "skyforge/learner/actor_steps.h"

namespace skyforge::learner {
namespace {

TEST(ActorSteps, RestartsAddUpAndLateMessagesAreIgnored) {
  ActorSteps a;
  a.report(11, 100);
  a.report(11, 250);
  EXPECT_EQ(a.total(), 250u);
  a.report(22, 40);  // restarted: counts from 0 again
  EXPECT_EQ(a.total(), 290u);
  a.report(11, 260);  // a late message of the retired instance
  EXPECT_EQ(a.total(), 290u);
  a.report(22, 30);   // out of order within an instance: the count never goes back
  EXPECT_EQ(a.total(), 290u);
}

TEST(ActorSteps, ARestoredLearnerContinuesTheSameInstance) {
  ActorSteps a;
  a.report(11, 250);
  a.report(22, 40);  // base 250
  config::ActorSequence saved;
  a.save(saved);
  ActorSteps b;  // the restarted learner
  b.restore(saved);
  EXPECT_EQ(b.total(), 290u);
  b.report(22, 90);  // the same actor process, still flying
  EXPECT_EQ(b.total(), 340u) << "the restored learner counted the actor's earlier steps twice";
  b.report(33, 5);   // it restarts now
  EXPECT_EQ(b.total(), 345u);
  b.report(11, 999);  // retired before the checkpoint: still ignored
  EXPECT_EQ(b.total(), 345u);
}

TEST(ActorSteps, ARestoredLearnerSeesAnActorThatRestartedMeanwhile) {
  ActorSteps a;
  a.report(11, 250);
  config::ActorSequence saved;
  a.save(saved);
  ActorSteps b;
  b.restore(saved);
  b.report(44, 10);  // a new instance: the saved one's 250 stay
  EXPECT_EQ(b.total(), 260u);
}

TEST(ActorSteps, OldCheckpointFormat) {
  config::ActorSequence old;  // total in env_steps, no instance or base
  old.set_actor_id(0);
  old.set_env_steps(500);
  ActorSteps b;
  b.restore(old);
  EXPECT_EQ(b.total(), 500u);
  b.report(7, 520);  // the same process kept flying (count above the total)
  EXPECT_EQ(b.total(), 520u);
}

}  // namespace
}  // namespace skyforge::learner
