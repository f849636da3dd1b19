#include "skyforge/dds/dds.h"

#include <fastdds/dds/domain/DomainParticipantFactory.hpp>

#include <cstdlib>
#include <mutex>
#include <set>

namespace skyforge::dds {

namespace fdds = eprosima::fastdds::dds;
using eprosima::fastrtps::types::ReturnCode_t;

std::string qos_file_from_env(const std::string& fallback) {
  const char* env = std::getenv("SKYFORGE_QOS_FILE");
  return env && *env ? std::string(env) : fallback;
}

namespace {

// Loads each QoS file once per process (the factory keeps profiles globally).
void load_profiles(const std::string& path) {
  static std::mutex mu;
  static std::set<std::string> loaded;
  std::lock_guard<std::mutex> lock(mu);
  if (loaded.count(path)) return;
  if (fdds::DomainParticipantFactory::get_instance()->load_XML_profiles_file(path) != ReturnCode_t::RETCODE_OK)
    throw DdsError("cannot load the QoS profile file '" + path + "' (missing or invalid XML)");
  loaded.insert(path);
}

}  // namespace

Participant::Participant(const DomainOptions& opt) {
  if (opt.domain_id < 0 || opt.domain_id > 232)
    throw DdsError("DDS domain id must be in [0, 232], got " + std::to_string(opt.domain_id));
  if (opt.profiles_file.empty()) throw DdsError("no QoS profile file given");
  load_profiles(opt.profiles_file);
  auto* factory = fdds::DomainParticipantFactory::get_instance();
  fdds::DomainParticipantQos qos;
  if (factory->get_participant_qos_from_profile(opt.participant_profile, qos) != ReturnCode_t::RETCODE_OK)
    throw DdsError("no participant profile '" + opt.participant_profile + "' in " + opt.profiles_file);
  qos.name(opt.name);
  participant_ = factory->create_participant(static_cast<fdds::DomainId_t>(opt.domain_id), qos, opt.listener,
                                             fdds::StatusMask::none());
  if (!participant_) throw DdsError("cannot create a DDS participant on domain " + std::to_string(opt.domain_id));
  publisher_ = participant_->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
  subscriber_ = participant_->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
  if (!publisher_ || !subscriber_) throw DdsError("cannot create publisher/subscriber");
}

Participant::~Participant() {
  if (!participant_) return;
  participant_->delete_contained_entities();
  fdds::DomainParticipantFactory::get_instance()->delete_participant(participant_);
}

}  // namespace skyforge::dds
