// The monitor's pure core: what it knows about a run (latest stats per process, participants,
// rejected samples), the field list of each stats message (CSV columns and rows), the warning
// rule for foreign writers, and the terminal view. No DDS, no clock of its own: every call is
// given the time, so tests drive it directly (tests/dds/monitor_state_test.cpp).
#pragma once

#include <chrono>
#include <cstdint>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "skyforge/idl/skyforge.h"

namespace skyforge::monitor {

using Clock = std::chrono::steady_clock;

// A process whose latest stats are older than this is shown as stale (terminal view, dashboard).
inline constexpr double kStaleAfterS = 3.0;

// ---- message fields, one list per type: CSV header, CSV rows (f(name, value) per field) ----

template <class F>
void fields(const msg::ActorStats& s, F&& f) {
  f("schema_version", s.schema_version());
  f("actor_id", s.actor_id());
  f("instance", s.instance());  // random per actor process start
  f("steps_per_second", s.steps_per_second());
  f("env_steps", s.env_steps());
  f("episodes", s.episodes());
  f("mean_return", s.mean_return());
  f("success_rate", s.success_rate());
  f("policy_version", s.policy_version());
  f("stage", s.stage());
  f("num_envs", s.num_envs());
  f("weights_received", s.weights_received());
  f("weights_rejected", s.weights_rejected());
  f("weights_latency_p50_ms", s.weights_latency_p50_ms());
  f("weights_latency_p99_ms", s.weights_latency_p99_ms());
  f("weights_latency_max_ms", s.weights_latency_max_ms());
  f("flow_wait_fraction", s.flow_wait_fraction());
  f("uptime_s", s.uptime_s());
  f("foreign_writers", s.foreign_writers());
  f("foreign_messages", s.foreign_messages());
  f("resent_batches", s.resent_batches());
  f("retained_batches", s.retained_batches());
  f("unprotected_batches", s.unprotected_batches());
}

template <class F>
void fields(const msg::ReplayStats& s, F&& f) {
  f("schema_version", s.schema_version());
  f("size", s.size());
  f("inserted", s.inserted());
  f("sampled", s.sampled());
  f("insert_rate", s.insert_rate());
  f("sample_rate", s.sample_rate());
  f("rejected", s.rejected());
  f("insert_waits", s.insert_waits());
  f("sample_waits", s.sample_waits());
  f("episodes", s.episodes());
  f("updates_scheduled", s.updates_scheduled());
  f("updates_served", s.updates_served());
  f("accepting", s.accepting());
  f("actors", s.actors());
  f("policy_lag_mean", s.policy_lag_mean());
  f("policy_lag_p50", s.policy_lag_p50());
  f("policy_lag_p99", s.policy_lag_p99());
  f("policy_lag_max", s.policy_lag_max());
  f("uptime_s", s.uptime_s());
  f("foreign_writers", s.foreign_writers());
  f("foreign_messages", s.foreign_messages());
  f("refused", s.refused());
  f("stale_priorities", s.stale_priorities());
  f("capped_batches", s.capped_batches());
  f("duplicate_batches", s.duplicate_batches());
  f("lost_batches", s.lost_batches());
}

template <class F>
void fields(const msg::LearnerStats& s, F&& f) {
  f("schema_version", s.schema_version());
  f("updates", s.updates());
  f("updates_per_second", s.updates_per_second());
  f("critic_loss", s.critic_loss());
  f("actor_loss", s.actor_loss());
  f("mean_q", s.mean_q());
  f("policy_version", s.policy_version());
  f("mean_policy_lag", s.mean_policy_lag());
  f("max_policy_lag", s.max_policy_lag());
  f("stage", s.stage());
  f("env_steps", s.env_steps());
  f("episodes", s.episodes());
  f("recent_return", s.recent_return());
  f("recent_success", s.recent_success());
  f("recent_error", s.recent_error());
  f("samples_per_second", s.samples_per_second());
  f("wait_fraction", s.wait_fraction());
  f("uptime_s", s.uptime_s());
  f("actors_alive", s.actors_alive());
  f("actors_silent", s.actors_silent());
}

template <class T>
std::vector<std::string> columns_of() {
  std::vector<std::string> cols;
  fields(T{}, [&](const char* name, const auto&) { cols.emplace_back(name); });
  return cols;
}

// ---- what the monitor knows ----

template <class T>
struct Latest {
  T sample;
  Clock::time_point heard;
};

struct ParticipantEvent {
  Clock::time_point when;
  std::string guid;
  std::string name;
  std::string status;  // discovered, removed, dropped, unauthorized
};

class MonitorState {
 public:
  // Each returns false (and counts a rejection) for a sample of another schema version.
  bool on_actor(const msg::ActorStats& s, Clock::time_point t);
  bool on_replay(const msg::ReplayStats& s, Clock::time_point t);
  bool on_learner(const msg::LearnerStats& s, Clock::time_point t);
  void on_participant(const ParticipantEvent& e);
  // A stats sample written by participant `guid` (its GUID prefix, as in ParticipantEvent) arrived.
  void heard_from(const std::string& guid) { heard_.insert(guid); }
  // The run's members that publish stats (skyforge_actor_N, skyforge_replay, skyforge_learner),
  // discovered at least `after_s` before `now`, from which no stats sample has ever come: what a
  // participant looks like whose writers this one failed to match (the monitor rejoins then,
  // monitor/include/skyforge/monitor/monitor_node.h). Names, sorted.
  std::vector<std::string> unheard_members(Clock::time_point now, double after_s) const;

  // A warning when a process's count of messages from participants other than its bound learner
  // has risen since the last warning about it; nullopt otherwise.
  std::optional<std::string> foreign_warning(const std::string& who, std::uint32_t writers, std::uint64_t messages);

  // The terminal view at `now`.
  std::string render(Clock::time_point now, double uptime_s, int domain) const;
  // The one-line summary scripts grep:
  //   monitor: participants=<distinct names> actors=<n> replay=<yes|no> learner=<yes|no> rejected=<n>
  std::string summary() const;

  std::uint64_t rejected() const { return rejected_; }
  std::size_t actors_heard() const { return actors_.size(); }

  struct Participant {
    std::string name;
    std::string status;
    Clock::time_point since{};  // of the latest event
  };
  // What the views are made of (the dashboard's JSON, monitor/include/skyforge/monitor/monitor_history.h).
  const std::map<std::uint32_t, Latest<msg::ActorStats>>& actors() const { return actors_; }
  const std::optional<Latest<msg::ReplayStats>>& replay() const { return replay_; }
  const std::optional<Latest<msg::LearnerStats>>& learner() const { return learner_; }
  const std::map<std::string, Participant>& participants() const { return participants_; }

 private:
  std::map<std::uint32_t, Latest<msg::ActorStats>> actors_;
  std::optional<Latest<msg::ReplayStats>> replay_;
  std::optional<Latest<msg::LearnerStats>> learner_;
  std::map<std::string, Participant> participants_;  // by GUID prefix
  std::set<std::string> names_;                      // every participant name ever seen
  std::set<std::string> heard_;                      // GUID prefixes stats samples came from
  std::map<std::string, std::uint64_t> foreign_seen_;
  std::uint64_t rejected_ = 0;
};

}  // namespace skyforge::monitor
