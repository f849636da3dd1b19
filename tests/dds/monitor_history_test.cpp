// The dashboard's pure core (monitor/include/skyforge/monitor/monitor_history.h), driven with explicit times: a
// table keeps every sample up to its capacity, then halves its resolution (evenly spaced rows from
// the run's first sample, the newest sample always reported); the history tells stage changes,
// restarts and the run's env steps; /api/history and /api/state are valid JSON (parsed here
// with protobuf's JSON parser) with one column per charted field and exact counts.
#include <google/protobuf/struct.pb.h>
#include <google/protobuf/util/json_util.h>
#include <gtest/gtest.h>

#include <cmath>

#include "skyforge/monitor/monitor_history.h"

namespace skyforge::monitor {
namespace {

using namespace std::chrono_literals;
using google::protobuf::Struct;
using google::protobuf::Value;

Struct parse(const std::string& json) {
  Struct s;
  const auto status = google::protobuf::util::JsonStringToMessage(json, &s);
  EXPECT_TRUE(status.ok()) << status.ToString() << "\n" << json.substr(0, 2000);
  return s;
}
const Value& at(const Struct& s, const std::string& k) {
  static const Value none;
  const auto it = s.fields().find(k);
  EXPECT_NE(it, s.fields().end()) << "no key " << k;
  return it == s.fields().end() ? none : it->second;
}

msg::ActorStats actor(std::uint32_t id, std::uint64_t steps, std::uint64_t instance = 1) {
  msg::ActorStats a;
  a.schema_version(msg::TYPES_VERSION);
  a.actor_id(id);
  a.env_steps(steps);
  a.instance(instance);
  a.steps_per_second(100.0 + id);
  return a;
}
msg::LearnerStats learner(std::uint64_t updates, std::uint64_t steps, std::uint32_t stage, double uptime) {
  msg::LearnerStats l;
  l.schema_version(msg::TYPES_VERSION);
  l.updates(updates);
  l.env_steps(steps);
  l.stage(stage);
  l.uptime_s(uptime);
  l.critic_loss(0.25);
  l.policy_version(updates / 2);
  return l;
}

TEST(SeriesTable, KeepsEverySampleUpToItsCapacity) {
  SeriesTable t({"a", "b"}, 8);
  for (int i = 0; i < 8; ++i) t.add(i, 10.0 * i, {1.0 * i, -1.0 * i});
  ASSERT_EQ(t.rows().size(), 8u);
  EXPECT_EQ(t.stride(), 1u);
  EXPECT_FALSE(t.tail());
  EXPECT_EQ(t.rows()[5].env_steps, 50.0);
  EXPECT_EQ(t.rows()[5].values[1], -5.0);
}

TEST(SeriesTable, HalvesItsResolutionWhenFullAndReportsTheNewestSample) {
  SeriesTable t({"v"}, 4);
  for (int i = 0; i < 10; ++i) t.add(i, i, {1.0 * i});
  // 0 1 2 3 | 4: halve to 0 2, stride 2, keep 4; 6 | 8: halve to 0 4, stride 4, keep 8; 9 is the tail.
  ASSERT_EQ(t.rows().size(), 3u);
  EXPECT_EQ(t.stride(), 4u);
  EXPECT_EQ(t.samples(), 10u);
  EXPECT_EQ(t.rows()[0].t_s, 0.0);
  EXPECT_EQ(t.rows()[1].t_s, 4.0);
  EXPECT_EQ(t.rows()[2].t_s, 8.0);
  ASSERT_TRUE(t.tail());
  EXPECT_EQ(t.tail()->t_s, 9.0);
  t.add(10, 10, {10.0});  // not due (stride 4): replaces the tail
  EXPECT_EQ(t.tail()->t_s, 10.0);
  t.add(11, 11, {11.0});
  t.add(12, 12, {12.0});  // due: kept, no tail
  EXPECT_EQ(t.rows().back().t_s, 12.0);
  EXPECT_FALSE(t.tail());
}

TEST(SeriesTable, LongRunsStayBoundedAndEvenlySpacedFromTheStart) {
  SeriesTable t({"v"}, 64);
  for (int i = 0; i < 100000; ++i) t.add(i, i, {0.0});
  EXPECT_LE(t.rows().size(), 64u);
  EXPECT_GT(t.rows().size(), 32u);
  for (std::size_t k = 0; k < t.rows().size(); ++k)
    EXPECT_EQ(t.rows()[k].t_s, static_cast<double>(k * t.stride())) << "row " << k;
  ASSERT_TRUE(t.tail());
  EXPECT_EQ(t.tail()->t_s, 99999.0);
}

TEST(MonitorHistory, EnvStepsStagesAndRestarts) {
  MonitorHistory h(16, 100);
  h.on_actor(actor(0, 100), 1.0);
  h.on_actor(actor(1, 50), 1.1);
  EXPECT_EQ(h.env_steps(), 150.0);  // no learner yet: the actors' sum
  EXPECT_FALSE(h.stage());
  h.on_learner(learner(10, 140, 0, 5.0), 1.5);
  EXPECT_EQ(h.env_steps(), 150.0);  // a running maximum: the learner's 140 does not fold it back
  h.on_learner(learner(20, 400, 0, 6.0), 2.5);
  EXPECT_EQ(h.env_steps(), 400.0);  // the learner's count once heard
  h.on_learner(learner(30, 500, 1, 7.0), 3.5);
  h.on_learner(learner(40, 600, 2, 8.0), 4.5);
  ASSERT_EQ(h.stage_changes().size(), 2u);
  EXPECT_EQ(h.stage_changes()[0].from, 0u);
  EXPECT_EQ(h.stage_changes()[0].to, 1u);
  EXPECT_EQ(h.stage_changes()[0].updates, 30u);
  EXPECT_EQ(h.stage_changes()[0].env_steps, 500.0);
  EXPECT_EQ(*h.stage(), 2u);
  h.on_learner(learner(35, 550, 1, 0.5), 5.5);  // resumed from an older checkpoint
  h.on_actor(actor(1, 5, 2), 5.6);              // a new instance of actor 1
  std::vector<std::string> kinds;
  for (const auto& e : h.events()) kinds.push_back(e.kind + ": " + e.text);
  auto has = [&](const std::string& s) {
    for (const auto& k : kinds)
      if (k.find(s) != std::string::npos) return true;
    return false;
  };
  EXPECT_TRUE(has("actor: actor 0 heard"));
  EXPECT_TRUE(has("stage: learner heard at stage 0"));
  EXPECT_TRUE(has("promotion: stage 0 -> 1 at update 30"));
  EXPECT_TRUE(has("promotion: stage 1 -> 2 at update 40"));
  EXPECT_TRUE(has("stage: stage 2 -> 1"));
  EXPECT_TRUE(has("restart: learner restarted"));
  EXPECT_TRUE(has("restart: actor 1 restarted"));
  EXPECT_EQ(h.env_steps(), 600.0);
  EXPECT_EQ(h.learner().samples(), 5u);
  EXPECT_EQ(h.actors().at(1).samples(), 2u);
}

TEST(MonitorHistory, EventListIsBoundedAndCountsWhatItDropped) {
  MonitorHistory h(16, 3);
  for (int i = 0; i < 5; ++i) {
    const std::string n = std::to_string(i);  // (not "p" + to_string(i): GCC 12's false -Wrestrict)
    h.on_participant({Clock::time_point{}, n, std::string("p").append(n), "discovered"}, i);
  }
  ASSERT_EQ(h.events().size(), 3u);
  EXPECT_EQ(h.events().front().text, "p2 discovered");
  EXPECT_EQ(h.events_dropped(), 2u);
}

TEST(MonitorHistory, HistoryJsonHasAColumnPerChartedFieldAndExactCounts) {
  MonitorHistory h(4, 10);
  for (int i = 0; i < 6; ++i) {
    auto l = learner(1000000007ull + i, 123456789ull + i, i / 3, i);
    if (i == 2) l.critic_loss(std::nan(""));  // not finite: null in JSON
    h.on_learner(l, 0.5 * i);
  }
  h.on_actor(actor(3, 7), 1.0);
  msg::ReplayStats r;
  r.schema_version(msg::TYPES_VERSION);
  r.size(42);
  h.on_replay(r, 1.2);
  const std::string json = h.json(9.0);
  const Struct s = parse(json);
  EXPECT_EQ(at(s, "t_s").number_value(), 9.0);
  EXPECT_EQ(at(s, "stage").number_value(), 1.0);
  EXPECT_EQ(at(s, "stage_changes").list_value().values_size(), 1);
  const auto& lt = at(s, "learner").struct_value();
  EXPECT_EQ(at(lt, "samples").number_value(), 6.0);
  EXPECT_EQ(at(lt, "stride").number_value(), 2.0);
  const auto& cols = at(lt, "columns").struct_value();
  // t_s, run_env_steps and every LearnerStats field but schema_version.
  EXPECT_EQ(cols.fields_size(), static_cast<int>(2 + columns_of<msg::LearnerStats>().size() - 1));
  EXPECT_EQ(cols.fields().count("schema_version"), 0u);
  // Rows 0 2 4 (stride 2 after the halving) and the tail 5.
  const auto& updates = at(cols, "updates").list_value();
  ASSERT_EQ(updates.values_size(), 4);
  EXPECT_NE(json.find("\"updates\":[1000000007,1000000009,1000000011,1000000012]"), std::string::npos) << json;
  EXPECT_EQ(at(cols, "critic_loss").list_value().values(1).kind_case(), Value::kNullValue);  // sample 2
  const auto& actors = at(s, "actors").struct_value();
  const auto& a3 = at(actors, "3").struct_value();
  const auto& acols = at(a3, "columns").struct_value();
  EXPECT_EQ(acols.fields().count("actor_id"), 0u);
  EXPECT_EQ(acols.fields().count("instance"), 0u);
  EXPECT_EQ(at(acols, "steps_per_second").list_value().values(0).number_value(), 103.0);
  const auto& rcols = at(at(s, "replay").struct_value(), "columns").struct_value();
  EXPECT_EQ(at(rcols, "size").list_value().values(0).number_value(), 42.0);
}

TEST(MonitorHistory, NonFiniteValuesAreNull) {
  MonitorHistory h(4, 10);
  auto l = learner(1, 1, 0, 1);
  l.critic_loss(std::nan(""));
  l.actor_loss(INFINITY);
  h.on_learner(l, 0);
  const std::string json = h.json(1);
  EXPECT_NE(json.find("\"critic_loss\":[null]"), std::string::npos) << json;
  EXPECT_NE(json.find("\"actor_loss\":[null]"), std::string::npos) << json;
  parse(json);
}

TEST(StateJson, LatestSamplesWithAgesLagAndParticipants) {
  MonitorState st;
  MonitorHistory h;
  const Clock::time_point t0{};
  auto l = learner(100, 5000, 2, 10);
  l.policy_version(50);
  ASSERT_TRUE(st.on_learner(l, t0));
  h.on_learner(l, 0);
  auto a = actor(1, 2500);
  a.policy_version(47);
  ASSERT_TRUE(st.on_actor(a, t0 - 2s));
  h.on_actor(a, 0);
  st.on_participant({t0, "01.0f", "skyforge_learner", "discovered"});
  st.on_participant({t0, "01.0e", "skyforge_actor_1", "dropped"});
  const std::string json = state_json(st, h, t0 + 2s, 12.5, 17);
  const Struct s = parse(json);
  EXPECT_EQ(at(s, "domain").number_value(), 17.0);
  EXPECT_EQ(at(s, "t_s").number_value(), 12.5);
  EXPECT_EQ(at(s, "stage").number_value(), 2.0);
  EXPECT_EQ(at(s, "env_steps").number_value(), 5000.0);
  EXPECT_EQ(at(s, "participants_alive").number_value(), 1.0);
  EXPECT_EQ(at(s, "participants").list_value().values_size(), 2);
  const auto& ls = at(s, "learner").struct_value();
  EXPECT_EQ(at(ls, "updates").number_value(), 100.0);
  EXPECT_EQ(at(ls, "age_s").number_value(), 2.0);
  EXPECT_FALSE(at(ls, "stale").bool_value());
  const auto& as = at(s, "actors").list_value().values(0).struct_value();
  EXPECT_EQ(at(as, "actor_id").number_value(), 1.0);
  EXPECT_EQ(at(as, "policy_lag").number_value(), 3.0);
  EXPECT_TRUE(at(as, "stale").bool_value());  // 4 s old
  // An actor already on a newer version than the learner's last stats: the learner is at least
  // there, so that actor's lag is 0 and the other's counts from it.
  auto b = actor(2, 100);
  b.policy_version(52);
  ASSERT_TRUE(st.on_actor(b, t0));
  const Struct s2 = parse(state_json(st, h, t0 + 2s, 12.5, 17));
  const auto& list = at(s2, "actors").list_value();
  ASSERT_EQ(list.values_size(), 2);
  EXPECT_EQ(at(list.values(0).struct_value(), "policy_lag").number_value(), 5.0);
  EXPECT_EQ(at(list.values(1).struct_value(), "policy_lag").number_value(), 0.0);
  EXPECT_EQ(at(s, "replay").kind_case(), Value::kNullValue);
}

}  // namespace
}  // namespace skyforge::monitor
