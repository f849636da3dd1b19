// The pieces skyforge_monitor's topic tools share (topic_tools.cpp: --echo, --list;
// recording.cpp: --record, --replay): who is on the domain (DiscoveryBook), the tools'
// participant options, and a reader of any topic by name (Tap). Internal to the monitor.
#pragma once

#include <algorithm>
#include <chrono>
#include <cstring>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "skyforge/monitor/monitor_node.h"
#include "skyforge/dds/topics.h"
#include "skyforge/monitor/topic_fields.h"

namespace skyforge::monitor::taps {

namespace fdds = eprosima::fastdds::dds;
namespace rtps = eprosima::fastrtps::rtps;

inline PeerId peer_of(const rtps::GuidPrefix_t& p) {
  PeerId id{};
  std::copy(std::begin(p.value), std::end(p.value), id.begin());
  return id;
}

// Who is on the domain: participant names by GUID prefix, and every endpoint's topic, type and
// participant (Fast DDS's discovery callbacks, called on its own threads).
class DiscoveryBook : public fdds::DomainParticipantListener {
 public:
  struct Endpoints {
    std::string type;
    std::map<rtps::GUID_t, PeerId> writers, readers;
  };

  void on_participant_discovery(fdds::DomainParticipant*, rtps::ParticipantDiscoveryInfo&& info) override {
    if (info.status != rtps::ParticipantDiscoveryInfo::DISCOVERED_PARTICIPANT) return;  // keep the names of the gone
    std::lock_guard<std::mutex> lock(mu_);
    names_[peer_of(info.info.m_guid.guidPrefix)] = info.info.m_participantName.to_string();
  }
  void on_publisher_discovery(fdds::DomainParticipant*, rtps::WriterDiscoveryInfo&& info) override {
    note(info.info.topicName().to_string(), info.info.typeName().to_string(), info.info.guid(),
         info.status == rtps::WriterDiscoveryInfo::REMOVED_WRITER, true);
  }
  void on_subscriber_discovery(fdds::DomainParticipant*, rtps::ReaderDiscoveryInfo&& info) override {
    note(info.info.topicName().to_string(), info.info.typeName().to_string(), info.info.guid(),
         info.status == rtps::ReaderDiscoveryInfo::REMOVED_READER, false);
  }

  std::string name_of(const PeerId& p) const {
    std::lock_guard<std::mutex> lock(mu_);
    auto it = names_.find(p);
    return it == names_.end() ? to_string(p) : it->second;
  }
  std::map<std::string, Endpoints> endpoints() const {
    std::lock_guard<std::mutex> lock(mu_);
    return endpoints_;
  }

 private:
  void note(const std::string& topic, const std::string& type, const rtps::GUID_t& guid, bool removed, bool writer) {
    std::lock_guard<std::mutex> lock(mu_);
    auto& e = endpoints_[topic];
    if (e.type.empty()) e.type = type;
    auto& side = writer ? e.writers : e.readers;
    if (removed)
      side.erase(guid);
    else
      side[guid] = peer_of(guid.guidPrefix);
  }

  mutable std::mutex mu_;
  std::map<PeerId, std::string> names_;
  std::map<std::string, Endpoints> endpoints_;
};

inline dds::DomainOptions tool_domain(const Options& o, DiscoveryBook& book, const char* name) {
  dds::DomainOptions d;
  d.domain_id = o.domain;
  d.profiles_file = o.qos_file;
  d.participant_profile = o.profile;
  d.name = name;
  d.listener = &book;
  if (!o.security_dir.empty()) {
    d.security_dir = o.security_dir;
    d.role = "monitor";
  }
  return d;
}

// Readers of the reliable data topics read best effort (the file comment says why).
inline const char* observer_profile(const char* reader_profile) {
  return std::strcmp(reader_profile, "transitions_reader") == 0 ? "observer_reader" : reader_profile;
}

// A reader of one topic, whatever its type: hands each valid sample to the callbacks.
class Tap {
 public:
  virtual ~Tap() = default;
  virtual const char* topic() const = 0;
  // Takes one sample if there is one within `timeout`: its JSON and CDR bytes as asked.
  virtual bool poll(std::chrono::milliseconds timeout, bool full, std::string* json, std::string* cdr, PeerId* from) = 0;
  virtual std::uint64_t undecodable() const = 0;
};

template <class T>
class TapOf final : public Tap {
  using Topic = dds::TopicOf<T>;

 public:
  explicit TapOf(dds::Participant& p) : p_(p), reader_(p, Topic::name, observer_profile(Topic::reader_profile)) {}
  const char* topic() const override { return Topic::name; }
  bool poll(std::chrono::milliseconds timeout, bool full, std::string* json, std::string* cdr, PeerId* from) override {
    if (!reader_.take(sample_, timeout, from)) return false;
    if (json) *json = sample_json(sample_, full);
    if (cdr) {
      rtps::SerializedPayload_t payload(type_.getSerializedSizeProvider(&sample_)());
      if (!type_.serialize(&sample_, &payload)) throw std::runtime_error(std::string("cannot encode a sample of ") + topic());
      cdr->assign(reinterpret_cast<const char*>(payload.data), payload.length);
    }
    return true;
  }
  std::uint64_t undecodable() const override {
    const auto* c = p_.decode_counter(Topic::name);
    return c ? c->undecodable() : 0;
  }

 private:
  dds::Participant& p_;
  dds::Reader<T, typename Topic::PubSub> reader_;
  typename Topic::PubSub type_;  // encodes samples for --record
  T sample_;
};

inline std::unique_ptr<Tap> make_tap(dds::Participant& p, const std::string& topic) {
  std::unique_ptr<Tap> tap;
  for_each_type([&](auto tag) {
    using T = typename decltype(tag)::type;
    if (!tap && topic == dds::TopicOf<T>::name) tap = std::make_unique<TapOf<T>>(p);
  });
  return tap;
}

// The topic table (dds::TopicOf) as data, in for_each_type's order: each topic's name, its
// type's DDS name (skyforge::msg::X), its writers' QoS profile, and whether it is latched.
struct TopicInfo {
  std::string name, type, writer_profile;
  bool latched = false;
};
inline const std::vector<TopicInfo>& topic_table() {
  static const std::vector<TopicInfo> table = [] {
    std::vector<TopicInfo> out;
    for_each_type([&](auto tag) {
      using Topic = dds::TopicOf<typename decltype(tag)::type>;
      const std::string profile = Topic::writer_profile;
      out.push_back({Topic::name, typename Topic::PubSub().getName(), profile, profile == "latched_writer"});
    });
    return out;
  }();
  return table;
}
// `topic`'s entry, or nullptr when it is no Skyforge topic.
inline const TopicInfo* topic_info(const std::string& topic) {
  for (const auto& t : topic_table())
    if (t.name == topic) return &t;
  return nullptr;
}

inline std::vector<std::string> all_topics() {
  std::vector<std::string> out;
  for (const auto& t : topic_table()) out.push_back(t.name);
  return out;
}

// What a dashboard or a later look needs, a few samples a second: the stats, the stage and the
// evaluations (the data topics carry about 100 MB a second: --topics all).
inline std::vector<std::string> default_record_topics() {
  return {dds::kActorStatsTopic, dds::kReplayStatsTopic, dds::kLearnerStatsTopic, dds::kStageTopic,
          dds::kEvaluationsTopic};
}

struct Deadline {
  explicit Deadline(double s) : end(s > 0 ? Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(s)) : Clock::time_point::max()) {}
  bool passed() const { return Clock::now() >= end; }
  Clock::time_point end;
};

inline double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

}  // namespace skyforge::monitor::taps
