// The monitor's pure core: what it knows about a run (latest stats per process, participants,
// rejected samples), the field list of each message (CSV columns and rows), the warning
// rule for foreign writers, and the terminal view. No DDS, no clock of its own: every call is
// given the time, so tests drive it directly (tests/dds/monitor_state_test.cpp).
#pragma once

#include <chrono>
#include <cstdint>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "skyforge/idl/skyforge.h"
#include "skyforge/idl/skyforge_fields.h"

namespace skyforge::monitor {

using Clock = std::chrono::steady_clock;

// A process whose latest stats are older than this is shown as stale (terminal view, dashboard).
inline constexpr double kStaleAfterS = 3.0;

// ---- message fields: CSV header, CSV rows (f(name, value) per field) ----

// Every field of a message, in the IDL's order with its names: the table generated from
// idl/skyforge.idl (skyforge/idl/skyforge_fields.h), for every type.
template <class T, class F>
void fields(const T& s, F&& f) {
  msg::for_each_field(s, std::forward<F>(f));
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
