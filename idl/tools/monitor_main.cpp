// skyforge_monitor: the live monitor. Joins a Skyforge domain as participant `skyforge_monitor`,
// subscribes to the stats topics (ActorStats, keyed by actor: the latest per actor is kept;
// ReplayStats; LearnerStats), rejects and counts samples of another schema version
// (rate-limited log), and records which participants come and go (discovery listener). Shows a
// terminal view every --refresh seconds (unless --quiet) and, with --csv-dir, appends every
// accepted sample and every discovery event to actors.csv, replay.csv, learner.csv and
// participants.csv (column t_s: seconds since the monitor started, then every field). In secure
// mode (--security DIR, role monitor: it may only subscribe to the stats topics) a participant
// that fails authentication is logged and recorded with status "unauthorized". Prints a
// one-line summary on exit, which scripts grep:
//   monitor: participants=<distinct names> actors=<n> replay=<yes|no> learner=<yes|no> rejected=<n>
#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <type_traits>
#include <vector>

#include "skyforge/common/log.h"
#include "skyforge/dds/dds.h"
#include "skyforge/dds/process.h"
#include "skyforge/dds/topics.h"
#include "skyforge/idl/skyforgePubSubTypes.h"

namespace {

namespace sd = skyforge::dds;
namespace msg = skyforge::msg;
namespace fdds = eprosima::fastdds::dds;
namespace rtps = eprosima::fastrtps::rtps;
using clock_type = std::chrono::steady_clock;
using namespace std::chrono_literals;

std::atomic<bool> g_stop{false};
void on_signal(int) { g_stop = true; }

// A bad command-line value found after parsing (exit code 2).
class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

double seconds(clock_type::duration d) { return std::chrono::duration<double>(d).count(); }

// ---- message fields, one list per type: CSV header, CSV rows (f(name, value) per field) ----

template <class F>
void fields(const msg::ActorStats& s, F&& f) {
  f("schema_version", s.schema_version());
  f("actor_id", s.actor_id());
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
  f("samples_per_second", s.samples_per_second());
  f("wait_fraction", s.wait_fraction());
  f("uptime_s", s.uptime_s());
  f("actors_alive", s.actors_alive());
  f("actors_silent", s.actors_silent());
}

std::string csv_value(bool v) { return v ? "1" : "0"; }
std::string csv_value(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.10g", v);
  return buf;
}
template <class T>
std::string csv_value(T v) requires std::is_integral_v<T> { return std::to_string(v); }
std::string csv_value(const std::string& v) {
  if (v.find_first_of(",\"\n") == std::string::npos) return v;
  std::string out = "\"";
  for (char c : v) out += c == '"' ? std::string("\"\"") : std::string(1, c);
  return out + "\"";
}

// One CSV file: header at open, one flushed row per call.
class CsvFile {
 public:
  CsvFile(const std::filesystem::path& path, const std::vector<std::string>& columns) : path_(path.string()) {
    f_ = std::fopen(path_.c_str(), "w");
    if (!f_) throw UsageError("cannot write " + path_);
    std::string line = "t_s";
    for (const auto& c : columns) line += "," + c;
    write_line(line);
  }
  ~CsvFile() {
    if (f_) std::fclose(f_);
  }
  CsvFile(const CsvFile&) = delete;
  CsvFile& operator=(const CsvFile&) = delete;

  void write_line(const std::string& line) {
    if (std::fputs(line.c_str(), f_) < 0 || std::fputc('\n', f_) == EOF || std::fflush(f_) != 0) {
      if (!write_failed_) spdlog::error("writing {} failed; its later rows are lost", path_);
      write_failed_ = true;
    }
  }

 private:
  std::string path_;
  std::FILE* f_ = nullptr;
  bool write_failed_ = false;
};

template <class T>
std::vector<std::string> columns_of() {
  std::vector<std::string> cols;
  fields(T{}, [&](const char* name, const auto&) { cols.emplace_back(name); });
  return cols;
}

template <class T>
void write_row(CsvFile* csv, double t_s, const T& s) {
  if (!csv) return;
  std::string line = csv_value(t_s);
  fields(s, [&](const char*, const auto& v) { line += "," + csv_value(v); });
  csv->write_line(line);
}

// ---- participant discovery (called on Fast DDS threads) ----

struct DiscoveryEvent {
  clock_type::time_point when;
  std::string guid;
  std::string name;
  std::string status;  // discovered, removed, dropped
};

class DiscoveryListener : public fdds::DomainParticipantListener {
 public:
  void on_participant_discovery(fdds::DomainParticipant* self, rtps::ParticipantDiscoveryInfo&& info) override {
    if (self && info.info.m_guid.guidPrefix == self->guid().guidPrefix) return;  // ourselves
    const char* status = nullptr;
    switch (info.status) {
      case rtps::ParticipantDiscoveryInfo::DISCOVERED_PARTICIPANT: status = "discovered"; break;
      case rtps::ParticipantDiscoveryInfo::REMOVED_PARTICIPANT: status = "removed"; break;
      case rtps::ParticipantDiscoveryInfo::DROPPED_PARTICIPANT: status = "dropped"; break;
      default: return;  // CHANGED_QOS_PARTICIPANT: nothing the monitor shows
    }
    std::ostringstream guid;
    guid << info.info.m_guid.guidPrefix;
    DiscoveryEvent e{clock_type::now(), guid.str(), info.info.m_participantName.to_string(), status};
    std::lock_guard<std::mutex> lock(mu_);
    pending_.push_back(std::move(e));
  }

#if HAVE_SECURITY
  // Secure mode: a participant that failed authentication (foreign CA, bad or expired
  // certificate) never gets a discovery event; record it here so the monitor shows it. Only
  // the GUID is known. Authorized ones are reported again by on_participant_discovery.
  void onParticipantAuthentication(fdds::DomainParticipant*, rtps::ParticipantAuthenticationInfo&& info) override {
    if (info.status != rtps::ParticipantAuthenticationInfo::UNAUTHORIZED_PARTICIPANT) return;
    std::ostringstream guid;
    guid << info.guid.guidPrefix;
    DiscoveryEvent e{clock_type::now(), guid.str(), "", "unauthorized"};
    std::lock_guard<std::mutex> lock(mu_);
    pending_.push_back(std::move(e));
  }
#endif

  // Events since the last call, oldest first.
  std::vector<DiscoveryEvent> drain() {
    std::lock_guard<std::mutex> lock(mu_);
    std::vector<DiscoveryEvent> out;
    out.swap(pending_);
    return out;
  }

 private:
  std::mutex mu_;
  std::vector<DiscoveryEvent> pending_;
};

// ---- what the monitor knows ----

template <class T>
struct Latest {
  T sample;
  clock_type::time_point heard;
};

struct ParticipantState {
  std::string name;
  std::string status;
};

struct State {
  std::map<std::uint32_t, Latest<msg::ActorStats>> actors;
  std::optional<Latest<msg::ReplayStats>> replay;
  std::optional<Latest<msg::LearnerStats>> learner;
  std::map<std::string, ParticipantState> participants;  // by GUID prefix
  std::set<std::string> names;                            // every participant name ever seen
  std::uint64_t rejected = 0;
};

std::string age(clock_type::time_point now, clock_type::time_point heard) {
  const double a = seconds(now - heard);
  char buf[48];
  std::snprintf(buf, sizeof buf, "[%.1f s ago%s]", a, a > 3.0 ? " STALE" : "");
  return buf;
}

std::string render(const State& st, clock_type::time_point now, double uptime, int domain) {
  std::string out;
  char line[512];
  std::snprintf(line, sizeof line, "skyforge_monitor  domain %d  up %.1f s  rejected samples %llu\n", domain, uptime,
                static_cast<unsigned long long>(st.rejected));
  out += line;
  std::string parts;
  std::size_t alive = 0;
  for (const auto& [guid, p] : st.participants) {
    if (!parts.empty()) parts += ", ";
    parts += p.name.empty() ? "(unnamed)" : p.name;
    if (p.status == "discovered")
      ++alive;
    else
      parts += " (" + p.status + ")";
  }
  out += "participants (" + std::to_string(alive) + " alive): " + (parts.empty() ? "none" : parts) + "\n";
  if (st.learner) {
    const auto& s = st.learner->sample;
    std::snprintf(line, sizeof line,
                  "learner  updates %llu (%.1f/s)  critic %.4g  actor %.4g  Q %.4g  policy v%llu  lag %.1f (max %.0f)"
                  "  stage %u  env steps %llu  success %.2f  ",
                  static_cast<unsigned long long>(s.updates()), s.updates_per_second(), s.critic_loss(),
                  s.actor_loss(), s.mean_q(), static_cast<unsigned long long>(s.policy_version()),
                  s.mean_policy_lag(), s.max_policy_lag(), s.stage(), static_cast<unsigned long long>(s.env_steps()),
                  s.recent_success());
    out += line + age(now, st.learner->heard) + "\n";
  } else {
    out += "learner  not heard\n";
  }
  if (st.replay) {
    const auto& s = st.replay->sample;
    const long long backlog =
        static_cast<long long>(s.updates_scheduled()) - static_cast<long long>(s.updates_served());
    std::snprintf(line, sizeof line,
                  "replay   size %llu  inserted %llu  insert %.1f/s  sample %.1f/s  rejected %llu  accepting %s"
                  "  backlog %lld  ",
                  static_cast<unsigned long long>(s.size()), static_cast<unsigned long long>(s.inserted()),
                  s.insert_rate(), s.sample_rate(), static_cast<unsigned long long>(s.rejected()),
                  s.accepting() ? "yes" : "no", backlog);
    out += line + age(now, st.replay->heard) + "\n";
  } else {
    out += "replay   not heard\n";
  }
  if (st.actors.empty()) out += "actors   none heard\n";
  for (const auto& [id, a] : st.actors) {
    const auto& s = a.sample;
    std::snprintf(line, sizeof line,
                  "actor %-3u %.1f steps/s  env steps %llu  episodes %llu  return %.3g  success %.2f  policy v%llu"
                  "  stage %u  weights p99 %.1f ms  flow wait %.2f  ",
                  id, s.steps_per_second(), static_cast<unsigned long long>(s.env_steps()),
                  static_cast<unsigned long long>(s.episodes()), s.mean_return(), s.success_rate(),
                  static_cast<unsigned long long>(s.policy_version()), s.stage(), s.weights_latency_p99_ms(),
                  s.flow_wait_fraction());
    out += line + age(now, a.heard) + "\n";
  }
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"skyforge_monitor: live view of a Skyforge training run (DDS stats topics and participants)"};
  std::string qos_file = sd::qos_file_from_env("deploy/qos/skyforge_qos.xml"), profile = "skyforge_local",
              csv_dir, log_level = "info", security_dir = sd::security_dir_from_env();
  int domain = 0;
  double refresh = 1.0, duration = 0.0;
  bool quiet = false;
  app.add_option("--domain", domain, "DDS domain id")->check(CLI::Range(0, 232));
  app.add_option("--qos", qos_file, "QoS profile file (default: $SKYFORGE_QOS_FILE or deploy/qos/skyforge_qos.xml)");
  app.add_option("--profile", profile, "Participant QoS profile (skyforge_local, skyforge_udp_only)");
  app.add_option("--csv-dir", csv_dir, "Write actors.csv, replay.csv, learner.csv, participants.csv here");
  app.add_option("--refresh", refresh, "Seconds between terminal refreshes")->check(CLI::Range(0.05, 3600.0));
  app.add_option("--duration", duration, "Stop after this many seconds (0 = until SIGINT/SIGTERM)")->check(CLI::Range(0.0, 1e9));
  app.add_flag("--quiet", quiet, "No terminal view (CSV and the exit summary only)");
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error, off");
  app.add_option("--security", security_dir,
                 "Secure mode: DDS Security files made by deploy/security.sh, used with the monitor role "
                 "(default: $SKYFORGE_SECURITY_DIR; empty = off)");
  CLI11_PARSE(app, argc, argv);

  try {
    try {
      skyforge::init_logging(log_level);
    } catch (const std::invalid_argument& e) {
      throw UsageError(e.what());
    }
    std::signal(SIGINT, on_signal);
    std::signal(SIGTERM, on_signal);

    std::unique_ptr<CsvFile> actors_csv, replay_csv, learner_csv, participants_csv;
    if (!csv_dir.empty()) {
      std::error_code ec;
      std::filesystem::create_directories(csv_dir, ec);
      if (ec) throw UsageError("cannot create --csv-dir " + csv_dir + ": " + ec.message());
      const std::filesystem::path dir(csv_dir);
      actors_csv = std::make_unique<CsvFile>(dir / "actors.csv", columns_of<msg::ActorStats>());
      replay_csv = std::make_unique<CsvFile>(dir / "replay.csv", columns_of<msg::ReplayStats>());
      learner_csv = std::make_unique<CsvFile>(dir / "learner.csv", columns_of<msg::LearnerStats>());
      participants_csv =
          std::make_unique<CsvFile>(dir / "participants.csv", std::vector<std::string>{"guid", "name", "status"});
    }

    const auto t0 = clock_type::now();
    State st;
    {
      // Declared before the participant, so it outlives it (callbacks until deletion).
      DiscoveryListener listener;
      sd::DomainOptions opt;
      opt.domain_id = domain;
      opt.profiles_file = qos_file;
      opt.participant_profile = profile;
      opt.name = "skyforge_monitor";
      opt.listener = &listener;
      if (!security_dir.empty()) {
        opt.security_dir = security_dir;
        opt.role = "monitor";
      }
      sd::Participant participant(opt);
      sd::TopicReader<msg::ActorStats> actor_reader(participant);
      sd::TopicReader<msg::ReplayStats> replay_reader(participant);
      sd::TopicReader<msg::LearnerStats> learner_reader(participant);
      spdlog::info("monitor on domain {} (participant profile {}, QoS {}){}", domain, profile, qos_file,
                   csv_dir.empty() ? std::string() : ", CSV in " + csv_dir);

      const bool tty = ::isatty(STDOUT_FILENO) == 1;
      const auto refresh_period =
          std::chrono::duration_cast<clock_type::duration>(std::chrono::duration<double>(refresh));
      auto next_refresh = t0 + refresh_period;
      auto last_reject_log = t0 - std::chrono::hours(1);
      std::uint64_t rejected_since_log = 0;
      auto reject = [&](const char* what, std::uint32_t version, clock_type::time_point now) {
        ++st.rejected;
        ++rejected_since_log;
        if (now - last_reject_log >= 1s) {
          spdlog::warn("rejected {} with schema_version {} (expected {}); {} rejected since the last report", what,
                       version, msg::TYPES_VERSION, rejected_since_log);
          last_reject_log = now;
          rejected_since_log = 0;
        }
      };
      // Takes every waiting sample of one reader (the first wait up to `timeout`).
      auto drain = [](auto& reader, auto& sample, std::chrono::milliseconds timeout, auto&& handle) {
        for (int n = 0; n < 1024 && reader.take(sample, n == 0 ? timeout : 0ms); ++n) handle(clock_type::now());
      };

      auto take_discovery = [&] {
        for (auto& e : listener.drain()) {
          st.participants[e.guid] = {e.name, e.status};
          if (!e.name.empty()) st.names.insert(e.name);
          spdlog::info("participant {} ({}) {}", e.name, e.guid, e.status);
          if (participants_csv)
            participants_csv->write_line(csv_value(seconds(e.when - t0)) + "," + csv_value(e.guid) + "," +
                                         csv_value(e.name) + "," + e.status);
        }
      };

      // A process that reports messages from a participant other than the learner it bound to:
      // warned about once per rise of its count (plain mode lets anyone on the domain write).
      std::map<std::string, std::uint64_t> foreign_seen;
      auto warn_foreign = [&](const std::string& who, std::uint32_t writers, std::uint64_t messages) {
        auto& seen = foreign_seen[who];
        if (messages <= seen) return;
        spdlog::warn("{} ignored {} messages from {} participant(s) other than the learner it is bound to "
                     "({} since the last warning): someone else is writing on the run's control topics",
                     who, messages, writers, messages - seen);
        seen = messages;
      };
      msg::ActorStats a;
      msg::ReplayStats r;
      msg::LearnerStats l;
      while (!g_stop) {
        const auto now = clock_type::now();
        if (duration > 0 && seconds(now - t0) >= duration) break;

        take_discovery();
        drain(actor_reader, a, 20ms, [&](clock_type::time_point t) {
          if (a.schema_version() != msg::TYPES_VERSION) return reject("ActorStats", a.schema_version(), t);
          auto& entry = st.actors[a.actor_id()];
          entry.sample = a;
          entry.heard = t;
          write_row(actors_csv.get(), seconds(t - t0), a);
          warn_foreign("actor " + std::to_string(a.actor_id()), a.foreign_writers(), a.foreign_messages());
        });
        drain(replay_reader, r, 20ms, [&](clock_type::time_point t) {
          if (r.schema_version() != msg::TYPES_VERSION) return reject("ReplayStats", r.schema_version(), t);
          if (!st.replay) st.replay.emplace();
          st.replay->sample = r;
          st.replay->heard = t;
          write_row(replay_csv.get(), seconds(t - t0), r);
          warn_foreign("replay", r.foreign_writers(), r.foreign_messages());
        });
        drain(learner_reader, l, 20ms, [&](clock_type::time_point t) {
          if (l.schema_version() != msg::TYPES_VERSION) return reject("LearnerStats", l.schema_version(), t);
          if (!st.learner) st.learner.emplace();
          st.learner->sample = l;
          st.learner->heard = t;
          write_row(learner_csv.get(), seconds(t - t0), l);
        });

        const auto after = clock_type::now();
        if (!quiet && after >= next_refresh) {
          const std::string view = render(st, after, seconds(after - t0), domain);
          std::fputs(tty ? "\033[H\033[2J" : "----\n", stdout);
          std::fputs(view.c_str(), stdout);
          std::fflush(stdout);
          next_refresh = after + refresh_period;
        }
      }
      take_discovery();
      spdlog::info("monitor stopping after {:.1f} s", seconds(clock_type::now() - t0));
    }  // readers, then the participant, then the listener are deleted here

    std::printf("monitor: participants=%zu actors=%zu replay=%s learner=%s rejected=%llu\n", st.names.size(),
                st.actors.size(), st.replay ? "yes" : "no", st.learner ? "yes" : "no",
                static_cast<unsigned long long>(st.rejected));
    std::fflush(stdout);
    return 0;
  } catch (const UsageError& e) {
    std::fprintf(stderr, "skyforge_monitor: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "skyforge_monitor: error: %s\n", e.what());
    return 1;
  }
}
