// Thin RAII layer over Fast DDS 2.9 for Skyforge's processes: a participant created from the
// QoS profile file, and typed writers/readers created from named profiles. Every blocking call
// takes a timeout. Processes own these; no core library includes this header. Optional secure
// mode: DomainOptions::security_dir turns on DDS Security (builtin plugins) for the participant.
#pragma once

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantListener.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

#include <array>
#include <atomic>
#include <chrono>
#include <map>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "skyforge/common/peer_binding.h"

namespace skyforge::dds {

class DdsError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Topic names (one table in README.md).
inline constexpr const char* kTransitionsTopic = "skyforge/transitions";
inline constexpr const char* kWeightsTopic = "skyforge/policy_weights";
inline constexpr const char* kStageTopic = "skyforge/curriculum_stage";
inline constexpr const char* kActorStatsTopic = "skyforge/actor_stats";
inline constexpr const char* kReplayStatsTopic = "skyforge/replay_stats";
inline constexpr const char* kLearnerStatsTopic = "skyforge/learner_stats";
inline constexpr const char* kEpisodesTopic = "skyforge/episodes";
inline constexpr const char* kSampleRequestsTopic = "skyforge/sample_requests";
inline constexpr const char* kSampleBatchesTopic = "skyforge/sample_batches";
inline constexpr const char* kPrioritiesTopic = "skyforge/priority_updates";
inline constexpr const char* kFlowTopic = "skyforge/replay_flow";
inline constexpr const char* kEvaluationsTopic = "skyforge/evaluations";

struct DomainOptions {
  int domain_id = 0;                          // 0..232
  std::string profiles_file;                  // QoS XML (deploy/qos/skyforge_qos.xml)
  std::string participant_profile = "skyforge_local";
  std::string name = "skyforge";
  // Optional; must outlive the Participant. Attached with StatusMask::none(): Fast DDS calls
  // on_participant_discovery regardless of the mask, and no entity status is routed to it.
  eprosima::fastdds::dds::DomainParticipantListener* listener = nullptr;
  // Secure mode (DDS Security with the builtin plugins; docs/DEPLOY.md "Secure mode"): the
  // directory made by deploy/security.sh, and this process's role in it (replay, learner,
  // actor, monitor: its identity and permissions). Empty = no security. `identity` names
  // this process's own identity directory (actor_<id>, deploy/security.sh --actors): used when
  // it exists under security_dir, else the role's shared one.
  std::string security_dir;
  std::string role;
  std::string identity;
  // ROS 2 names too (--ros2): every TopicWriter also writes its samples to rt/<topic> as type
  // skyforge_msgs::msg::dds_::<Type>_ (topics.h says when).
  bool ros2 = false;
};

// The roles deploy/security.sh makes identities and permissions for.
inline constexpr const char* kSecurityRoles[] = {"replay", "learner", "actor", "monitor"};

// The identity directory (relative to `dir`) a process of `role` uses: `identity` when it is
// non-empty and DIR/identity is a directory, else `role`.
std::string security_identity(const std::string& dir, const std::string& role, const std::string& identity = "");

// The dds.sec.* participant properties for `role` under `dir` (file:// URIs of absolute
// paths), in the order Fast DDS documents them: the certificate, key and permissions in the
// directory security_identity() picks, and DIR/identity_crl.pem (deploy/security.sh
// --revoke) when it exists. Throws DdsError naming the first missing or unreadable file, or
// an unknown role.
std::vector<std::pair<std::string, std::string>> security_properties(const std::string& dir, const std::string& role,
                                                                     const std::string& identity = "");

// Path of the QoS file: $SKYFORGE_QOS_FILE if set, else `fallback`.
std::string qos_file_from_env(const std::string& fallback);

// The generated type support with a deserialize() that never throws. fastddsgen's code lets
// some fastcdr exceptions escape (BadParamException on a corrupt encapsulation header, found by
// fuzz_samples), which would unwind through Fast DDS into a reader's take() and end the
// process: a peer must not be able to do that. A payload that does not deserialize is dropped.
// Payloads that failed to decode are counted (Fast DDS drops them inside take(), so a reader
// never sees them): Reader::undecodable() reports them, and the processes count them as
// rejected messages.
class DecodeCounter {
 public:
  std::uint64_t undecodable() const { return undecodable_.load(std::memory_order_relaxed); }

 protected:
  std::atomic<std::uint64_t> undecodable_{0};
};

template <class PubSub>
class SafeType : public PubSub, public DecodeCounter {
 public:
  bool deserialize(eprosima::fastrtps::rtps::SerializedPayload_t* payload, void* data) override {
    bool ok = false;
    try {
      ok = PubSub::deserialize(payload, data);
    } catch (...) {
      ok = false;
    }
    if (!ok) count_failure(payload);
    return ok;
  }

 private:
  // Fast DDS decodes a received sample more than once: to compute the instance key of a keyed
  // topic when it arrives, and again in take(). A failure is counted once per distinct
  // payload (buffer, length, content hash) among the last 256 failures.
  void count_failure(const eprosima::fastrtps::rtps::SerializedPayload_t* payload) {
    std::uint64_t h = 1469598103934665603ull ^ reinterpret_cast<std::uintptr_t>(payload->data) ^
                      (std::uint64_t{payload->length} << 40);
    for (std::uint32_t i = 0; i < payload->length; ++i) h = (h ^ payload->data[i]) * 1099511628211ull;
    std::lock_guard<std::mutex> lock(mu_);
    for (std::uint64_t k : recent_)
      if (k == h) return;
    recent_[next_++ % recent_.size()] = h;
    undecodable_.fetch_add(1, std::memory_order_relaxed);
  }
  std::mutex mu_;
  std::array<std::uint64_t, 256> recent_{};
  std::size_t next_ = 0;
};

class Participant {
 public:
  explicit Participant(const DomainOptions& opt);
  ~Participant();
  Participant(const Participant&) = delete;
  Participant& operator=(const Participant&) = delete;

  eprosima::fastdds::dds::DomainParticipant* get() const { return participant_; }
  eprosima::fastdds::dds::Publisher* publisher() const { return publisher_; }
  eprosima::fastdds::dds::Subscriber* subscriber() const { return subscriber_; }
  // The topic `name` of type PubSub (registered on first use; one Topic object per name).
  template <class PubSub>
  eprosima::fastdds::dds::Topic* topic(const std::string& name) {
    auto it = topics_.find(name);
    if (it != topics_.end()) return it->second;
    auto* safe = new SafeType<PubSub>();
    eprosima::fastdds::dds::TypeSupport type(safe);
    if (type.register_type(participant_) != eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK)
      throw DdsError("cannot register type " + type.get_type_name());
    // A type already registered by another topic keeps its first instance: count with that.
    const DecodeCounter* counter = safe;
    if (auto registered = participant_->find_type(type.get_type_name()); registered.get() != nullptr)
      if (auto* c = dynamic_cast<const DecodeCounter*>(registered.get())) counter = c;
    auto* t = participant_->create_topic(name, type.get_type_name(), eprosima::fastdds::dds::TOPIC_QOS_DEFAULT);
    if (!t) throw DdsError("cannot create topic " + name);
    topics_.emplace(name, t);
    counters_.emplace(name, counter);
    return t;
  }
  // Whether this participant also writes the ROS 2 mirrors (DomainOptions::ros2).
  bool ros2() const { return ros2_; }
  // The decode-failure counter of topic `name`'s type in this participant (after topic()).
  const DecodeCounter* decode_counter(const std::string& name) const {
    auto it = counters_.find(name);
    return it == counters_.end() ? nullptr : it->second;
  }

 private:
  eprosima::fastdds::dds::DomainParticipant* participant_ = nullptr;
  eprosima::fastdds::dds::Publisher* publisher_ = nullptr;
  eprosima::fastdds::dds::Subscriber* subscriber_ = nullptr;
  std::map<std::string, eprosima::fastdds::dds::Topic*> topics_;
  std::map<std::string, const DecodeCounter*> counters_;
  bool ros2_ = false;
};

enum class WriteResult { kOk, kTimeout, kError };

inline eprosima::fastrtps::Duration_t to_dds_duration(std::chrono::milliseconds timeout) {
  const auto ns = std::chrono::duration_cast<std::chrono::nanoseconds>(timeout).count();
  return {static_cast<int32_t>(ns / 1000000000), static_cast<uint32_t>(ns % 1000000000)};
}

template <class T, class PubSub>
class Writer {
 public:
  Writer(Participant& p, const std::string& topic, const std::string& profile) : p_(p) {
    writer_ = p.publisher()->create_datawriter_with_profile(p.topic<PubSub>(topic), profile);
    if (!writer_) throw DdsError("cannot create writer on " + topic + " with profile " + profile);
  }
  ~Writer() { p_.publisher()->delete_datawriter(writer_); }
  Writer(const Writer&) = delete;
  Writer& operator=(const Writer&) = delete;

  // Blocks up to the profile's max_blocking_time when the reliable window is full.
  WriteResult write(const T& sample) {
    const auto rc = writer_->write(const_cast<T*>(&sample), eprosima::fastdds::dds::HANDLE_NIL);
    if (rc == eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) return WriteResult::kOk;
    if (rc == eprosima::fastrtps::types::ReturnCode_t::RETCODE_TIMEOUT) return WriteResult::kTimeout;
    return WriteResult::kError;
  }
  int matched() const {
    eprosima::fastdds::dds::PublicationMatchedStatus st;
    writer_->get_publication_matched_status(st);
    return st.current_count;
  }
  // Waits until at least n readers match; false on timeout.
  bool wait_for_readers(int n, std::chrono::milliseconds timeout) const;
  // Waits until every sample written so far is acknowledged by the readers (reliable only).
  bool wait_for_acks(std::chrono::milliseconds timeout) const {
    return writer_->wait_for_acknowledgments(to_dds_duration(timeout)) == eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK;
  }

 private:
  Participant& p_;
  eprosima::fastdds::dds::DataWriter* writer_ = nullptr;
};

// The participant (GUID prefix) of a writer's GUID, or of a sample's publication handle.
inline PeerId peer_of(const eprosima::fastrtps::rtps::InstanceHandle_t& h) {
  PeerId id{};
  for (std::size_t i = 0; i < id.size(); ++i) id[i] = h.value[i];
  return id;
}

// The writers a reader is matched with, by participant (from subscription-matched events,
// which Fast DDS 2.9 does deliver; DataReader::get_matched_publications is unsupported there).
class MatchTracker : public eprosima::fastdds::dds::DataReaderListener {
 public:
  void on_subscription_matched(eprosima::fastdds::dds::DataReader*,
                               const eprosima::fastdds::dds::SubscriptionMatchedStatus& st) override {
    std::lock_guard<std::mutex> lock(mu_);
    const PeerId p = peer_of(st.last_publication_handle);
    if (st.current_count_change > 0) {
      ++writers_[p];
    } else if (st.current_count_change < 0) {
      auto it = writers_.find(p);
      if (it != writers_.end() && --it->second <= 0) writers_.erase(it);
    }
  }
  bool has_writer_from(const PeerId& p) const {
    std::lock_guard<std::mutex> lock(mu_);
    return writers_.count(p) > 0;
  }

 private:
  mutable std::mutex mu_;
  std::map<PeerId, int> writers_;
};

template <class T, class PubSub>
class Reader {
 public:
  Reader(Participant& p, const std::string& topic, const std::string& profile) : p_(p) {
    reader_ = p.subscriber()->create_datareader_with_profile(p.topic<PubSub>(topic), profile, &matches_,
                                                             eprosima::fastdds::dds::StatusMask::subscription_matched());
    if (!reader_) throw DdsError("cannot create reader on " + topic + " with profile " + profile);
    decode_ = p.decode_counter(topic);
  }
  ~Reader() { p_.subscriber()->delete_datareader(reader_); }
  Reader(const Reader&) = delete;
  Reader& operator=(const Reader&) = delete;

  // Takes the next valid sample into `out`, waiting up to `timeout`; false if none arrived.
  // With `from`, also the participant that wrote it.
  bool take(T& out, std::chrono::milliseconds timeout, PeerId* from = nullptr) {
    eprosima::fastdds::dds::SampleInfo info;
    auto got = [&] {
      if (reader_->take_next_sample(&out, &info) != eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK ||
          !info.valid_data)
        return false;
      if (from) *from = peer_of(info.publication_handle);
      return true;
    };
    if (got()) return true;
    eprosima::fastrtps::Duration_t d = to_dds_duration(timeout);
    while (reader_->wait_for_unread_message(d)) {
      if (got()) return true;
      d = eprosima::fastrtps::Duration_t(0, 0);
    }
    return false;
  }
  // Whether a writer of participant `p` is matched with this reader now.
  bool has_writer_from(const PeerId& p) const { return matches_.has_writer_from(p); }
  int matched() const {
    eprosima::fastdds::dds::SubscriptionMatchedStatus st;
    reader_->get_subscription_matched_status(st);
    return st.current_count;
  }
  // Received samples that did not decode (dropped by Fast DDS inside take()).
  std::uint64_t undecodable() const { return decode_ ? decode_->undecodable() : 0; }

 private:
  Participant& p_;
  MatchTracker matches_;  // declared before reader_'s use; the reader is deleted first (destructor body)
  eprosima::fastdds::dds::DataReader* reader_ = nullptr;
  const DecodeCounter* decode_ = nullptr;
};

template <class T, class PubSub>
bool Writer<T, PubSub>::wait_for_readers(int n, std::chrono::milliseconds timeout) const {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (matched() < n) {
    if (std::chrono::steady_clock::now() >= deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return true;
}

}  // namespace skyforge::dds
