#include "skyforge/monitor/monitor_node.h"

#include <spdlog/spdlog.h>
#include <unistd.h>

#include <fstream>

#include "skyforge/common/process.h"
#include "skyforge/dds/validate.h"
#include "skyforge/monitor/topic_fields.h"

namespace skyforge::monitor {
namespace {

using namespace std::chrono_literals;

template <class T>
struct is_vector : std::false_type {};
template <class T, class A>
struct is_vector<std::vector<T, A>> : std::true_type {};

dds::DomainOptions domain_options(const Options& o, DiscoveryListener& listener) {
  dds::DomainOptions opt;
  opt.domain_id = o.domain;
  opt.profiles_file = o.qos_file;
  opt.participant_profile = o.profile;
  opt.name = "skyforge_monitor";
  opt.listener = &listener;
  if (!o.security_dir.empty()) {
    opt.security_dir = o.security_dir;
    opt.role = "monitor";
  }
  return opt;
}

// Columns t_s (seconds since the monitor started), then every field of the message type.
template <class T>
std::vector<std::string> csv_columns() {
  std::vector<std::string> cols{"t_s"};
  for (auto& c : columns_of<T>()) cols.push_back(std::move(c));
  return cols;
}

template <class T>
void write_sample(MonitorCsv* csv, double t_s, const T& s) {
  if (!csv) return;
  csv->write([&](CsvWriter& w) {
    w.field(t_s);
    fields(s, [&](const char*, const auto& v) { w.field(v); });
  });
}

// evaluations.csv: t_s and the scalar fields of Evaluation (the trajectory is on the topic only).
std::vector<std::string> evaluation_columns() {
  std::vector<std::string> cols{"t_s"};
  fields(msg::Evaluation{}, [&](const char* name, const auto& v) {
    if constexpr (!is_vector<std::decay_t<decltype(v)>>::value) cols.emplace_back(name);
  });
  return cols;
}

// Takes every waiting sample of one reader (the first wait up to `timeout`, at most 1024); each
// sample's writer participant is heard.
template <class Reader, class Sample, class Handle>
void drain(Reader& reader, Sample& sample, std::chrono::milliseconds timeout, MonitorState& state, Handle&& handle) {
  PeerId from{};
  for (int n = 0; n < 1024 && reader.take(sample, n == 0 ? timeout : 0ms, &from); ++n) {
    state.heard_from(to_string(from));
    handle(Clock::now());
  }
}

}  // namespace

void add_options(CLI::App& app, Options& o) {
  app.add_option("--domain", o.domain, "DDS domain id")->check(CLI::Range(0, 232));
  app.add_option("--qos", o.qos_file, "QoS profile file (default: $SKYFORGE_QOS_FILE or deploy/qos/skyforge_qos.xml)");
  app.add_option("--profile", o.profile, "Participant QoS profile (skyforge_local, skyforge_local_shm, skyforge_lan, ...)");
  app.add_option("--csv-dir", o.csv_dir, "Write actors.csv, replay.csv, learner.csv, evaluations.csv, participants.csv here");
  app.add_option("--refresh", o.refresh_s, "Seconds between terminal refreshes")->check(CLI::Range(0.05, 3600.0));
  app.add_option("--duration", o.duration_s, "Stop after this many seconds (0 = until SIGINT/SIGTERM)")
      ->check(CLI::Range(0.0, 1e9));
  app.add_flag("--quiet", o.quiet, "No terminal view (CSV and the exit summary only)");
  app.add_option("--log-level", o.log_level, "trace, debug, info, warn, error, off");
  app.add_option("--http", o.http,
                 "Serve the live dashboard (a web page, /api/state, /api/history) at [HOST:]PORT; "
                 "HOST defaults to 127.0.0.1, PORT 0 takes a free one (default: off)");
  app.add_option("--foxglove", o.foxglove,
                 "Serve the run to Foxglove (Foxglove WebSocket protocol: every topic, plus 3-D and plot channels) at "
                 "[HOST:]PORT; HOST defaults to 127.0.0.1, PORT 0 takes a free one (default: off)");
  app.add_option("--rejoin-after", o.rejoin_after_s,
                 "Leave and rejoin the domain when a run member discovered this many seconds ago has sent no "
                 "stats (a Fast DDS 2.9 secure-discovery race; at most " + std::to_string(kMaxRejoins) +
                     " times; 0 = never)")
      ->check(CLI::Range(0.0, 1e6));
  app.add_option("--security", o.security_dir,
                 "Secure mode: DDS Security files made by deploy/security.sh, used with the monitor role "
                 "(default: $SKYFORGE_SECURITY_DIR; empty = off)");
}

// A restarted monitor appends to the file of the one before it when the header is the same, so
// a run's history survives monitor restarts (t_s then starts again at 0 in the new rows). A
// last line cut short by a kill is dropped first; a file with another header is kept as
// <name>.prev and a new one started.
CsvWriter::Mode MonitorCsv::mode_for(const std::filesystem::path& path, const std::vector<std::string>& columns) {
  std::ifstream in(path, std::ios::binary);
  std::string first;
  if (!in || !std::getline(in, first)) return CsvWriter::Mode::kCreate;
  std::error_code ec;
  if (first != csv_line(columns)) {
    std::filesystem::rename(path, path.string() + ".prev", ec);
    return CsvWriter::Mode::kCreate;
  }
  in.clear();
  in.seekg(0, std::ios::end);
  const auto size = static_cast<std::streamoff>(in.tellg());
  std::streamoff keep = size;
  for (char c = 0; keep > 0; --keep) {  // back to just after the last newline
    in.seekg(keep - 1);
    if (in.get(c) && c == '\n') break;
  }
  if (keep < size) std::filesystem::resize_file(path, static_cast<std::uintmax_t>(keep), ec);
  return keep > 0 ? CsvWriter::Mode::kAppend : CsvWriter::Mode::kCreate;
}

MonitorCsv::MonitorCsv(const std::filesystem::path& path, std::vector<std::string> columns) try
    : mode_(mode_for(path, columns)), csv_(path.string(), columns, mode_) {
} catch (const CsvError& e) {
  throw UsageError(e.what());
}

MonitorNode::Domain::Domain(const Options& o, DiscoveryListener& listener)
    : participant(domain_options(o, listener)),
      actor_reader(participant),
      replay_reader(participant),
      learner_reader(participant) {
  try {
    eval_reader = std::make_unique<dds::TopicReader<msg::Evaluation>>(participant);
  } catch (const dds::DdsError& e) {
    spdlog::warn("monitor: evaluations are not read ({}); in secure mode, rerun deploy/security.sh", e.what());
  }
}

MonitorNode::MonitorNode(const Options& o)
    : opt_(o), dds_(std::make_unique<Domain>(o, listener_)), next_rejoin_check_(t0_), next_view_(t0_) {
  if (!opt_.csv_dir.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(opt_.csv_dir, ec);
    if (ec) throw UsageError("cannot create --csv-dir " + opt_.csv_dir + ": " + ec.message());
    const std::filesystem::path dir(opt_.csv_dir);
    actors_csv_ = std::make_unique<MonitorCsv>(dir / "actors.csv", csv_columns<msg::ActorStats>());
    replay_csv_ = std::make_unique<MonitorCsv>(dir / "replay.csv", csv_columns<msg::ReplayStats>());
    learner_csv_ = std::make_unique<MonitorCsv>(dir / "learner.csv", csv_columns<msg::LearnerStats>());
    evaluations_csv_ = std::make_unique<MonitorCsv>(dir / "evaluations.csv", evaluation_columns());
    participants_csv_ = std::make_unique<MonitorCsv>(dir / "participants.csv",
                                                     std::vector<std::string>{"t_s", "guid", "name", "status"});
    // The restart marker: the rows after it (in every file) are the new monitor's, t_s from 0.
    if (participants_csv_->appended())
      participants_csv_->write([](CsvWriter& w) { w.field(0.0).field("-").field("monitor").field("restarted"); });
  }
  spdlog::info("monitor on domain {} (participant profile {}, QoS {}){}", o.domain, o.profile, o.qos_file,
               o.csv_dir.empty() ? std::string() : ", CSV in " + o.csv_dir);
}

int MonitorNode::run() {
  while (!stop_requested()) {
    if (opt_.duration_s > 0 && since_start(Clock::now()) >= opt_.duration_s) break;
    take_discovery();
    take_stats();
    take_evaluations();
    maybe_rejoin(Clock::now());
    show_view(Clock::now());
  }
  take_discovery();
  spdlog::info("monitor stopping after {:.1f} s", since_start(Clock::now()));
  return kExitOk;
}

void MonitorNode::take_discovery() {
  for (auto& e : listener_.drain()) {
    state_.on_participant(e);
    if (observer_) observer_->on_participant(e);
    spdlog::info("participant {} ({}) {}", e.name, e.guid, e.status);
    if (participants_csv_)
      participants_csv_->write([&](CsvWriter& w) { w.field(since_start(e.when)).field(e.guid).field(e.name).field(e.status); });
  }
}

void MonitorNode::maybe_rejoin(Clock::time_point now) {
  if (opt_.rejoin_after_s <= 0 || rejoins_ >= kMaxRejoins || now < next_rejoin_check_) return;
  next_rejoin_check_ = now + 1s;
  const auto unheard = state_.unheard_members(now, opt_.rejoin_after_s);
  if (unheard.empty()) return;
  std::string names;
  for (const auto& n : unheard) names += (names.empty() ? "" : ", ") + n;
  ++rejoins_;
  spdlog::warn("monitor: no stats from {} in the {:.0f} s since discovery: leaving and rejoining the domain ({} of "
               "{}){}",
               names, opt_.rejoin_after_s, rejoins_, kMaxRejoins,
               opt_.security_dir.empty() ? " (a secure run is only read with --security)" : "");
  dds_.reset();  // the old participant leaves first
  take_discovery();
  dds_ = std::make_unique<Domain>(opt_, listener_);
  next_rejoin_check_ = now + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(opt_.rejoin_after_s));
}

void MonitorNode::reject_logged(const char* what, std::uint32_t version) {
  rejects_.reject(std::string(what) + " with schema_version " + std::to_string(version) + " (expected " +
                  std::to_string(msg::TYPES_VERSION) + ")");
}

void MonitorNode::take_stats() {
  auto warn = [](const std::optional<std::string>& w) {
    if (w) spdlog::warn("{}", *w);
  };
  drain(dds_->actor_reader, actor_sample_, 20ms, state_, [&](Clock::time_point t) {
    const auto& a = actor_sample_;
    if (observer_) observer_->on_actor(a, t);
    if (!state_.on_actor(a, t)) return reject_logged("ActorStats", a.schema_version());
    write_sample(actors_csv_.get(), since_start(t), a);
    warn(state_.foreign_warning("actor " + std::to_string(a.actor_id()), a.foreign_writers(), a.foreign_messages()));
  });
  drain(dds_->replay_reader, replay_sample_, 20ms, state_, [&](Clock::time_point t) {
    const auto& r = replay_sample_;
    if (observer_) observer_->on_replay(r, t);
    if (!state_.on_replay(r, t)) return reject_logged("ReplayStats", r.schema_version());
    write_sample(replay_csv_.get(), since_start(t), r);
    warn(state_.foreign_warning("replay", r.foreign_writers(), r.foreign_messages()));
  });
  drain(dds_->learner_reader, learner_sample_, 20ms, state_, [&](Clock::time_point t) {
    if (observer_) observer_->on_learner(learner_sample_, t);
    if (!state_.on_learner(learner_sample_, t)) return reject_logged("LearnerStats", learner_sample_.schema_version());
    write_sample(learner_csv_.get(), since_start(t), learner_sample_);
  });
}

void MonitorNode::take_evaluations() {
  if (!dds_->eval_reader) return;
  drain(*dds_->eval_reader, eval_sample_, 0ms, state_, [&](Clock::time_point t) {
    if (auto why = dds::validate(eval_sample_)) {
      rejects_.reject("Evaluation: " + *why);
      return;
    }
    spdlog::info("evaluation @ {} env steps, {}: success {:.0f}%, settled error {:.4f} m", eval_sample_.env_steps(),
                 eval_sample_.stage_name(), 100 * eval_sample_.success_rate(), eval_sample_.mean_error());
    if (observer_) observer_->on_evaluation(eval_sample_, t);
    if (evaluations_csv_)
      evaluations_csv_->write([&](CsvWriter& w) {
        w.field(since_start(t));
        fields(eval_sample_, [&](const char*, const auto& v) {
          if constexpr (!is_vector<std::decay_t<decltype(v)>>::value) w.field(v);
        });
      });
  });
}

void MonitorNode::show_view(Clock::time_point now) {
  if (opt_.quiet || now < next_view_) return;
  static const bool tty = ::isatty(STDOUT_FILENO) == 1;
  const std::string view = state_.render(now, since_start(now), opt_.domain);
  std::fputs(tty ? "\033[H\033[2J" : "----\n", stdout);
  std::fputs(view.c_str(), stdout);
  std::fflush(stdout);
  next_view_ = now + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(opt_.refresh_s));
}

}  // namespace skyforge::monitor
