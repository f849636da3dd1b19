#include "skyforge/learner/run_recorder.h"

#include <cmath>
#include <cstdlib>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <stdexcept>

#include "skyforge/actor/snapshot.h"
#include "skyforge/common/checkpoint.h"
#include "skyforge/common/config.h"
#include "skyforge/common/csv.h"

namespace skyforge::learner {

namespace fs = std::filesystem;

namespace {

const std::vector<std::string> kMetricsColumns = {
    "env_steps", "episodes", "updates", "stage", "recent_return", "recent_success", "recent_error", "critic_loss",
    "actor_loss", "mean_q", "replay_size", "wall_s"};
const std::vector<std::string> kEvalColumns = {
    "env_steps", "stage", "episodes", "success_rate", "mean_return", "std_return", "mean_error", "std_error",
    "crashes", "mean_time", "crossing_error", "peak_tilt_deg", "peak_speed_mps", "saturated_fraction", "wall_s"};
const std::vector<std::string> kEpisodesColumns = {
    "episode", "env_steps", "env", "stage", "return", "steps", "end", "waypoints_reached", "waypoints",
    "final_distance", "mass_start", "mass_end", "actor", "settled_error"};

// Keeps the header and the rows whose column `col` (env_steps) is <= max_steps; returns the
// rows kept. A missing file gets just the header.
std::uint64_t trim_csv(const fs::path& path, const std::vector<std::string>& columns, int col,
                       std::uint64_t max_steps) {
  std::ifstream in(path);
  std::string out = csv_line(columns) + "\n", line;
  std::uint64_t kept = 0;
  if (in && std::getline(in, line)) {
    while (std::getline(in, line)) {
      std::size_t start = 0;
      for (int c = 0; c < col && start != std::string::npos; ++c) {
        start = line.find(',', start);
        if (start != std::string::npos) ++start;
      }
      if (start == std::string::npos) continue;
      char* end = nullptr;
      const unsigned long long v = std::strtoull(line.c_str() + start, &end, 10);
      if (end == line.c_str() + start || v > max_steps) continue;
      out += line;
      out += '\n';
      ++kept;
    }
  }
  in.close();
  write_file_atomic(path.string(), out);
  return kept;
}

void write_config(const fs::path& dir, const config::Experiment& cfg) {
  std::error_code ec;
  fs::create_directories(dir / "checkpoints", ec);
  if (ec) throw std::runtime_error("cannot create run directory " + dir.string() + ": " + ec.message());
  std::ofstream c(dir / "config.pbtxt");
  c << to_text(cfg);
  if (!c) throw std::runtime_error("cannot write " + (dir / "config.pbtxt").string());
}

}  // namespace

RunRecorder::RunRecorder(const std::string& dir, const config::Experiment& cfg) : dir_(dir) {
  write_config(dir, cfg);
  const fs::path d(dir);
  metrics_.emplace((d / "metrics.csv").string(), kMetricsColumns);
  episodes_.emplace((d / "episodes.csv").string(), kEpisodesColumns);
  evals_.emplace((d / "eval.csv").string(), kEvalColumns);
}

RunRecorder::RunRecorder(const std::string& dir, const config::Experiment& cfg, Resume from) : dir_(dir) {
  write_config(dir, cfg);
  const fs::path d(dir);
  trim_csv(d / "metrics.csv", kMetricsColumns, 0, from.env_steps);
  trim_csv(d / "eval.csv", kEvalColumns, 0, from.env_steps);
  episode_no_ = trim_csv(d / "episodes.csv", kEpisodesColumns, 1, from.env_steps);
  constexpr auto kAppend = CsvWriter::Mode::kAppend;
  metrics_.emplace((d / "metrics.csv").string(), kMetricsColumns, kAppend);
  episodes_.emplace((d / "episodes.csv").string(), kEpisodesColumns, kAppend);
  evals_.emplace((d / "eval.csv").string(), kEvalColumns, kAppend);
}

void RunRecorder::episode(std::uint64_t env_steps, const sim::EpisodeSummary& e, int actor) {
  episodes_->row(episode_no_++, env_steps, e.env, e.stage, e.episode_return, e.steps, sim::to_string(e.end),
                 e.waypoints_reached, e.waypoints, e.final_distance, e.mass_start, e.mass_end, actor, e.settled_error);
}

void RunRecorder::metrics(const MetricsRow& m) {
  metrics_->row(m.env_steps, m.episodes, m.updates, m.stage, m.recent_return, m.recent_success, m.recent_error,
                m.update.critic_loss, m.update.actor_loss, m.update.mean_q, m.replay_size, m.wall_s);
  metrics_->flush();
  episodes_->flush();
}

void RunRecorder::eval(std::uint64_t env_steps, const EvalSummary& r, double wall_s) {
  evals_->row(env_steps, r.stage, r.trials, r.success_rate, r.mean_return, r.std_return, r.mean_error, r.precision,
              r.crashes, r.mean_time, r.crossing_error, r.peak_tilt_deg, r.peak_speed_mps, r.saturated_fraction,
              wall_s);
  evals_->flush();
}

void RunRecorder::close() {
  metrics_->close();
  episodes_->close();
  evals_->close();
}

std::string RunRecorder::checkpoint(const config::PolicySnapshot& s, const std::string& tag) {
  const fs::path p = fs::path(dir_) / "checkpoints" / ("policy_" + tag + ".pb");
  actor::save_snapshot(p.string(), s);
  actor::save_snapshot((fs::path(dir_) / "checkpoints" / "policy_latest.pb").string(), s);
  return p.string();
}

std::string RunRecorder::state_checkpoint(const google::protobuf::MessageLite& state, const std::string& kind,
                                          const std::string& prefix, std::uint64_t number, std::size_t keep) {
  const CheckpointRotation rot(fs::path(dir_) / "checkpoints", prefix, keep);
  const std::string path = rot.path(number);
  write_checkpoint(path, kind, state);
  rot.prune();
  return path;
}

std::string format_count(double v) {
  char buf[32];
  if (v >= 1e6) std::snprintf(buf, sizeof buf, "%.2fM", v / 1e6);
  else if (v >= 1e3) std::snprintf(buf, sizeof buf, "%.1fk", v / 1e3);
  else std::snprintf(buf, sizeof buf, "%.0f", v);
  return buf;
}

std::string format_duration(double s) {
  if (!std::isfinite(s) || s < 0) return "?";
  char buf[32];
  const auto t = static_cast<long>(s);
  if (t >= 3600) std::snprintf(buf, sizeof buf, "%ldh%02ldm", t / 3600, (t / 60) % 60);
  else std::snprintf(buf, sizeof buf, "%ldm%02lds", t / 60, t % 60);
  return buf;
}

}  // namespace skyforge::learner
