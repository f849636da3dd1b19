// skyforge_sim: flies a controller (the PID baseline, hover, or a file of actions) through a
// scenario and writes the state trajectory as CSV.
#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include <cstdio>
#include <fstream>
#include <iostream>
#include <sstream>

#include "skyforge/common/process.h"
#include "skyforge/common/config.h"
#include "skyforge/common/csv.h"
#include "skyforge/common/log.h"
#include "skyforge/common/stats.h"
#include "skyforge/sim/env.h"
#include "skyforge/sim/pid.h"

namespace {

using skyforge::sim::Vec3;

struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

std::vector<double> parse_numbers(const std::string& text, char sep, const std::string& what) {
  std::vector<double> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, sep)) {
    std::size_t used = 0;
    double v = 0;
    try {
      v = std::stod(item, &used);
    } catch (const std::exception&) {
      throw UsageError(what + ": '" + item + "' is not a number");
    }
    while (used < item.size() && std::isspace(static_cast<unsigned char>(item[used]))) ++used;
    if (used != item.size()) throw UsageError(what + ": '" + item + "' is not a number");
    if (!std::isfinite(v)) throw UsageError(what + ": '" + item + "' is not finite");
    out.push_back(v);
  }
  return out;
}

Vec3 parse_point(const std::string& text, const std::string& what) {
  const auto v = parse_numbers(text, ',', what);
  if (v.size() != 3) throw UsageError(what + ": expected x,y,z, got '" + text + "'");
  return {v[0], v[1], v[2]};
}

std::vector<Vec3> parse_waypoints(const std::string& text) {
  std::vector<Vec3> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ';'))
    if (!item.empty()) out.push_back(parse_point(item, "--waypoints"));
  if (out.empty()) throw UsageError("--waypoints: no waypoint given");
  return out;
}

// Actions file: one normalised action "roll,pitch,thrust" per line; '#' comments and a header
// line starting with a letter are skipped.
std::vector<std::array<float, 3>> read_actions(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw UsageError("--actions: cannot open '" + path + "'");
  std::vector<std::array<float, 3>> out;
  std::string line;
  int lineno = 0;
  while (std::getline(in, line)) {
    ++lineno;
    if (line.empty() || line[0] == '#' || std::isalpha(static_cast<unsigned char>(line[0]))) continue;
    const auto v = parse_numbers(line, ',', path + ":" + std::to_string(lineno));
    if (v.size() != 3) throw UsageError(path + ":" + std::to_string(lineno) + ": expected 3 values, got " + std::to_string(v.size()));
    out.push_back({static_cast<float>(v[0]), static_cast<float>(v[1]), static_cast<float>(v[2])});
  }
  if (out.empty()) throw UsageError("--actions: '" + path + "' holds no action");
  return out;
}

int stage_index(const std::string& s, const skyforge::sim::EnvModel& model) {
  for (int i = 0; i < model.num_stages(); ++i) {
    const std::string& name = model.stage(i).name();
    if (s == name || s == "C" + std::to_string(i + 1) || s == std::to_string(i + 1)) return i;
  }
  throw UsageError("--stage: unknown stage '" + s + "' (use C1..C" + std::to_string(model.num_stages()) +
                   " or a stage name)");
}

struct Options {
  std::string config_path, controller = "pid", actions_path, stage = "C1", waypoints, start, out_path = "-";
  std::string log_level = "info", model;
  std::vector<std::string> sets;
  int episodes = 1;
  std::uint64_t seed = 0;
  bool seed_given = false, test_mode = false, print_config = false;
  double payload = -1;
};

void add_options(CLI::App& app, Options& o) {
  app.add_option("-c,--config", o.config_path, "Experiment config (protobuf text format)");
  app.add_option("--set", o.sets, "Config snippet laid over the file, e.g. 'sim { model: ROTOR }' (repeatable)");
  app.add_option("--controller", o.controller, "pid | hover | actions")->check(CLI::IsMember({"pid", "hover", "actions"}));
  app.add_option("--actions", o.actions_path, "CSV of normalised actions roll,pitch,thrust (with --controller actions)");
  app.add_option("--model", o.model, "Vehicle model override")->check(CLI::IsMember({"guidance", "rotor"}));
  app.add_option("--stage", o.stage, "Curriculum stage: C1..C4, 1..4 or a stage name");
  app.add_option("--waypoints", o.waypoints, "Waypoints 'x,y,z;x,y,z;...' (default: sampled from the stage)");
  app.add_option("--start", o.start, "Start position 'x,y,z' (default: the stage's)");
  app.add_option("--payload", o.payload, "Payload of material at start, kg (default: sampled from the stage)")
      ->check(CLI::Range(0.0, 100.0));
  app.add_flag("--test-mode", o.test_mode, "Fixed start (the paper's test protocol)");
  app.add_option("-n,--episodes", o.episodes, "Episodes to fly")->check(CLI::Range(1, 1000000));
  app.add_option("--seed", o.seed, "Seed (default: the config's)")->each([&o](const std::string&) { o.seed_given = true; });
  app.add_option("-o,--out", o.out_path, "Trajectory CSV path, '-' for stdout");
  app.add_flag("--print-config", o.print_config, "Print the resolved config and exit");
  app.add_option("--log-level", o.log_level, "trace, debug, info, warn, error, off");
}

// The trajectory CSV: one row per sample time with the full physical state.
const std::vector<std::string> kTrajectoryColumns = {
    "episode", "t", "x", "y", "z", "vx", "vy", "vz", "roll", "pitch", "yaw", "ax", "ay", "az", "mass", "payload",
    "extruding", "target_x", "target_y", "target_z", "waypoint", "thrust", "act_roll", "act_pitch", "act_thrust",
    "wind_x", "wind_y", "wind_z", "reward", "end"};

// One row for the current state of episode `episode`; `reward` is the last step's (0 at reset).
void write_state(skyforge::CsvWriter& out, int episode, const skyforge::sim::EnvState& s, double reward) {
  const auto& v = s.vehicle;
  const Vec3& t = s.cond.waypoints[s.waypoint_index];
  const Vec3 wind = s.cond.steady_wind + s.gust;
  out.row(episode, s.time, v.position.x(), v.position.y(), v.position.z(), v.velocity.x(), v.velocity.y(),
          v.velocity.z(), v.euler[0], v.euler[1], v.euler[2], v.acceleration.x(), v.acceleration.y(),
          v.acceleration.z(), s.mass, s.payload, s.extruding, t.x(), t.y(), t.z(), s.waypoint_index, v.thrust,
          s.last_action[0], s.last_action[1], s.last_action[2], wind.x(), wind.y(), wind.z(), reward,
          skyforge::sim::to_string(s.end));
}

// What flies the episodes: the PID, a hover command, or the actions file (then the episode
// stops when the file runs out).
class Pilot {
 public:
  Pilot(const Options& o, const skyforge::config::Experiment& cfg, const skyforge::sim::EnvModel& m)
      : kind_(o.controller), cfg_(cfg), model_(m), pid_(cfg.pid(), m),
        actions_(o.controller == "actions" ? read_actions(o.actions_path) : std::vector<std::array<float, 3>>{}) {}
  void reset() {
    pid_.reset();
    k_ = 0;
  }
  // The next action, or false when the actions file is used up.
  bool act(const skyforge::sim::Environment& env, std::array<float, 3>& a) {
    if (kind_ == "pid") {
      a = pid_.act(env.observation());
    } else if (kind_ == "hover") {
      // Zero acceleration against the disturbance estimate, or the hover attitude command.
      skyforge::sim::AttitudeCommand hover;
      hover.thrust = env.state().mass * cfg_.sim().gravity();
      a = model_.flight().action_space == SKYFORGE_FC_ACTION_ACCELERATION ? std::array<float, 3>{0, 0, 0}
                                                                         : model_.unscale_action(hover, env.state().mass);
    } else {
      if (k_ >= actions_.size()) return false;
      a = actions_[k_++];
    }
    return true;
  }

 private:
  std::string kind_;
  const skyforge::config::Experiment& cfg_;
  const skyforge::sim::EnvModel& model_;
  skyforge::sim::PidController pid_;
  std::vector<std::array<float, 3>> actions_;
  std::size_t k_ = 0;
};

// Flies one episode, writing every state; returns the last step's result.
skyforge::sim::StepResult fly(skyforge::sim::Environment& env, Pilot& pilot, skyforge::CsvWriter& out, int ep) {
  pilot.reset();
  write_state(out, ep, env.state(), 0.0);
  skyforge::sim::StepResult r;
  std::array<float, 3> a{};
  while (!r.done() && pilot.act(env, a)) {
    r = env.step(a);
    write_state(out, ep, env.state(), r.reward);
  }
  return r;
}

skyforge::CsvWriter open_output(const std::string& path) {
  if (path == "-") return skyforge::CsvWriter(std::cout, "stdout", kTrajectoryColumns);
  try {
    return skyforge::CsvWriter(path, kTrajectoryColumns);
  } catch (const skyforge::CsvError& e) {
    throw UsageError(std::string("--out: ") + e.what());
  }
}

skyforge::sim::ResetOptions reset_options(const Options& o) {
  skyforge::sim::ResetOptions opt;
  opt.test_mode = o.test_mode;
  if (!o.waypoints.empty()) opt.waypoints = parse_waypoints(o.waypoints);
  if (!o.start.empty()) opt.start = parse_point(o.start, "--start");
  if (o.payload >= 0) opt.payload = o.payload;
  return opt;
}

int run(Options o) {
  skyforge::init_logging(o.log_level);
  if (!o.model.empty()) o.sets.push_back(std::string("sim { model: ") + (o.model == "rotor" ? "ROTOR" : "GUIDANCE") + " }");
  const skyforge::config::Experiment loaded = skyforge::load_experiment(o.config_path, o.sets);
  if (o.print_config) {
    std::cout << skyforge::to_text(loaded);
    return 0;
  }
  // Every controller here commands the vehicle itself: none flies through env.residual_base.
  const skyforge::config::Experiment cfg = skyforge::without_residual(loaded);
  if (o.controller == "actions" && o.actions_path.empty()) throw UsageError("--controller actions needs --actions FILE");
  if (o.controller != "actions" && !o.actions_path.empty()) throw UsageError("--actions is only used with --controller actions");
  const std::uint64_t seed = o.seed_given ? o.seed : cfg.seed();
  skyforge::sim::Environment env(cfg, seed);
  const auto& m = env.model();
  const int st = stage_index(o.stage, m);
  const skyforge::sim::ResetOptions opt = reset_options(o);
  Pilot pilot(o, cfg, m);
  skyforge::CsvWriter out = open_output(o.out_path);
  spdlog::info("model={} stage={} controller={} episodes={} seed={}", m.vehicle().name(), m.stage(st).name(),
               o.controller, o.episodes, seed);
  int successes = 0, crashes = 0;
  std::vector<double> distances, times;
  for (int ep = 0; ep < o.episodes; ++ep) {
    env.reset(st, opt);
    const skyforge::sim::StepResult r = fly(env, pilot, out, ep);
    const auto& s = env.state();
    successes += r.end == skyforge::sim::EpisodeEnd::kSuccess;
    crashes += r.end == skyforge::sim::EpisodeEnd::kCrash;
    distances.push_back(r.distance);
    times.push_back(s.time);
    if (o.episodes <= 20 || spdlog::should_log(spdlog::level::debug))
      spdlog::info("episode {}: {} after {:.2f} s, return {:.2f}, waypoints {}/{}, final distance {:.4f} m, mass {:.4f} -> {:.4f} kg",
                   ep, skyforge::sim::to_string(r.end), s.time, s.episode_return,
                   r.end == skyforge::sim::EpisodeEnd::kSuccess ? s.cond.waypoints.size() : s.waypoint_index,
                   s.cond.waypoints.size(), r.distance, m.dry_mass() + s.cond.payload, s.mass);
  }
  out.close();
  spdlog::info("success {}/{}, crashes {}, mean final distance {:.4f} m, mean episode time {:.2f} s; trajectory written to {}",
               successes, o.episodes, crashes, skyforge::stats::mean(distances), skyforge::stats::mean(times),
               o.out_path == "-" ? "stdout" : o.out_path);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"skyforge_sim: fly a controller through a scenario and write the trajectory as CSV"};
  app.option_defaults()->always_capture_default();  // --help shows every default
  Options o;
  add_options(app, o);
  CLI11_PARSE(app, argc, argv);
  return skyforge::run_main<UsageError>("skyforge_sim", [&] { return run(o); });
}
