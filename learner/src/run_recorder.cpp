#include "skyforge/learner/run_recorder.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <stdexcept>

#include "skyforge/actor/snapshot.h"
#include "skyforge/common/config.h"

namespace skyforge::learner {

namespace fs = std::filesystem;

RunRecorder::RunRecorder(const std::string& dir, const config::Experiment& cfg) : dir_(dir) {
  std::error_code ec;
  fs::create_directories(fs::path(dir) / "checkpoints", ec);
  if (ec) throw std::runtime_error("cannot create run directory " + dir + ": " + ec.message());
  {
    std::ofstream c(fs::path(dir) / "config.pbtxt");
    c << to_text(cfg);
    if (!c) throw std::runtime_error("cannot write " + (fs::path(dir) / "config.pbtxt").string());
  }
  metrics_.open(fs::path(dir) / "metrics.csv");
  episodes_.open(fs::path(dir) / "episodes.csv");
  evals_.open(fs::path(dir) / "eval.csv");
  if (!metrics_ || !episodes_ || !evals_) throw std::runtime_error("cannot write the CSV files in " + dir);
  metrics_ << "env_steps,episodes,updates,stage,recent_return,recent_success,recent_error,critic_loss,actor_loss,"
              "mean_q,replay_size,wall_s\n";
  evals_ << "env_steps,stage,episodes,success_rate,mean_return,std_return,mean_error,std_error,crashes,mean_time\n";
  episodes_ << "episode,env_steps,env,stage,return,steps,end,waypoints_reached,waypoints,final_distance,mass_start,"
               "mass_end,actor\n";
}

void RunRecorder::episode(std::uint64_t env_steps, const sim::EpisodeSummary& e, int actor) {
  episodes_ << episode_no_++ << ',' << env_steps << ',' << e.env << ',' << e.stage << ',' << e.episode_return << ','
            << e.steps << ',' << sim::to_string(e.end) << ',' << e.waypoints_reached << ',' << e.waypoints << ','
            << e.final_distance << ',' << e.mass_start << ',' << e.mass_end << ',' << actor << '\n';
}

void RunRecorder::metrics(const MetricsRow& m) {
  metrics_ << m.env_steps << ',' << m.episodes << ',' << m.updates << ',' << m.stage << ',' << m.recent_return << ','
           << m.recent_success << ',' << m.recent_error << ',' << m.update.critic_loss << ',' << m.update.actor_loss
           << ',' << m.update.mean_q << ',' << m.replay_size << ',' << m.wall_s << '\n';
  metrics_.flush();
  episodes_.flush();
}

void RunRecorder::eval(std::uint64_t env_steps, const EvalResult& r) {
  evals_ << env_steps << ',' << r.stage << ',' << r.episodes << ',' << r.success_rate << ',' << r.mean_return << ','
         << r.std_return << ',' << r.mean_error << ',' << r.std_error << ',' << r.crashes << ',' << r.mean_time << '\n';
  evals_.flush();
}

std::string RunRecorder::checkpoint(const config::PolicySnapshot& s, const std::string& tag) {
  const fs::path p = fs::path(dir_) / "checkpoints" / ("policy_" + tag + ".pb");
  actor::save_snapshot(p.string(), s);
  actor::save_snapshot((fs::path(dir_) / "checkpoints" / "policy_latest.pb").string(), s);
  return p.string();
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
