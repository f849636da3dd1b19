// skyforge_monitor as a module: joins a Skyforge domain as participant `skyforge_monitor`,
// subscribes to the stats topics (ActorStats, latest per actor; ReplayStats; LearnerStats),
// rejects and counts samples of another schema version (rate-limited log), and records which
// participants come and go (discovery listener). Shows a terminal view every --refresh seconds
// (unless --quiet) and, with --csv-dir, appends every accepted sample and every discovery event
// to actors.csv, replay.csv, learner.csv and participants.csv (column t_s: seconds since the
// monitor started, then every field). In secure mode (--security DIR, role monitor: it may only
// subscribe to the stats topics) a participant that fails authentication is logged and recorded
// with status "unauthorized". What it knows and shows is the pure MonitorState.
// A run member (actor, replay, learner) discovered --rejoin-after seconds ago whose stats never
// came makes the monitor leave the domain and join it again, at most kMaxRejoins times: Fast DDS
// 2.9 can discover a secure participant and yet never match its writers when several start at
// once (a race in its secure discovery, fixed upstream after 2.9; docs/DDS.md "Known problems").
#pragma once

#include <CLI/CLI.hpp>

#include <cstdio>
#include <filesystem>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <string>
#include <vector>

#include <spdlog/spdlog.h>

#include "skyforge/monitor/monitor_observer.h"
#include "skyforge/monitor/monitor_state.h"
#include "skyforge/common/csv.h"
#include "skyforge/common/peer_binding.h"
#include "skyforge/dds/process.h"
#include "skyforge/dds/topics.h"

namespace skyforge::monitor {

// A bad command-line value found after parsing (exit code 2).
class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct Options {
  std::string qos_file = dds::qos_file_from_env("deploy/qos/skyforge_qos.xml");
  std::string profile = "skyforge_local";
  std::string csv_dir;
  std::string log_level = "info";
  std::string security_dir = dds::security_dir_from_env();
  int domain = 0;
  double refresh_s = 1.0;
  double duration_s = 0.0;  // 0: until SIGINT/SIGTERM
  bool quiet = false;
  std::string http;  // --http [HOST:]PORT: the dashboard (monitor/include/skyforge/monitor/dashboard.h); empty = off
  std::string foxglove;  // --foxglove [HOST:]PORT: Foxglove WebSocket (monitor/include/skyforge/monitor/foxglove_bridge.h); empty = off
  // A run member discovered this long ago whose stats never came: leave and rejoin the domain
  // (at most kMaxRejoins times). 0: never.
  double rejoin_after_s = 20.0;
};
inline constexpr int kMaxRejoins = 3;
void add_options(CLI::App& app, Options& o);

// Participant discovery and authentication events, queued from Fast DDS threads.
class DiscoveryListener : public eprosima::fastdds::dds::DomainParticipantListener {
 public:
  void on_participant_discovery(eprosima::fastdds::dds::DomainParticipant* self, eprosima::fastrtps::rtps::ParticipantDiscoveryInfo&& info) override {
    if (self && info.info.m_guid.guidPrefix == self->guid().guidPrefix) return;  // ourselves
    const char* status = nullptr;
    switch (info.status) {
      case eprosima::fastrtps::rtps::ParticipantDiscoveryInfo::DISCOVERED_PARTICIPANT: status = "discovered"; break;
      case eprosima::fastrtps::rtps::ParticipantDiscoveryInfo::REMOVED_PARTICIPANT: status = "removed"; break;
      case eprosima::fastrtps::rtps::ParticipantDiscoveryInfo::DROPPED_PARTICIPANT: status = "dropped"; break;
      default: return;  // CHANGED_QOS_PARTICIPANT: nothing the monitor shows
    }
    ParticipantEvent e{Clock::now(), guid_text(info.info.m_guid.guidPrefix), info.info.m_participantName.to_string(),
                       status};
    std::lock_guard<std::mutex> lock(mu_);
    pending_.push_back(std::move(e));
  }

#if HAVE_SECURITY
  // Secure mode: a participant that failed authentication (foreign CA, bad or expired
  // certificate) never gets a discovery event; record it here so the monitor shows it. Only
  // the GUID is known. Authorized ones are reported again by on_participant_discovery.
  void onParticipantAuthentication(eprosima::fastdds::dds::DomainParticipant*, eprosima::fastrtps::rtps::ParticipantAuthenticationInfo&& info) override {
    if (info.status != eprosima::fastrtps::rtps::ParticipantAuthenticationInfo::UNAUTHORIZED_PARTICIPANT) return;
    ParticipantEvent e{Clock::now(), guid_text(info.guid.guidPrefix), "", "unauthorized"};
    std::lock_guard<std::mutex> lock(mu_);
    pending_.push_back(std::move(e));
  }
#endif

  // Events since the last call, oldest first.
  std::vector<ParticipantEvent> drain() {
    std::lock_guard<std::mutex> lock(mu_);
    std::vector<ParticipantEvent> out;
    out.swap(pending_);
    return out;
  }

 private:
  // The same text as a sample writer's participant (skyforge::to_string of its PeerId).
  static std::string guid_text(const eprosima::fastrtps::rtps::GuidPrefix_t& g) {
    PeerId id{};
    for (std::size_t i = 0; i < id.size(); ++i) id[i] = g.value[i];
    return to_string(id);
  }
  std::mutex mu_;
  std::vector<ParticipantEvent> pending_;
};


// One CSV file of the monitor: a row flushed per sample (a tail -f shows it live); a failed
// write is logged once and the file's later rows are dropped, the monitor carries on. A
// restarted monitor appends to its predecessor's file (mode_for).
class MonitorCsv {
 public:
  MonitorCsv(const std::filesystem::path& path, std::vector<std::string> columns);
  // Whether the file already held rows of an earlier monitor (this one appends to them).
  bool appended() const { return mode_ == CsvWriter::Mode::kAppend; }
  template <class Fill>
  void write(Fill&& fill) {
    if (failed_) return;
    try {
      fill(csv_);
      csv_.end_row();
      csv_.flush();
    } catch (const CsvError& e) {
      failed_ = true;
      spdlog::error("{}; its later rows are lost", e.what());
    }
  }

 private:
  static CsvWriter::Mode mode_for(const std::filesystem::path& path, const std::vector<std::string>& columns);
  CsvWriter::Mode mode_;
  CsvWriter csv_;
  bool failed_ = false;
};

class MonitorNode {
 public:
  explicit MonitorNode(const Options& o);
  // Until a stop signal or the duration; returns the exit code.
  int run();
  const MonitorState& state() const { return state_; }
  // Also hand every sample and participant event to `o` (the dashboard); it must outlive the node.
  void set_observer(StatsObserver* o) { observer_ = o; }

 private:
  void take_discovery();
  void take_stats();
  void take_evaluations();
  void reject_logged(const char* what, std::uint32_t version);
  void show_view(Clock::time_point now);
  double since_start(Clock::time_point t) const { return std::chrono::duration<double>(t - t0_).count(); }

  // The monitor's membership of the domain: its participant and readers, made again on a rejoin.
  struct Domain {
    Domain(const Options& o, DiscoveryListener& listener);
    dds::Participant participant;
    dds::TopicReader<msg::ActorStats> actor_reader;
    dds::TopicReader<msg::ReplayStats> replay_reader;
    dds::TopicReader<msg::LearnerStats> learner_reader;
    // Null when it cannot be created (secure mode with permissions from before the topic).
    std::unique_ptr<dds::TopicReader<msg::Evaluation>> eval_reader;
  };
  void maybe_rejoin(Clock::time_point now);

  Options opt_;
  Clock::time_point t0_ = Clock::now();
  MonitorState state_;
  dds::RejectLog rejects_{"stats samples"};
  std::unique_ptr<MonitorCsv> actors_csv_, replay_csv_, learner_csv_, participants_csv_;
  // Declared before the domain, so it outlives the participant (callbacks until deletion).
  DiscoveryListener listener_;
  std::unique_ptr<Domain> dds_;
  int rejoins_ = 0;
  Clock::time_point next_rejoin_check_;
  msg::Evaluation eval_sample_;
  std::unique_ptr<MonitorCsv> evaluations_csv_;
  msg::ActorStats actor_sample_;
  msg::ReplayStats replay_sample_;
  msg::LearnerStats learner_sample_;
  Clock::time_point next_view_;
  StatsObserver* observer_ = nullptr;
};

}  // namespace skyforge::monitor
