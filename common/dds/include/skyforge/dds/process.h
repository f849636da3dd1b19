// What every Skyforge DDS process shares: the command-line options that place it in a run
// (config, domain, QoS, secure mode), the exposure check, the learner binding verdicts, and a
// rate-limited counter for rejected messages. Signals and exit codes: common/process.h.
#pragma once

#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include <chrono>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <vector>

#include "skyforge/common/checkpoint.h"
#include "skyforge/common/config.h"
#include "skyforge/common/log.h"
#include "skyforge/common/process.h"
#include "skyforge/dds/dds.h"

namespace skyforge::dds {

// $SKYFORGE_SECURITY_DIR, or "" (no security): the default of --security.
inline std::string security_dir_from_env() {
  const char* env = std::getenv("SKYFORGE_SECURITY_DIR");
  return env && *env ? std::string(env) : std::string();
}

// The security role of a process from its participant name: skyforge_replay -> replay,
// skyforge_learner -> learner, skyforge_actor_<id> -> actor, skyforge_monitor -> monitor. The
// participant name is already each process's fixed identity, so deriving the role from it
// keeps one source of truth (an actor can never be started with the learner's permissions
// by a mistyped flag). Throws DdsError for any other name.
inline std::string role_of_participant(const std::string& name) {
  for (const char* r : kSecurityRoles) {
    const std::string base = std::string("skyforge_") + r;
    if (name == base || (std::string(r) == "actor" && name.rfind(base + "_", 0) == 0)) return r;
  }
  throw DdsError("no security role for participant '" + name + "'");
}

// The process's own identity directory, also from its participant name: skyforge_actor_<id> ->
// actor_<id> (deploy/security.sh --actors N), the role for every other process. A process uses
// it when the security directory has it, else its role's shared identity (security_identity).
inline std::string identity_of_participant(const std::string& name) {
  const std::string role = role_of_participant(name), prefix = "skyforge_actor_";
  if (role == "actor" && name.size() > prefix.size() && name.rfind(prefix, 0) == 0 &&
      name.find_first_not_of("0123456789", prefix.size()) == std::string::npos)
    return "actor_" + name.substr(prefix.size());
  return role;
}

struct ProcessOptions {
  std::string config_path;
  std::vector<std::string> sets;
  int domain = 0;
  std::string qos_file = qos_file_from_env("deploy/qos/skyforge_qos.xml");
  std::string profile = "skyforge_local";
  std::string log_level = "info";
  std::string security_dir = security_dir_from_env();  // empty: no DDS Security
  // Plain mode on a profile that reaches other hosts, on purpose (--insecure; default:
  // $SKYFORGE_INSECURE=1, for service units).
  bool insecure = [] {
    const char* env = std::getenv("SKYFORGE_INSECURE");
    return env && std::string(env) == "1";
  }();

  bool ros2 = false;  // --ros2: also write every topic under ROS 2's names (topics.h)
  DomainOptions domain_options(const std::string& participant_name) const {
    DomainOptions o;
    o.domain_id = domain;
    o.ros2 = ros2;
    o.profiles_file = qos_file;
    o.participant_profile = profile;
    o.name = participant_name;
    if (!security_dir.empty()) {
      o.security_dir = security_dir;
      o.role = role_of_participant(participant_name);
      o.identity = identity_of_participant(participant_name);
    }
    return o;
  }
};

inline void add_process_options(CLI::App& app, ProcessOptions& o) {
  app.add_option("-c,--config", o.config_path, "Experiment config (protobuf text format)");
  app.add_option("--set", o.sets, "Config snippet laid over the file (repeatable)");
  app.add_option("--domain", o.domain, "DDS domain id")->check(CLI::Range(0, 232));
  app.add_option("--qos", o.qos_file, "QoS profile file (default: $SKYFORGE_QOS_FILE or deploy/qos/skyforge_qos.xml)");
  app.add_option("--profile", o.profile, "Participant profile in the QoS file (skyforge_local, skyforge_local_shm, skyforge_lan, ...)");
  app.add_option("--log-level", o.log_level, "trace, debug, info, warn, error, off");
  app.add_option("--security", o.security_dir,
                 "Secure mode: DDS Security files made by deploy/security.sh (default: $SKYFORGE_SECURITY_DIR; "
                 "empty = off)");
  app.add_flag("--ros2", o.ros2,
               "Also publish every topic under ROS 2's names (rt/skyforge/<topic>, type "
               "skyforge_msgs::msg::dds_::<Type>_; the skyforge_msgs package is generated in the build)");
  app.add_flag("--insecure", o.insecure,
               "Allow plain mode (no --security) on a participant profile that reaches other hosts");
}

// The participant profiles of deploy/qos/skyforge_qos.xml whose transports stay on this host
// (shared memory and 127.0.0.1). Any other profile (skyforge_lan, skyforge_ds_client, one of
// the user's) is taken to reach other hosts.
inline bool loopback_profile(const std::string& profile) {
  return profile == "skyforge_local" || profile == "skyforge_local_shm" || profile == "skyforge_udp_only";
}

// Plain mode lets any participant that reaches the domain publish on every topic: feed the
// replay transitions, and be taken for the learner by an actor or the replay that has not bound
// to one yet (or whose learner is restarting). On this host only that is the host's users; on
// a network profile it is anyone on the network, so a process refuses to start there without
// DDS Security unless told --insecure. Throws ConfigError (exit 2) with the reason.
inline void check_exposure(const ProcessOptions& po) {
  if (loopback_profile(po.profile) || !po.security_dir.empty() || po.insecure) return;
  throw ConfigError("participant profile '" + po.profile +
                    "' reaches other hosts, and plain mode lets any participant on the network publish weights, "
                    "stages, transitions and sample requests into this run; start with --security DIR (files from "
                    "deploy/security.sh; deploy/launch.sh --secure DIR), or with --insecure to accept that "
                    "(docs/DEPLOY.md, \"What plain mode allows\")");
}

// The body of a process's main(): sets up logging, loads and validates the experiment config,
// installs the stop signals and runs body(cfg); a config error exits 2 and any other error 1,
// each with one clear line on stderr naming the program.
template <class Body>
int run_process(const char* program, const ProcessOptions& po, Body&& body) {
  return run_main(program, [&] {
    init_logging(po.log_level);
    const config::Experiment cfg = load_experiment(po.config_path, po.sets);
    check_exposure(po);
    install_stop_signals();
    return body(cfg);
  });
}

// Counts rejected messages of one kind and logs at most one warning a second. The clock is a
// parameter (now() by default), so the rate limit is tested on given times (dds_reject_log).
class RejectLog {
 public:
  using Clock = std::chrono::steady_clock;
  explicit RejectLog(std::string what) : what_(std::move(what)) {}
  // Counts one rejection; true if this one was logged.
  bool reject(const std::string& why, Clock::time_point now = Clock::now()) {
    ++total_;
    ++since_;
    if (logged_once_ && now - last_ < std::chrono::seconds(1)) return false;
    spdlog::warn("rejected {}: {} ({} rejected since the last report, {} in all)", what_, why, since_, total_);
    last_ = now;
    logged_once_ = true;
    since_ = 0;
    ++warnings_;
    return true;
  }
  std::uint64_t total() const { return total_; }
  std::uint64_t warnings() const { return warnings_; }
  // Counts what `reader` received but could not decode (Fast DDS drops those samples inside
  // take(), so they never reach validation) as rejected, once each.
  template <class R>
  void count_undecodable(const R& reader) {
    for (const std::uint64_t n = reader.undecodable(); undecodable_seen_ < n; ++undecodable_seen_)
      reject("undecodable payload (not valid CDR for this type)");
  }

 private:
  std::string what_;
  std::uint64_t total_ = 0, since_ = 0, undecodable_seen_ = 0, warnings_ = 0;
  bool logged_once_ = false;
  Clock::time_point last_{};
};

// A valid command-like message (weights, stage, sample request, ...) from participant `from`,
// through `binding` (bound_present: a writer of the bound peer is still matched): true to act on
// it. Binding and rebinding are logged as `who`; a foreign participant's message is counted and
// logged (rate-limited) through `foreign`.
inline bool admit_from_learner(PeerBinding& binding, const PeerId& from, bool bound_present, RejectLog& foreign,
                               const std::string& who, const char* what) {
  const PeerId bound = binding.peer();
  switch (binding.admit(from, bound_present)) {
    case PeerBinding::Verdict::kAccept: return true;
    case PeerBinding::Verdict::kBound:
      spdlog::info("{}: bound to learner participant {}", who, to_string(from));
      return true;
    case PeerBinding::Verdict::kRebound:
      spdlog::warn("{}: the learner it was bound to is gone; bound to participant {}", who, to_string(from));
      return true;
    case PeerBinding::Verdict::kForeign:
      foreign.reject(std::string(what) + " from participant " + to_string(from) + ", not the bound learner " +
                     to_string(bound));
      return false;
  }
  return false;
}

}  // namespace skyforge::dds
