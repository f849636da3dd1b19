#include "skyforge/dds/dds.h"
#include "skyforge/dds/topics.h"

#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/log/Log.hpp>
#include <spdlog/spdlog.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <set>

namespace skyforge::embedded {
extern const char* const skyforge_idl;  // idl/skyforge.idl (common/dds/CMakeLists.txt)
}

namespace skyforge::dds {

namespace fdds = eprosima::fastdds::dds;
using eprosima::fastrtps::types::ReturnCode_t;

std::string qos_file_from_env(const std::string& fallback) {
  const char* env = std::getenv("SKYFORGE_QOS_FILE");
  if (env && *env) return env;
  // A relative default that the working directory lacks: the source tree's copy, found from the
  // executable (build/<preset>/<area>/skyforge_x -> ../../../), so the tools run from anywhere.
  std::error_code ec;
  if (std::filesystem::path(fallback).is_relative() && !std::filesystem::exists(fallback, ec)) {
    const auto exe = std::filesystem::read_symlink("/proc/self/exe", ec);
    if (!ec) {
      const auto beside = exe.parent_path().parent_path().parent_path().parent_path() / fallback;
      if (std::filesystem::exists(beside, ec)) return beside.string();
    }
  }
  return fallback;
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

// The file `name` under `dir` as a file:// URI of its absolute path (Fast DDS strips
// "file://" and opens the rest, so a relative one would depend on the working directory).
std::string security_file(const std::filesystem::path& dir, const std::string& name, const std::string& role) {
  const std::filesystem::path p = std::filesystem::absolute(dir / name).lexically_normal();
  std::ifstream f(p);
  if (!f || f.peek() == std::ifstream::traits_type::eof())
    throw DdsError("secure mode (role " + role + "): " + p.string() +
                   " is missing, empty or unreadable (create the files with deploy/security.sh " + dir.string() + ")");
  return "file://" + p.string();
}

}  // namespace

std::string security_identity(const std::string& dir, const std::string& role, const std::string& identity) {
  // Only a missing directory falls back to the shared identity: an own directory with a
  // missing file is an error (security_file), never a silent switch to another identity.
  if (!identity.empty() && std::filesystem::is_directory(std::filesystem::path(dir) / identity)) return identity;
  return role;
}

std::vector<std::pair<std::string, std::string>> security_properties(const std::string& dir, const std::string& role,
                                                                     const std::string& identity) {
  bool known = false;
  for (const char* r : kSecurityRoles) known = known || role == r;
  if (!known)
    throw DdsError("secure mode: unknown role '" + role + "' (expected replay, learner, actor or monitor)");
  if (!std::filesystem::is_directory(dir))
    throw DdsError("secure mode: security directory '" + dir + "' does not exist (create it with deploy/security.sh " +
                   dir + ")");
  const std::filesystem::path d(dir);
  const std::string id = security_identity(dir, role, identity);
  const std::string auth = "dds.sec.auth.builtin.PKI-DH.", access = "dds.sec.access.builtin.Access-Permissions.";
  std::vector<std::pair<std::string, std::string>> props = {
      {"dds.sec.auth.plugin", "builtin.PKI-DH"},
      {auth + "identity_ca", security_file(d, "identity_ca.pem", role)},
      {auth + "identity_certificate", security_file(d, id + "/cert.pem", role)},
      {auth + "private_key", security_file(d, id + "/key.pem", role)},
  };
  // The revocation list is read once, when the participant is created (Fast DDS 2.9 PKI-DH:
  // validate_local_identity); from then on every remote certificate is checked against it in
  // the handshake, and so is this process's own certificate right here.
  if (std::filesystem::exists(d / "identity_crl.pem"))
    props.emplace_back(auth + "identity_crl", security_file(d, "identity_crl.pem", role));
  props.insert(props.end(), {
      {"dds.sec.access.plugin", "builtin.Access-Permissions"},
      {access + "permissions_ca", security_file(d, "permissions_ca.pem", role)},
      {access + "governance", security_file(d, "governance.p7s", role)},
      {access + "permissions", security_file(d, id + "/permissions.p7s", role)},
      {"dds.sec.crypto.plugin", "builtin.AES-GCM-GMAC"},
  });
  return props;
}

namespace {

// $SKYFORGE_FASTDDS_LOG=warning|info: Fast DDS's own log (transport health checks, port resets,
// discovery) at that verbosity on stdout, for post-mortems; its default reports errors only.
void apply_fastdds_log_level() {
  static std::once_flag once;
  std::call_once(once, [] {
    const char* env = std::getenv("SKYFORGE_FASTDDS_LOG");
    if (!env || !*env) return;
    const std::string v(env);
    if (v == "warning")
      fdds::Log::SetVerbosity(fdds::Log::Warning);
    else if (v == "info")
      fdds::Log::SetVerbosity(fdds::Log::Info);
    else
      spdlog::warn("SKYFORGE_FASTDDS_LOG='{}' ignored (warning or info)", v);
  });
}

}  // namespace

Participant::Participant(const DomainOptions& opt) : ros2_(opt.ros2) {
  apply_fastdds_log_level();
  if (opt.domain_id < 0 || opt.domain_id > 232)
    throw DdsError("DDS domain id must be in [0, 232], got " + std::to_string(opt.domain_id));
  if (opt.profiles_file.empty()) throw DdsError("no QoS profile file given");
  load_profiles(opt.profiles_file);
  auto* factory = fdds::DomainParticipantFactory::get_instance();
  fdds::DomainParticipantQos qos;
  if (factory->get_participant_qos_from_profile(opt.participant_profile, qos) != ReturnCode_t::RETCODE_OK)
    throw DdsError("no participant profile '" + opt.participant_profile + "' in " + opt.profiles_file);
  qos.name(opt.name);
  const bool secure = !opt.security_dir.empty();
  std::string identity;  // the identity directory in use (secure mode)
  if (secure) {
    for (auto& [k, v] : security_properties(opt.security_dir, opt.role, opt.identity))
      qos.properties().properties().emplace_back(k, v);
    identity = security_identity(opt.security_dir, opt.role, opt.identity);
    const bool crl = std::filesystem::exists(std::filesystem::path(opt.security_dir) / "identity_crl.pem");
    spdlog::info("secure mode: identity {}/{}{}", opt.security_dir, identity,
                 crl ? ", revocation list identity_crl.pem" : "");
  }
  participant_ = factory->create_participant(static_cast<fdds::DomainId_t>(opt.domain_id), qos, opt.listener,
                                             fdds::StatusMask::none());
  if (!participant_ && secure)
    // Fast DDS logs at most the failing function here (validate_local_identity), never the reason.
    throw DdsError("cannot create a secure DDS participant on domain " + std::to_string(opt.domain_id) + " as " +
                   identity + " (role " + opt.role + ") from " + opt.security_dir +
                   ": the DDS Security plugins rejected the files (identity not signed by identity_ca.pem or revoked "
                   "in identity_crl.pem, an expired identity_crl.pem, key not "
                   "matching the certificate, an expired certificate or grant, permissions whose subject is not the "
                   "certificate's, a domain outside the governance/permissions range, or a bad signature); rerun "
                   "deploy/security.sh on that directory");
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

const char* idl_source() { return embedded::skyforge_idl; }

std::map<std::string, std::string> describe_writer_qos(Participant& p, const std::string& profile) {
  namespace fdds = eprosima::fastdds::dds;
  fdds::DataWriterQos q;
  if (p.publisher()->get_datawriter_qos_from_profile(profile, q) != eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK)
    return {};
  const auto& h = q.history();
  const auto d = q.durability().kind;
  return {
      {"qos_profile", profile},
      {"reliability", q.reliability().kind == fdds::RELIABLE_RELIABILITY_QOS ? "reliable" : "best_effort"},
      {"durability", d == fdds::TRANSIENT_LOCAL_DURABILITY_QOS ? "transient_local"
                     : d == fdds::VOLATILE_DURABILITY_QOS      ? "volatile"
                     : d == fdds::TRANSIENT_DURABILITY_QOS     ? "transient"
                                                               : "persistent"},
      {"history", h.kind == fdds::KEEP_ALL_HISTORY_QOS ? "keep_all" : "keep_last " + std::to_string(h.depth)},
  };
}

}  // namespace skyforge::dds
