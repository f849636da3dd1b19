#include "skyforge/monitor/monitor_history.h"

#include "skyforge/common/json_text.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <string_view>
#include <type_traits>
#include <utility>

namespace skyforge::monitor {
namespace {

// A minimal JSON writer: commas and nesting tracked here, strings escaped, numbers that JSON
// can carry (a non-finite double is null: JSON has neither NaN nor infinities).
class JsonWriter {
 public:
  JsonWriter& begin_object() { return open('{'); }
  JsonWriter& end_object() { return close('}'); }
  JsonWriter& begin_array() { return open('['); }
  JsonWriter& end_array() { return close(']'); }
  JsonWriter& key(std::string_view k) {
    item();
    string(k);
    out_ += ':';
    after_key_ = true;
    return *this;
  }
  template <class T>
  JsonWriter& value(const T& v) {
    item();
    write(v);
    return *this;
  }
  template <class T>
  JsonWriter& field(std::string_view k, const T& v) {
    return key(k).value(v);
  }
  JsonWriter& null() {
    item();
    out_ += "null";
    return *this;
  }
  std::string take() { return std::move(out_); }

 private:
  JsonWriter& open(char c) {
    item();
    out_ += c;
    first_.push_back(true);
    return *this;
  }
  JsonWriter& close(char c) {
    out_ += c;
    first_.pop_back();
    return *this;
  }
  void item() {
    if (after_key_) {
      after_key_ = false;
      return;
    }
    if (first_.empty()) return;
    if (!first_.back()) out_ += ',';
    first_.back() = false;
  }
  void string(std::string_view s) { append_json_string(out_, s); }
  void write(std::string_view s) { string(s); }
  void write(const std::string& s) { string(s); }
  void write(const char* s) { string(s); }
  void write(bool b) { out_ += b ? "true" : "false"; }
  void write(double v) {
    if (!std::isfinite(v)) {
      out_ += "null";
      return;
    }
    char buf[32];
    // Counts (env steps, updates) exactly; anything else to 7 significant digits, which a
    // chart cannot tell from more and which keeps /api/history small.
    const auto r = std::trunc(v) == v && std::fabs(v) < 9.0e15
                       ? std::to_chars(buf, buf + sizeof buf, static_cast<long long>(v))
                       : std::to_chars(buf, buf + sizeof buf, v, std::chars_format::general, 7);
    out_.append(buf, r.ptr);
  }
  template <class T, std::enable_if_t<std::is_integral_v<T> && !std::is_same_v<T, bool>, int> = 0>
  void write(T v) {
    out_ += std::to_string(v);
  }

  std::string out_;
  std::vector<bool> first_;
  bool after_key_ = false;
};

// The fields a time series table keeps of each message: every numeric field but the schema
// version (always TYPES_VERSION here) and, for actors, the id (the table's key) and the random
// instance (a 64-bit tag, not a quantity).
bool charted(std::string_view name) {
  return name != "schema_version" && name != "actor_id" && name != "instance";
}

template <class T>
std::vector<std::string> table_columns() {
  std::vector<std::string> cols;
  for (auto& c : columns_of<T>())
    if (charted(c)) cols.push_back(std::move(c));
  return cols;
}

template <class T>
std::vector<double> table_values(const T& s) {
  std::vector<double> v;
  fields(s, [&](const char* name, const auto& x) {
    if (charted(name)) v.push_back(static_cast<double>(x));
  });
  return v;
}

void write_table(JsonWriter& w, const SeriesTable& t) {
  w.begin_object();
  w.field("stride", t.stride()).field("samples", t.samples()).field("capacity", t.capacity());
  w.key("columns").begin_object();
  auto column = [&](std::string_view name, auto&& get) {
    w.key(name).begin_array();
    for (const auto& r : t.rows()) w.value(get(r));
    if (t.tail()) w.value(get(*t.tail()));
    w.end_array();
  };
  column("t_s", [](const SeriesTable::Row& r) { return r.t_s; });
  column("run_env_steps", [](const SeriesTable::Row& r) { return r.env_steps; });
  for (std::size_t c = 0; c < t.columns().size(); ++c)
    column(t.columns()[c], [c](const SeriesTable::Row& r) { return r.values[c]; });
  w.end_object();
  w.end_object();
}

void write_stage_changes(JsonWriter& w, const std::vector<StageChange>& changes) {
  w.begin_array();
  for (const auto& c : changes) {
    w.begin_object()
        .field("t_s", c.t_s)
        .field("env_steps", c.env_steps)
        .field("updates", c.updates)
        .field("from", c.from)
        .field("to", c.to)
        .end_object();
  }
  w.end_array();
}

template <class T>
void write_fields(JsonWriter& w, const T& s) {
  fields(s, [&](const char* name, const auto& v) { w.field(name, v); });
}

double age_s(Clock::time_point now, Clock::time_point heard) {
  return std::chrono::duration<double>(now - heard).count();
}

std::string format_text(const char* format, double a, double b = 0, double c = 0) {
  char buf[160];
  std::snprintf(buf, sizeof buf, format, a, b, c);
  return buf;
}

}  // namespace

SeriesTable::SeriesTable(std::vector<std::string> columns, std::size_t capacity)
    : columns_(std::move(columns)), capacity_(std::max<std::size_t>(2, capacity + capacity % 2)) {
  rows_.reserve(capacity_);
}

void SeriesTable::add(double t_s, double env_steps, std::vector<double> values) {
  values.resize(columns_.size(), std::nan(""));
  Row row{t_s, env_steps, std::move(values)};
  const std::uint64_t i = samples_++;
  if (i % stride_ == 0 && rows_.size() == capacity_) {
    // Full: keep rows 0, 2, 4, ... (samples 0, 2 * stride, ...) and double the stride.
    std::size_t k = 1;  // row 0 stays (and must not be moved onto itself: that empties it)
    for (std::size_t j = 2; j < rows_.size(); j += 2) rows_[k++] = std::move(rows_[j]);
    rows_.resize(k);
    stride_ *= 2;
  }
  if (i % stride_ == 0) {
    rows_.push_back(std::move(row));
    tail_.reset();
  } else {
    tail_ = std::move(row);
  }
}

MonitorHistory::MonitorHistory(std::size_t capacity, std::size_t max_events)
    : capacity_(capacity),
      max_events_(std::max<std::size_t>(1, max_events)),
      learner_(table_columns<msg::LearnerStats>(), capacity),
      replay_(table_columns<msg::ReplayStats>(), capacity) {}

void MonitorHistory::event(double t_s, std::string kind, std::string text) {
  if (events_.size() == max_events_) {
    events_.pop_front();
    ++events_dropped_;
  }
  events_.push_back({t_s, env_steps_, std::move(kind), std::move(text)});
}

void MonitorHistory::update_env_steps() {
  double steps = 0;
  if (learner_steps_) {
    steps = static_cast<double>(*learner_steps_);
  } else {
    for (const auto& [id, n] : actor_steps_) steps += static_cast<double>(n);
  }
  env_steps_ = std::max(env_steps_, steps);
}

void MonitorHistory::on_actor(const msg::ActorStats& s, double t_s) {
  const auto id = s.actor_id();
  const auto seen = actor_instance_.find(id);
  if (seen == actor_instance_.end()) {
    event(t_s, "actor", "actor " + std::to_string(id) + " heard (" + std::to_string(s.num_envs()) + " envs, stage " +
                            std::to_string(s.stage()) + ")");
  } else if (seen->second != s.instance()) {
    event(t_s, "restart", "actor " + std::to_string(id) + " restarted (a new instance; its env steps count from " +
                              std::to_string(s.env_steps()) + " again)");
  }
  actor_instance_[id] = s.instance();
  actor_steps_[id] = s.env_steps();
  update_env_steps();
  auto it = actors_.try_emplace(id, table_columns<msg::ActorStats>(), capacity_).first;
  it->second.add(t_s, env_steps_, table_values(s));
}

void MonitorHistory::on_replay(const msg::ReplayStats& s, double t_s) {
  if (replay_uptime_ && s.uptime_s() + 0.5 < *replay_uptime_)
    event(t_s, "restart",
          format_text("replay restarted (uptime %.1f s -> %.1f s), size %.0f", *replay_uptime_, s.uptime_s(),
              static_cast<double>(s.size())));
  replay_uptime_ = s.uptime_s();
  replay_.add(t_s, env_steps_, table_values(s));
}

void MonitorHistory::on_learner(const msg::LearnerStats& s, double t_s) {
  if (learner_uptime_ && s.uptime_s() + 0.5 < *learner_uptime_)
    event(t_s, "restart",
          format_text("learner restarted (uptime %.1f s -> %.1f s), at update %.0f", *learner_uptime_, s.uptime_s(),
              static_cast<double>(s.updates())));
  learner_uptime_ = s.uptime_s();
  learner_steps_ = s.env_steps();
  update_env_steps();
  if (!stage_) {
    event(t_s, "stage", "learner heard at stage " + std::to_string(s.stage()));
  } else if (*stage_ != s.stage()) {
    stage_changes_.push_back({t_s, env_steps_, s.updates(), *stage_, s.stage()});
    event(t_s, s.stage() > *stage_ ? "promotion" : "stage",
          "stage " + std::to_string(*stage_) + " -> " + std::to_string(s.stage()) + " at update " +
              std::to_string(s.updates()) + ", " + std::to_string(s.env_steps()) + " env steps");
  }
  stage_ = s.stage();
  learner_.add(t_s, env_steps_, table_values(s));
}

void MonitorHistory::on_participant(const ParticipantEvent& e, double t_s) {
  event(t_s, "participant", (e.name.empty() ? std::string("(unnamed)") : e.name) + " " + e.status);
}

std::string MonitorHistory::json(double now_s) const {
  JsonWriter w;
  w.begin_object();
  w.field("t_s", now_s).field("env_steps", env_steps_);
  w.key("stage");
  stage_ ? w.value(*stage_) : w.null();
  w.key("stage_changes");
  write_stage_changes(w, stage_changes_);
  w.key("events").begin_array();
  for (const auto& e : events_)
    w.begin_object().field("t_s", e.t_s).field("env_steps", e.env_steps).field("kind", e.kind).field("text", e.text).end_object();
  w.end_array();
  w.field("events_dropped", events_dropped_);
  w.key("learner");
  write_table(w, learner_);
  w.key("replay");
  write_table(w, replay_);
  w.key("actors").begin_object();
  for (const auto& [id, t] : actors_) {
    w.key(std::to_string(id));
    write_table(w, t);
  }
  w.end_object();
  w.end_object();
  return w.take();
}

std::string state_json(const MonitorState& state, const MonitorHistory& history, Clock::time_point now,
                       double uptime_s, int domain) {
  JsonWriter w;
  w.begin_object();
  w.field("t_s", uptime_s).field("domain", domain).field("summary", state.summary()).field("rejected", state.rejected());
  w.field("stale_after_s", kStaleAfterS);
  w.field("env_steps", history.env_steps());
  w.key("stage");
  history.stage() ? w.value(*history.stage()) : w.null();
  w.key("stage_changes");
  write_stage_changes(w, history.stage_changes());
  const auto& learner = state.learner();
  w.key("learner");
  if (learner) {
    const double a = age_s(now, learner->heard);
    w.begin_object().field("age_s", a).field("stale", a > kStaleAfterS);
    write_fields(w, learner->sample);
    w.end_object();
  } else {
    w.null();
  }
  w.key("replay");
  if (const auto& replay = state.replay()) {
    const double a = age_s(now, replay->heard);
    w.begin_object().field("age_s", a).field("stale", a > kStaleAfterS);
    write_fields(w, replay->sample);
    w.end_object();
  } else {
    w.null();
  }
  // The learner's policy version now, as well as the monitor can tell: its latest stats, or an
  // actor's if that is newer (the two samples are up to a stats period apart, and no actor can
  // fly a version the learner has not reached), so that no actor shows a negative lag.
  std::uint64_t version = 0;
  if (learner) {
    version = learner->sample.policy_version();
    for (const auto& [id, a] : state.actors()) version = std::max(version, a.sample.policy_version());
  }
  w.key("actors").begin_array();
  for (const auto& [id, a] : state.actors()) {
    const double age = age_s(now, a.heard);
    w.begin_object().field("age_s", age).field("stale", age > kStaleAfterS);
    // That version minus the one this actor last reported flying: up to a stats period stale
    // (ReplayStats.policy_lag_* is exact, over the transitions it ingested).
    w.key("policy_lag");
    if (learner)
      w.value(version - a.sample.policy_version());
    else
      w.null();
    write_fields(w, a.sample);
    w.end_object();
  }
  w.end_array();
  std::size_t alive = 0;
  w.key("participants").begin_array();
  for (const auto& [guid, p] : state.participants()) {
    if (p.status == "discovered") ++alive;
    w.begin_object().field("guid", guid).field("name", p.name).field("status", p.status).end_object();
  }
  w.end_array();
  w.field("participants_alive", alive);
  w.end_object();
  return w.take();
}

}  // namespace skyforge::monitor
