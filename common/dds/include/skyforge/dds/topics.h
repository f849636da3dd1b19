// The topic table in code: for each message type, its topic name and the QoS profiles of its
// writers and readers (README "DDS topics" is the same table). Processes declare endpoints by
// type only, e.g. `TopicWriter<msg::TransitionBatch> tx(participant);`, so a name or profile
// can never be paired with the wrong type.
#pragma once

#include <spdlog/spdlog.h>

#include <chrono>
#include <memory>
#include <string>

#include "skyforge/dds/dds.h"
#include "skyforge/idl/skyforgePubSubTypes.h"

namespace skyforge::dds {

template <class T>
struct TopicOf;

#define SKYFORGE_TOPIC(Type, topic_name, writer, reader)            \
  template <>                                                       \
  struct TopicOf<msg::Type> {                                       \
    using PubSub = msg::Type##PubSubType;                           \
    static constexpr const char* name = topic_name;                 \
    static constexpr const char* writer_profile = writer;           \
    static constexpr const char* reader_profile = reader;           \
  }

SKYFORGE_TOPIC(TransitionBatch, kTransitionsTopic, "transitions_writer", "transitions_reader");
SKYFORGE_TOPIC(EpisodeBatch, kEpisodesTopic, "transitions_writer", "transitions_reader");
SKYFORGE_TOPIC(SampleRequest, kSampleRequestsTopic, "transitions_writer", "transitions_reader");
SKYFORGE_TOPIC(SampleBatch, kSampleBatchesTopic, "transitions_writer", "transitions_reader");
SKYFORGE_TOPIC(PriorityUpdate, kPrioritiesTopic, "transitions_writer", "transitions_reader");
SKYFORGE_TOPIC(ReplayFlow, kFlowTopic, "stats_writer", "stats_reader");
SKYFORGE_TOPIC(PolicyWeights, kWeightsTopic, "latched_writer", "latched_reader");
SKYFORGE_TOPIC(CurriculumStage, kStageTopic, "latched_writer", "latched_reader");
SKYFORGE_TOPIC(ActorStats, kActorStatsTopic, "stats_writer", "stats_reader");
SKYFORGE_TOPIC(ReplayStats, kReplayStatsTopic, "stats_writer", "stats_reader");
SKYFORGE_TOPIC(LearnerStats, kLearnerStatsTopic, "stats_writer", "stats_reader");
SKYFORGE_TOPIC(Evaluation, kEvaluationsTopic, "latched_writer", "latched_reader");

#undef SKYFORGE_TOPIC

// ROS 2's names for a topic and a type: a ROS 2 topic /skyforge/x is the DDS topic
// rt/skyforge/x, and a message skyforge_msgs/msg/T the DDS type skyforge_msgs::msg::dds_::T_.
inline std::string ros2_topic(const std::string& topic) { return "rt/" + topic; }
inline std::string ros2_type(const std::string& dds_type) {
  const auto at = dds_type.rfind("::");
  return "skyforge_msgs::msg::dds_::" + dds_type.substr(at == std::string::npos ? 0 : at + 2) + "_";
}

// A type as ROS 2 sees it: the same CDR encoding (for these final, flat types Fast DDS's CDR
// is ROS 2's), under ROS 2's type name and without a key (ROS 2 has none, and Fast DDS does
// not match a keyed endpoint with an unkeyed one).
template <class PubSub>
class Ros2Type : public PubSub {
 public:
  Ros2Type() {
    this->setName(ros2_type(PubSub().getName()).c_str());
    this->m_isGetKeyDefined = false;
  }
  bool getKey(void*, eprosima::fastrtps::rtps::InstanceHandle_t*, bool) override { return false; }
};

// The writer of a topic; with Participant::ros2() also its ROS 2 mirror on rt/<topic>
// (profile ros2_writer, or ros2_latched_writer for the latched topics). A mirror is written
// while a reader matches it; otherwise a stream's not at all (a status read per sample is its
// cost) and a latched topic's at most once a second, so a ROS 2 subscriber that comes later
// still finds the stage (written once) and weights at most a second old, while the weights,
// written hundreds of times a second, cost nothing when no one reads them. A mirror that
// cannot be created (secure mode: no permission for rt/ topics) is left out with a warning.
template <class T>
class TopicWriter : public Writer<T, typename TopicOf<T>::PubSub> {
  using Base = Writer<T, typename TopicOf<T>::PubSub>;
  using Mirror = Writer<T, Ros2Type<typename TopicOf<T>::PubSub>>;

 public:
  explicit TopicWriter(Participant& p) : Base(p, TopicOf<T>::name, TopicOf<T>::writer_profile) {
    if (!p.ros2()) return;
    latched_ = std::string(TopicOf<T>::writer_profile) == "latched_writer";
    try {
      mirror_ = std::make_unique<Mirror>(p, ros2_topic(TopicOf<T>::name), latched_ ? "ros2_latched_writer" : "ros2_writer");
    } catch (const DdsError& e) {
      spdlog::warn("--ros2: no mirror of {}: {}", TopicOf<T>::name, e.what());
    }
  }
  WriteResult write(const T& sample) {
    const WriteResult r = Base::write(sample);
    if (!mirror_) return r;
    if (mirror_->matched() > 0) {
      mirror_->write(sample);
    } else if (latched_) {
      const auto now = std::chrono::steady_clock::now();
      if (now >= next_unread_) {
        mirror_->write(sample);
        next_unread_ = now + std::chrono::seconds(1);
      }
    }
    return r;
  }

 private:
  std::unique_ptr<Mirror> mirror_;
  bool latched_ = false;
  std::chrono::steady_clock::time_point next_unread_{};  // a latched mirror's next write while unread
};

template <class T>
class TopicReader : public Reader<T, typename TopicOf<T>::PubSub> {
 public:
  explicit TopicReader(Participant& p) : Reader<T, typename TopicOf<T>::PubSub>(p, TopicOf<T>::name, TopicOf<T>::reader_profile) {}
};

// The text of idl/skyforge.idl (embedded at build time): one self-contained OMG IDL file that
// defines every message type, the schema an MCAP recording stores for each (encoding omgidl).
const char* idl_source();

// The QoS a writer of `profile` offers, as text for a recording's channel metadata:
// reliability, durability and history (kind and depth). Empty when the profile is unknown.
std::map<std::string, std::string> describe_writer_qos(Participant& p, const std::string& profile);

}  // namespace skyforge::dds
