// skyforge_sim: flies a controller (the PID baseline, hover, or a file of actions) through a
// scenario and writes the state trajectory as CSV.
#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include <cstdio>
#include <fstream>
#include <iostream>
#include <sstream>

#include "skyforge/common/config.h"
#include "skyforge/common/log.h"
#include "skyforge/sim/env.h"
#include "skyforge/sim/pid.h"
#include "skyforge/sim/trajectory.h"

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

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"skyforge_sim: fly a controller through a scenario and write the trajectory as CSV"};
  std::string config_path, controller = "pid", actions_path, stage = "C1", waypoints, start, out_path = "-";
  std::string log_level = "info", model;
  std::vector<std::string> sets;
  int episodes = 1;
  std::uint64_t seed = 0;
  bool seed_given = false, test_mode = false, print_config = false;
  double payload = -1;
  app.add_option("-c,--config", config_path, "Experiment config (protobuf text format)");
  app.add_option("--set", sets, "Config snippet laid over the file, e.g. 'sim { model: ROTOR }' (repeatable)");
  app.add_option("--controller", controller, "pid | hover | actions")->check(CLI::IsMember({"pid", "hover", "actions"}));
  app.add_option("--actions", actions_path, "CSV of normalised actions roll,pitch,thrust (with --controller actions)");
  app.add_option("--model", model, "Vehicle model override")->check(CLI::IsMember({"guidance", "rotor"}));
  app.add_option("--stage", stage, "Curriculum stage: C1..C4, 1..4 or a stage name");
  app.add_option("--waypoints", waypoints, "Waypoints 'x,y,z;x,y,z;...' (default: sampled from the stage)");
  app.add_option("--start", start, "Start position 'x,y,z' (default: the stage's)");
  app.add_option("--payload", payload, "Payload of material at start, kg (default: sampled from the stage)")
      ->check(CLI::Range(0.0, 100.0));
  app.add_flag("--test-mode", test_mode, "Fixed start (the paper's test protocol)");
  app.add_option("-n,--episodes", episodes, "Episodes to fly")->check(CLI::Range(1, 1000000));
  app.add_option("--seed", seed, "Seed (default: the config's)")->each([&](const std::string&) { seed_given = true; });
  app.add_option("-o,--out", out_path, "Trajectory CSV path, '-' for stdout");
  app.add_flag("--print-config", print_config, "Print the resolved config and exit");
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error, off");
  CLI11_PARSE(app, argc, argv);

  try {
    skyforge::init_logging(log_level);
    if (!model.empty()) sets.push_back(std::string("sim { model: ") + (model == "rotor" ? "ROTOR" : "GUIDANCE") + " }");
    const skyforge::config::Experiment cfg = skyforge::load_experiment(config_path, sets);
    if (print_config) {
      std::cout << skyforge::to_text(cfg);
      return 0;
    }
    if (controller == "actions" && actions_path.empty()) throw UsageError("--controller actions needs --actions FILE");
    if (controller != "actions" && !actions_path.empty()) throw UsageError("--actions is only used with --controller actions");

    skyforge::sim::Environment env(cfg, seed_given ? seed : cfg.seed());
    const auto& m = env.model();
    const int st = stage_index(stage, m);
    skyforge::sim::ResetOptions opt;
    opt.test_mode = test_mode;
    if (!waypoints.empty()) opt.waypoints = parse_waypoints(waypoints);
    if (!start.empty()) opt.start = parse_point(start, "--start");
    if (payload >= 0) opt.payload = payload;
    const auto actions = controller == "actions" ? read_actions(actions_path) : std::vector<std::array<float, 3>>{};

    std::ofstream file;
    if (out_path != "-") {
      file.open(out_path);
      if (!file) throw UsageError("--out: cannot write '" + out_path + "'");
    }
    std::ostream& out = out_path == "-" ? std::cout : file;
    skyforge::sim::TrajectoryWriter writer(out);
    skyforge::sim::PidController pid(cfg.pid(), m);

    spdlog::info("model={} stage={} controller={} episodes={} seed={}", m.vehicle().name(), m.stage(st).name(),
                 controller, episodes, seed_given ? seed : cfg.seed());
    int successes = 0, crashes = 0;
    double sum_distance = 0, sum_time = 0;
    for (int ep = 0; ep < episodes; ++ep) {
      env.reset(st, opt);
      pid.reset();
      writer.write(ep, env.state(), 0.0);
      skyforge::sim::StepResult r;
      std::size_t k = 0;
      while (!r.done()) {
        std::array<float, 3> a{};
        if (controller == "pid") {
          a = pid.act(env.observation());
        } else if (controller == "hover") {
          skyforge::sim::AttitudeCommand hover;
          hover.thrust = env.state().mass * cfg.sim().gravity();
          a = m.unscale_action(hover);
        } else {
          if (k >= actions.size()) break;
          a = actions[k];
        }
        ++k;
        r = env.step(a);
        writer.write(ep, env.state(), r.reward);
      }
      const auto& s = env.state();
      successes += r.end == skyforge::sim::EpisodeEnd::kSuccess;
      crashes += r.end == skyforge::sim::EpisodeEnd::kCrash;
      sum_distance += r.distance;
      sum_time += s.time;
      if (episodes <= 20 || spdlog::should_log(spdlog::level::debug))
        spdlog::info("episode {}: {} after {:.2f} s, return {:.2f}, waypoints {}/{}, final distance {:.4f} m, mass {:.4f} -> {:.4f} kg",
                   ep, skyforge::sim::to_string(r.end), s.time, s.episode_return,
                   r.end == skyforge::sim::EpisodeEnd::kSuccess ? s.cond.waypoints.size() : s.waypoint_index,
                   s.cond.waypoints.size(), r.distance, m.dry_mass() + s.cond.payload, s.mass);
    }
    spdlog::info("success {}/{}, crashes {}, mean final distance {:.4f} m, mean episode time {:.2f} s; trajectory written to {}",
                 successes, episodes, crashes, sum_distance / episodes, sum_time / episodes,
                 out_path == "-" ? "stdout" : out_path);
    return 0;
  } catch (const UsageError& e) {
    std::fprintf(stderr, "skyforge_sim: %s\n", e.what());
    return 2;
  } catch (const skyforge::ConfigError& e) {
    std::fprintf(stderr, "skyforge_sim: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "skyforge_sim: error: %s\n", e.what());
    return 1;
  }
}
