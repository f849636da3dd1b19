// The monitor's pure core (monitor/include/skyforge/monitor/monitor_state.h), driven with explicit times: samples
// of another schema version are rejected and counted without replacing what is known, the
// latest sample per actor is kept, a foreign-writer warning fires once per rise of the count,
// the view marks a process silent for more than 3 s as STALE, one CSV column per field.
#include <gtest/gtest.h>

#include "skyforge/monitor/monitor_state.h"

namespace skyforge::monitor {
namespace {

using namespace std::chrono_literals;

msg::ActorStats actor(std::uint32_t id, std::uint64_t steps) {
  msg::ActorStats a;
  a.schema_version(msg::TYPES_VERSION);
  a.actor_id(id);
  a.env_steps(steps);
  return a;
}

TEST(MonitorState, RejectsOtherSchemaVersionsAndKeepsTheLatestPerActor) {
  MonitorState st;
  const Clock::time_point t0{};
  EXPECT_TRUE(st.on_actor(actor(0, 10), t0));
  EXPECT_TRUE(st.on_actor(actor(1, 20), t0));
  EXPECT_TRUE(st.on_actor(actor(0, 30), t0 + 1s));
  msg::ActorStats bad = actor(2, 99);
  bad.schema_version(msg::TYPES_VERSION + 1);
  EXPECT_FALSE(st.on_actor(bad, t0 + 1s));
  msg::LearnerStats l;
  l.schema_version(msg::TYPES_VERSION - 1);
  EXPECT_FALSE(st.on_learner(l, t0));
  EXPECT_EQ(st.rejected(), 2u);
  EXPECT_EQ(st.actors_heard(), 2u);
  const std::string view = st.render(t0 + 2s, 2.0, 7);
  EXPECT_NE(view.find("env steps 30"), std::string::npos) << view;
  EXPECT_EQ(view.find("env steps 10 "), std::string::npos) << view;
  EXPECT_NE(view.find("learner  not heard"), std::string::npos);
  EXPECT_EQ(st.summary(), "monitor: participants=0 actors=2 replay=no learner=no rejected=2");
}

TEST(MonitorState, StaleAfterThreeSecondsOfSilence) {
  MonitorState st;
  const Clock::time_point t0{};
  msg::ReplayStats r;
  r.schema_version(msg::TYPES_VERSION);
  ASSERT_TRUE(st.on_replay(r, t0));
  EXPECT_EQ(st.render(t0 + 2900ms, 3, 0).find("STALE"), std::string::npos);
  EXPECT_NE(st.render(t0 + 3100ms, 3, 0).find("STALE"), std::string::npos);
}

TEST(MonitorState, ForeignWarningOncePerRise) {
  MonitorState st;
  EXPECT_FALSE(st.foreign_warning("replay", 0, 0));
  const auto w = st.foreign_warning("replay", 1, 5);
  ASSERT_TRUE(w);
  EXPECT_NE(w->find("ignored 5 messages from 1 participant(s)"), std::string::npos) << *w;
  EXPECT_FALSE(st.foreign_warning("replay", 1, 5));
  EXPECT_FALSE(st.foreign_warning("actor 0", 0, 0));
  const auto w2 = st.foreign_warning("replay", 2, 8);
  ASSERT_TRUE(w2);
  EXPECT_NE(w2->find("(3 since the last warning)"), std::string::npos) << *w2;
}

TEST(MonitorState, ParticipantsCountDistinctNames) {
  MonitorState st;
  const Clock::time_point t0{};
  st.on_participant({t0, "01.02", "skyforge_replay", "discovered"});
  st.on_participant({t0, "01.02", "skyforge_replay", "removed"});
  st.on_participant({t0, "03.04", "skyforge_replay", "discovered"});  // a restart: new GUID
  st.on_participant({t0, "05.06", "", "unauthorized"});
  EXPECT_EQ(st.summary(), "monitor: participants=1 actors=0 replay=no learner=no rejected=0");
  const std::string view = st.render(t0, 0, 0);
  EXPECT_NE(view.find("participants (1 alive)"), std::string::npos) << view;
  EXPECT_NE(view.find("(unnamed) (unauthorized)"), std::string::npos) << view;
}

// The rejoin rule: a run member discovered long enough ago that never sent stats; not one that
// did, not one just discovered, not one that left, not a participant outside the run.
TEST(MonitorState, UnheardMembersAreTheSilentDiscoveredOnes) {
  MonitorState st;
  const Clock::time_point t0{};
  const auto at = [&](double s) { return t0 + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(s)); };
  st.on_participant({t0, "01", "skyforge_learner", "discovered"});
  st.on_participant({t0, "02", "skyforge_actor_0", "discovered"});
  st.on_participant({t0, "03", "skyforge_actor_1", "discovered"});
  st.on_participant({t0, "04", "skyforge_replay", "discovered"});
  st.on_participant({t0, "05", "skyforge_monitor", "discovered"});  // publishes no stats
  st.on_participant({t0, "06", "skyforge_actor_2", "discovered"});
  st.on_participant({at(5), "06", "skyforge_actor_2", "removed"});
  st.on_participant({at(15), "07", "skyforge_actor_3", "discovered"});  // too recent
  st.heard_from("01");
  st.heard_from("04");
  EXPECT_TRUE(st.unheard_members(at(19.9), 20.0).empty());
  EXPECT_EQ(st.unheard_members(at(20.0), 20.0), (std::vector<std::string>{"skyforge_actor_0", "skyforge_actor_1"}));
  st.heard_from("02");
  st.heard_from("03");
  EXPECT_TRUE(st.unheard_members(at(30.0), 20.0).empty());
  EXPECT_EQ(st.unheard_members(at(35.0), 20.0), (std::vector<std::string>{"skyforge_actor_3"}));
  // Rediscovered (after the monitor rejoined): the wait starts again from the new event.
  st.on_participant({at(35.0), "07", "skyforge_actor_3", "discovered"});
  EXPECT_TRUE(st.unheard_members(at(50.0), 20.0).empty());
}

TEST(MonitorState, OneColumnPerField) {
  const auto cols = columns_of<msg::ReplayStats>();
  ASSERT_FALSE(cols.empty());
  EXPECT_EQ(cols.front(), "schema_version");
  std::size_t n = 0;
  fields(msg::ReplayStats{}, [&](const char*, const auto&) { ++n; });
  EXPECT_EQ(n, cols.size());
}

}  // namespace
}  // namespace skyforge::monitor
