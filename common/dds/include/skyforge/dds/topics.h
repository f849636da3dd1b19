// The topic table in code: for each message type, its topic name and the QoS profiles of its
// writers and readers (README "DDS topics" is the same table). Processes declare endpoints by
// type only, e.g. `TopicWriter<msg::TransitionBatch> tx(participant);`, so a name or profile
// can never be paired with the wrong type.
#pragma once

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

template <class T>
class TopicWriter : public Writer<T, typename TopicOf<T>::PubSub> {
 public:
  explicit TopicWriter(Participant& p) : Writer<T, typename TopicOf<T>::PubSub>(p, TopicOf<T>::name, TopicOf<T>::writer_profile) {}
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
