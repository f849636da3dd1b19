// skyforge_eval: the paper's test protocol for a trained policy checkpoint or the PID baseline
// (learner/evaluation.h): trials from the fixed stationary start with seeded random waypoints,
// single- or multi-waypoint, under a condition set. Prints the table row, writes summary.json,
// summary.md, trials.csv and a few full trajectories to --out.
//
//   skyforge_eval --checkpoint RUN/checkpoints/policy_final.pb --config RUN/config.pbtxt
//                 --mode multi --noise --mass variable --out evals/td3_multi
//   skyforge_eval --pid --mode single --out evals/pid_single
//   skyforge_eval --reward-surface surface.csv --stage 0
#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include <cstdio>
#include <fstream>

#include "skyforge/actor/snapshot.h"
#include "skyforge/common/config.h"
#include "skyforge/common/log.h"
#include "skyforge/learner/evaluation.h"

int main(int argc, char** argv) {
  CLI::App app{"skyforge_eval: evaluate a policy checkpoint or the PID baseline with the paper's test protocol"};
  std::string config_path, checkpoint, out_dir, mode = "single", mass = "fixed", surface_path, log_level = "warn";
  std::vector<std::string> sets;
  bool pid = false, pid_payload = false, noise = false, wind = false, no_baselines = false;
  int trials = 100, waypoints = 0, keep = 3, stage = 0;
  std::uint64_t seed = 900;
  double half_width = 3.0, grid = 0.05;
  app.add_option("-c,--config", config_path, "Experiment config (use the run's config.pbtxt for a checkpoint)");
  app.add_option("--set", sets, "Config snippet laid over the file (repeatable)");
  auto* ck = app.add_option("--checkpoint", checkpoint, "Policy checkpoint (PolicySnapshot .pb)");
  auto* pf = app.add_flag("--pid", pid, "Evaluate the PID baseline tuned for the nominal mass (pid.*) alone");
  auto* pp = app.add_flag("--pid-payload", pid_payload,
                          "Evaluate the PID baseline tuned for the payload range (pid_payload.*) alone");
  ck->excludes(pf);
  ck->excludes(pp);
  pf->excludes(pp);
  app.add_flag("--no-baselines", no_baselines,
               "With --checkpoint: do not also fly both PID baselines on the same trials (summary.json 'baselines')");
  app.add_option("--mode", mode, "single (one waypoint) or multi (several waypoints)")
      ->check(CLI::IsMember({"single", "multi"}));
  app.add_option("--waypoints", waypoints, "Waypoints per trial in multi mode (default 6)")->check(CLI::Range(1, 64));
  app.add_flag("--noise", noise, "Measurement noise on (the curriculum's noise levels)");
  app.add_option("--mass", mass, "fixed or variable (payload extruded during the flight)")
      ->check(CLI::IsMember({"fixed", "variable"}));
  app.add_flag("--wind", wind, "Wind and gusts on (the curriculum's wind)");
  app.add_option("--trials", trials, "Number of trials (paper: 100)")->check(CLI::Range(1, 100000));
  app.add_option("--seed", seed, "Seed of the trials (same seed = same trials for every controller)");
  app.add_option("--trajectories", keep, "Full trajectories written for the first N trials")->check(CLI::Range(0, 1000));
  app.add_option("-o,--out", out_dir, "Output directory (summary.json, summary.md, trials.csv, trajectory_*.csv)");
  app.add_option("--reward-surface", surface_path, "Write the reward surface of --stage over x-y to this CSV and exit");
  app.add_option("--stage", stage, "Stage index for --reward-surface")->check(CLI::Range(0, 63));
  app.add_option("--half-width", half_width, "Half width of the reward surface grid, m")->check(CLI::PositiveNumber);
  app.add_option("--grid", grid, "Grid step of the reward surface, m")->check(CLI::PositiveNumber);
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error, off");
  CLI11_PARSE(app, argc, argv);

  try {
    skyforge::init_logging(log_level);
    const skyforge::config::Experiment cfg = skyforge::load_experiment(config_path, sets);
    namespace sl = skyforge::learner;
    if (!surface_path.empty()) {
      const auto rows = sl::reward_surface(cfg, stage, half_width, grid);
      std::ofstream f(surface_path);
      f.precision(9);
      f << "x,y,reward\n";
      for (const auto& r : rows) f << r[0] << ',' << r[1] << ',' << r[2] << '\n';
      if (!f) throw std::runtime_error("cannot write " + surface_path);
      std::printf("reward surface of %s: %zu points -> %s\n", cfg.curriculum().stage(stage).name().c_str(), rows.size(),
                  surface_path.c_str());
      return 0;
    }
    if (checkpoint.empty() && !pid && !pid_payload) {
      std::fprintf(stderr, "skyforge_eval: give --checkpoint FILE, --pid or --pid-payload\n");
      return 2;
    }
    sl::EvalSpec spec;
    spec.trials = trials;
    spec.waypoints = mode == "single" ? 1 : (waypoints > 0 ? waypoints : 6);
    spec.conditions.noise = noise;
    spec.conditions.variable_mass = mass == "variable";
    spec.conditions.wind = wind;
    spec.seed = seed;
    spec.keep_trajectories = keep;
    const auto n = static_cast<std::size_t>(trials);
    std::unique_ptr<sl::Controller> controller;
    if (pid) {
      controller = std::make_unique<sl::PidBaseline>(cfg, cfg.pid(), n);
    } else if (pid_payload) {
      controller = std::make_unique<sl::PidBaseline>(cfg, cfg.pid_payload(), n);
    } else {
      const auto snap = skyforge::actor::load_snapshot(checkpoint);
      skyforge::actor::check_snapshot_fits(snap, cfg, "checkpoint " + checkpoint);
      controller = std::make_unique<sl::PolicyController>(skyforge::actor::policy_from_snapshot(snap),
                                                          snap.algorithm() + " " + snap.experiment());
    }
    const sl::EvalReport r = sl::run_evaluation(cfg, *controller, spec);
    std::vector<sl::EvalReport> baselines;
    if (!checkpoint.empty() && !no_baselines) {
      for (const auto* gains : {&cfg.pid(), &cfg.pid_payload()}) {
        sl::PidBaseline b(cfg, *gains, n);
        sl::EvalSpec bs = spec;
        bs.keep_trajectories = 0;
        baselines.push_back(sl::run_evaluation(cfg, b, bs));
      }
    }
    std::printf("%s%s\n", sl::summary_markdown_header().c_str(), sl::format_summary_markdown(r).c_str());
    for (const auto& b : baselines) std::printf("%s\n", sl::format_summary_markdown(b).c_str());
    if (!out_dir.empty()) {
      sl::write_report(r, out_dir, baselines);
      std::printf("wrote %s/{summary.json,summary.md,trials.csv,trajectory_*.csv}\n", out_dir.c_str());
    }
    return 0;
  } catch (const skyforge::ConfigError& e) {
    std::fprintf(stderr, "skyforge_eval: %s\n", e.what());
    return 2;
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "skyforge_eval: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "skyforge_eval: error: %s\n", e.what());
    return 1;
  }
}
