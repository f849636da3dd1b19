// The dashboard's pure core (skyforge_monitor --http, monitor/include/skyforge/monitor/dashboard.h): the time series
// of every stats field over the run, the curriculum's stage changes and the run's events
// (restarts, participants), and the JSON of /api/history and /api/state. Like MonitorState it
// has no threads, no DDS and no clock of its own: every call is given the time (seconds since
// the monitor started), so tests drive it directly (tests/dds/monitor_history_test.cpp).
#pragma once

#include <cstddef>
#include <cstdint>
#include <deque>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "skyforge/monitor/monitor_state.h"

namespace skyforge::monitor {

// Rows (t_s, env_steps, one value per column) in bounded memory that still covers the whole run:
// a plain ring would drop the start of the learning curves, which is what they are read for.
// Sample i (counted from 0) is kept when i is a multiple of the stride; when `capacity` rows are
// kept and another is due, every second row is dropped and the stride doubles, so the rows stay
// evenly spaced in samples (row k is sample k * stride). The newest sample is always reported
// (tail()), kept or not, so a chart reaches "now".
class SeriesTable {
 public:
  struct Row {
    double t_s = 0;
    double env_steps = 0;
    std::vector<double> values;
  };
  // capacity: an even number >= 2 (rounded up).
  SeriesTable(std::vector<std::string> columns, std::size_t capacity);

  // `values` has one entry per column.
  void add(double t_s, double env_steps, std::vector<double> values);

  const std::vector<std::string>& columns() const { return columns_; }
  const std::vector<Row>& rows() const { return rows_; }
  // The newest sample when it is not the last kept row (nullopt otherwise).
  const std::optional<Row>& tail() const { return tail_; }
  std::size_t stride() const { return stride_; }
  std::uint64_t samples() const { return samples_; }
  std::size_t capacity() const { return capacity_; }

 private:
  std::vector<std::string> columns_;
  std::size_t capacity_;
  std::size_t stride_ = 1;
  std::uint64_t samples_ = 0;
  std::vector<Row> rows_;
  std::optional<Row> tail_;
};

// Something that happened in the run, for the page's event list.
struct RunEvent {
  double t_s = 0;
  double env_steps = 0;
  std::string kind;  // stage, promotion, restart, participant
  std::string text;
};

// A curriculum stage change as the learner reported it (LearnerStats.stage).
struct StageChange {
  double t_s = 0;
  double env_steps = 0;
  std::uint64_t updates = 0;
  std::uint32_t from = 0;
  std::uint32_t to = 0;
};

class MonitorHistory {
 public:
  // capacity: rows kept per table (SeriesTable); max_events: the event list's length (older
  // events are dropped and counted).
  explicit MonitorHistory(std::size_t capacity = 1024, std::size_t max_events = 256);

  // Accepted samples only (MonitorState::on_* returned true), at t_s seconds since the monitor
  // started.
  void on_actor(const msg::ActorStats& s, double t_s);
  void on_replay(const msg::ReplayStats& s, double t_s);
  void on_learner(const msg::LearnerStats& s, double t_s);
  void on_participant(const ParticipantEvent& e, double t_s);

  // Environment steps of the run so far: the learner's count (which adds up restarted actors)
  // once it is heard, else the sum over the actors' latest stats. A running maximum, so that a
  // learner resuming from an older checkpoint does not fold the curves back on the env-steps axis.
  double env_steps() const { return env_steps_; }
  // The learner's stage (nullopt before the learner is heard) and its changes.
  std::optional<std::uint32_t> stage() const { return stage_; }
  const std::vector<StageChange>& stage_changes() const { return stage_changes_; }
  const std::deque<RunEvent>& events() const { return events_; }
  std::uint64_t events_dropped() const { return events_dropped_; }

  const SeriesTable& learner() const { return learner_; }
  const SeriesTable& replay() const { return replay_; }
  const std::map<std::uint32_t, SeriesTable>& actors() const { return actors_; }

  // /api/history: {"t_s", "env_steps", "stage", "stage_changes", "events", "events_dropped",
  // "learner", "replay", "actors": {"<id>": table}}; a table is {"stride", "samples",
  // "capacity", "columns": {"t_s": [...], "run_env_steps": [...], "<field>": [...]}}, where
  // run_env_steps is env_steps() when the row was added (the messages' own env_steps, where they
  // have one, is a field column like any other).
  std::string json(double now_s) const;

 private:
  void event(double t_s, std::string kind, std::string text);
  void update_env_steps();

  std::size_t capacity_;
  std::size_t max_events_;
  SeriesTable learner_;
  SeriesTable replay_;
  std::map<std::uint32_t, SeriesTable> actors_;
  std::map<std::uint32_t, std::uint64_t> actor_steps_;      // latest env_steps per actor
  std::map<std::uint32_t, std::uint64_t> actor_instance_;   // to tell a restarted actor
  std::optional<double> learner_uptime_, replay_uptime_;    // to tell a restarted process
  std::optional<std::uint64_t> learner_steps_;
  double env_steps_ = 0;
  std::optional<std::uint32_t> stage_;
  std::vector<StageChange> stage_changes_;
  std::deque<RunEvent> events_;
  std::uint64_t events_dropped_ = 0;
};

// /api/state: what the monitor knows now (MonitorState: the latest sample of every process with
// its age, participants, rejected samples) with the history's run-level figures (env steps,
// stage, stage changes). `now` is MonitorState's clock; uptime_s the monitor's age.
std::string state_json(const MonitorState& state, const MonitorHistory& history, Clock::time_point now,
                       double uptime_s, int domain);

}  // namespace skyforge::monitor
