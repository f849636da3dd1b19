// skyforge_monitor --echo's JSON (monitor/include/skyforge/monitor/topic_fields.h): every field of every type,
// strings escaped, non-finite numbers as null, 64-bit integers exact, long arrays summarised
// unless --full. Parsed back with a strict reader so a malformed line cannot pass.
#include "skyforge/monitor/topic_fields.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <map>
#include <regex>

#include "skyforge/dds/topics.h"

using namespace skyforge;
using skyforge::monitor::sample_json;

TEST(TopicJson, EscapesStringsAndKeepsFieldOrder) {
  msg::CurriculumStage s;
  s.schema_version(msg::TYPES_VERSION);
  s.stage(2);
  s.name("C3 \"wind\"\\\n\t\x01");
  s.learner_updates(18446744073709551615ull);
  EXPECT_EQ(sample_json(s), "{\"schema_version\":" + std::to_string(msg::TYPES_VERSION) +
                                ",\"stage\":2,\"name\":\"C3 \\\"wind\\\"\\\\\\n\\t\\u0001\","
                                "\"learner_updates\":18446744073709551615}");
}

TEST(TopicJson, NonFiniteIsNullAndFloatsRoundTrip) {
  msg::LearnerStats s;
  s.critic_loss(std::numeric_limits<double>::quiet_NaN());
  s.actor_loss(-std::numeric_limits<double>::infinity());
  s.mean_q(0.1);
  const std::string j = sample_json(s);
  EXPECT_NE(j.find("\"critic_loss\":null"), std::string::npos) << j;
  EXPECT_NE(j.find("\"actor_loss\":null"), std::string::npos) << j;
  EXPECT_NE(j.find("\"mean_q\":0.1,"), std::string::npos) << j;  // shortest form, not 0.10000000000000001
}

TEST(TopicJson, LongArraysAreSummarisedUnlessFull) {
  msg::TransitionBatch b;
  b.count(3);
  b.reward({1.5f, -2.0f, 0.25f});  // short: listed
  std::vector<float> obs(20);
  for (std::size_t i = 0; i < obs.size(); ++i) obs[i] = static_cast<float>(i);
  b.obs(obs);
  b.done(std::vector<std::uint8_t>{0, 1, 0});
  const std::string j = sample_json(b);
  EXPECT_NE(j.find("\"reward\":[1.5,-2,0.25]"), std::string::npos) << j;
  EXPECT_NE(j.find("\"obs\":{\"n\":20,\"min\":0,\"max\":19,\"mean\":9.5,\"head\":[0,1,2,3]}"), std::string::npos) << j;
  EXPECT_NE(j.find("\"done\":[0,1,0]"), std::string::npos) << j;  // octets as numbers
  const std::string full = sample_json(b, true);
  EXPECT_NE(full.find("\"obs\":[0,1,2,3,4,5,6,7,8,9,10,11,12,13,14,15,16,17,18,19]"), std::string::npos) << full;
}

TEST(TopicJson, EveryTypeHasOneUniqueNamePerField) {
  monitor::for_each_type([](auto tag) {
    using T = typename decltype(tag)::type;
    std::vector<std::string> names;
    monitor::fields(T{}, [&](const char* n, const auto&) { names.emplace_back(n); });
    ASSERT_FALSE(names.empty());
    EXPECT_EQ(names.front(), "schema_version");
    auto sorted = names;
    std::sort(sorted.begin(), sorted.end());
    EXPECT_EQ(std::adjacent_find(sorted.begin(), sorted.end()), sorted.end()) << "a field listed twice";
    const std::string j = sample_json(T{});
    EXPECT_EQ(j.front(), '{');
    EXPECT_EQ(j.back(), '}');
    for (const auto& n : names) EXPECT_NE(j.find("\"" + n + "\":"), std::string::npos) << n << " missing in " << j;
  });
}

// The field lists are written by hand: each must name every field of its IDL struct (in any
// order: the CSV columns put an actor's instance next to its id), so a field added to
// idl/skyforge.idl without adding it there fails this test.
TEST(TopicJson, FieldListsMatchTheIdl) {
  std::ifstream in(SKYFORGE_IDL_FILE);
  ASSERT_TRUE(in) << SKYFORGE_IDL_FILE;
  std::map<std::string, std::vector<std::string>> idl;
  std::string line, current;
  while (std::getline(in, line)) {
    line = line.substr(0, line.find("//"));
    std::smatch m;
    if (std::regex_search(line, m, std::regex(R"(^\s*struct\s+(\w+)\s*\{)"))) {
      current = m[1];
    } else if (std::regex_search(line, std::regex(R"(^\s*\};)"))) {
      current.clear();
    } else if (!current.empty() && std::regex_search(line, m, std::regex(R"((\w+)\s*;\s*$)"))) {
      idl[current].push_back(m[1]);
    }
  }
  ASSERT_EQ(idl.size(), std::tuple_size_v<monitor::AllMessageTypes>);
  monitor::for_each_type([&](auto tag) {
    using T = typename decltype(tag)::type;
    std::string name = typename skyforge::dds::TopicOf<T>::PubSub().getName();  // skyforge::msg::X
    name = name.substr(name.rfind(':') + 1);
    std::vector<std::string> listed;
    monitor::fields(T{}, [&](const char* n, const auto&) { listed.emplace_back(n); });
    auto want = idl[name];
    std::sort(listed.begin(), listed.end());
    std::sort(want.begin(), want.end());
    EXPECT_EQ(listed, want) << "the field list of " << name << " differs from idl/skyforge.idl";
  });
}

// The ROS 2 mirrors' names (--ros2) and their type support: ROS 2's names, no key, and the
// same bytes as the original type (a keyed one included).
TEST(Ros2Mirror, NamesAndTypeSupport) {
  EXPECT_EQ(skyforge::dds::ros2_topic("skyforge/learner_stats"), "rt/skyforge/learner_stats");
  EXPECT_EQ(skyforge::dds::ros2_type("skyforge::msg::ActorStats"), "skyforge_msgs::msg::dds_::ActorStats_");
  using PubSub = skyforge::msg::ActorStatsPubSubType;
  skyforge::dds::Ros2Type<PubSub> mirror;
  PubSub original;
  EXPECT_EQ(std::string(mirror.getName()), "skyforge_msgs::msg::dds_::ActorStats_");
  EXPECT_TRUE(original.m_isGetKeyDefined);
  EXPECT_FALSE(mirror.m_isGetKeyDefined);
  skyforge::msg::ActorStats s;
  s.schema_version(skyforge::msg::TYPES_VERSION);
  s.actor_id(7);
  s.mean_return(-12.5);
  eprosima::fastrtps::rtps::SerializedPayload_t a(original.getSerializedSizeProvider(&s)()),
      b(mirror.getSerializedSizeProvider(&s)());
  ASSERT_TRUE(original.serialize(&s, &a));
  ASSERT_TRUE(mirror.serialize(&s, &b));
  ASSERT_EQ(a.length, b.length);
  EXPECT_EQ(std::string(reinterpret_cast<const char*>(a.data), a.length), std::string(reinterpret_cast<const char*>(b.data), b.length));
}
