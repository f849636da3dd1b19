// skyforge_eval: the paper's test protocol for a trained policy checkpoint or the PID baseline
// (learner/evaluation.h): trials from the fixed stationary start with seeded random waypoints,
// single- or multi-waypoint, under a condition set. Prints the table row, writes summary.json,
// summary.md, trials.csv and a few full trajectories to --out.
//
//   skyforge_eval --checkpoint RUN/checkpoints/policy_final.pb --config RUN/config.pbtxt
//                 --mode multi --noise --mass variable --out evals/td3_multi
//   skyforge_eval --pid --mode single --out evals/pid_single
//   skyforge_eval --checkpoint RUN/checkpoints/policy_final.pb -c RUN/config.pbtxt --sweep --out evals/sweep
//   skyforge_eval --reward-surface surface.csv --stage 0
#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "skyforge/common/process.h"
#include "skyforge/actor/snapshot.h"
#include "skyforge/common/config.h"
#include "skyforge/common/csv.h"
#include "skyforge/common/log.h"
#include "skyforge/learner/evaluation.h"
#include "skyforge/learner/sweep.h"

namespace {

namespace sl = skyforge::learner;

struct Options {
  std::string config_path, checkpoint, out_dir, mode = "single", mass = "fixed", surface_path, log_level = "warn";
  std::vector<std::string> sets;
  bool pid = false, pid_payload = false, noise = false, wind = false, no_baselines = false, sweep = false;
  std::vector<std::string> axes;
  int trials = 100, waypoints = 0, keep = 3, stage = 0;
  std::uint64_t seed = 900;
  double half_width = 3.0, grid = 0.05;
};

void add_options(CLI::App& app, Options& o) {
  app.add_option("-c,--config", o.config_path, "Experiment config (use the run's config.pbtxt for a checkpoint)");
  app.add_option("--set", o.sets, "Config snippet laid over the file (repeatable)");
  auto* ck = app.add_option("--checkpoint", o.checkpoint, "Policy checkpoint (PolicySnapshot .pb)");
  auto* pf = app.add_flag("--pid", o.pid, "Evaluate the PID baseline tuned for the nominal mass (pid.*) alone");
  auto* pp = app.add_flag("--pid-payload", o.pid_payload,
                          "Evaluate the PID baseline tuned for the payload range (pid_payload.*) alone");
  ck->excludes(pf);
  ck->excludes(pp);
  pf->excludes(pp);
  app.add_flag("--no-baselines", o.no_baselines,
               "With --checkpoint: do not also fly both PID baselines on the same trials (summary.json 'baselines')");
  app.add_option("--mode", o.mode, "single (one waypoint) or multi (several waypoints)")
      ->check(CLI::IsMember({"single", "multi"}));
  app.add_option("--waypoints", o.waypoints, "Waypoints per trial in multi mode (default 6)")->check(CLI::Range(1, 64));
  app.add_flag("--noise", o.noise, "Measurement noise on (the curriculum's noise levels)");
  app.add_option("--mass", o.mass, "fixed or variable (payload extruded during the flight)")
      ->check(CLI::IsMember({"fixed", "variable"}));
  app.add_flag("--wind", o.wind, "Wind and gusts on (the curriculum's wind)");
  app.add_option("--trials", o.trials, "Number of trials (paper: 100)")->check(CLI::Range(1, 100000));
  app.add_option("--seed", o.seed, "Seed of the trials (same seed = same trials for every controller)");
  app.add_option("--trajectories", o.keep, "Full trajectories written for the first N trials")->check(CLI::Range(0, 1000));
  app.add_option("-o,--out", o.out_dir, "Output directory (summary.json, summary.md, trials.csv, trajectory_*.csv)");
  app.add_flag("--sweep", o.sweep,
               "Robustness sweep (learner/sweep.h): the controller(s) on target reaching, one plant or condition "
               "axis at a time, --trials per point; writes sweep.csv, sweep.md, sweep.json to --out");
  app.add_option("--axes", o.axes, "With --sweep: only these axes (attitude_response, motor_time_constant, "
                                   "command_latency, mass, thrust_coeff, wind, noise, initial_yaw)")
      ->delimiter(',');
  app.add_option("--reward-surface", o.surface_path, "Write the reward surface of --stage over x-y to this CSV and exit");
  app.add_option("--stage", o.stage, "Stage index for --reward-surface")->check(CLI::Range(0, 63));
  app.add_option("--half-width", o.half_width, "Half width of the reward surface grid, m")->check(CLI::PositiveNumber);
  app.add_option("--grid", o.grid, "Grid step of the reward surface, m")->check(CLI::PositiveNumber);
  app.add_option("--log-level", o.log_level, "trace, debug, info, warn, error, off");
}

void write_surface(const skyforge::config::Experiment& cfg, const Options& o) {
  const auto rows = sl::reward_surface(cfg, o.stage, o.half_width, o.grid);
  skyforge::CsvWriter f(o.surface_path, {"x", "y", "reward"});
  for (const auto& r : rows) f.row(r[0], r[1], r[2]);
  f.close();
  std::printf("reward surface of %s: %zu points -> %s\n", cfg.curriculum().stage(o.stage).name().c_str(), rows.size(),
              o.surface_path.c_str());
}

sl::EvalSpec spec_of(const Options& o) {
  sl::EvalSpec spec;
  spec.trials = o.trials;
  spec.waypoints = o.mode == "single" ? 1 : (o.waypoints > 0 ? o.waypoints : 6);
  spec.conditions.noise = o.noise;
  spec.conditions.variable_mass = o.mass == "variable";
  spec.conditions.wind = o.wind;
  spec.seed = o.seed;
  spec.keep_trajectories = o.keep;
  return spec;
}

std::unique_ptr<sl::Controller> make_controller(const skyforge::config::Experiment& cfg, const Options& o) {
  const auto n = static_cast<std::size_t>(o.trials);
  if (o.pid) return std::make_unique<sl::PidBaseline>(cfg, cfg.pid(), n);
  if (o.pid_payload) return std::make_unique<sl::PidBaseline>(cfg, cfg.pid_payload(), n);
  const auto snap = skyforge::actor::load_snapshot(o.checkpoint);
  skyforge::actor::check_snapshot_fits(snap, cfg, "checkpoint " + o.checkpoint);
  return std::make_unique<sl::PolicyController>(skyforge::actor::policy_from_snapshot(snap),
                                                snap.algorithm() + " " + snap.experiment());
}

// Both PID baselines flown on the trials of `spec` (no trajectories kept).
std::vector<sl::EvalReport> fly_baselines(const skyforge::config::Experiment& cfg, sl::EvalSpec spec) {
  std::vector<sl::EvalReport> out;
  spec.keep_trajectories = 0;
  for (const auto* gains : {&cfg.pid(), &cfg.pid_payload()}) {
    sl::PidBaseline b(cfg, *gains, static_cast<std::size_t>(spec.trials));
    out.push_back(sl::run_evaluation(cfg, b, spec));
  }
  return out;
}

// The controllers a sweep flies at every point: the one asked for, and with a checkpoint both
// PID baselines unless --no-baselines.
std::vector<sl::ControllerFactory> sweep_controllers(const Options& o) {
  std::vector<sl::ControllerFactory> out;
  const auto n = static_cast<std::size_t>(o.trials);
  if (!o.checkpoint.empty()) {
    const auto snap = std::make_shared<skyforge::config::PolicySnapshot>(skyforge::actor::load_snapshot(o.checkpoint));
    out.push_back([snap, o](const skyforge::config::Experiment& c) -> std::unique_ptr<sl::Controller> {
      skyforge::actor::check_snapshot_fits(*snap, c, "checkpoint " + o.checkpoint);
      return std::make_unique<sl::PolicyController>(skyforge::actor::policy_from_snapshot(*snap),
                                                    snap->algorithm() + " " + snap->experiment());
    });
  }
  const bool baselines = !o.checkpoint.empty() && !o.no_baselines;
  if (o.pid || baselines)
    out.push_back([n](const skyforge::config::Experiment& c) { return std::make_unique<sl::PidBaseline>(c, c.pid(), n); });
  if (o.pid_payload || baselines)
    out.push_back(
        [n](const skyforge::config::Experiment& c) { return std::make_unique<sl::PidBaseline>(c, c.pid_payload(), n); });
  return out;
}

int run_sweep(const skyforge::config::Experiment& cfg, const Options& o) {
  if (o.out_dir.empty()) {
    std::fprintf(stderr, "skyforge_eval: --sweep needs --out DIR\n");
    return 2;
  }
  const auto points = sl::sweep_points(cfg, o.axes);
  const auto rows = sl::run_sweep(cfg, points, sweep_controllers(o), o.trials, o.seed);
  std::printf("%s", sl::sweep_markdown(rows).c_str());
  sl::write_sweep(rows, o.out_dir, o.trials, o.seed);
  std::printf("wrote %s/{sweep.csv,sweep.md,sweep.json}\n", o.out_dir.c_str());
  return 0;
}

int run(const Options& o) {
  skyforge::init_logging(o.log_level);
  const skyforge::config::Experiment cfg = skyforge::load_experiment(o.config_path, o.sets);
  if (!o.surface_path.empty()) {
    write_surface(cfg, o);
    return 0;
  }
  if (o.checkpoint.empty() && !o.pid && !o.pid_payload) {
    std::fprintf(stderr, "skyforge_eval: give --checkpoint FILE, --pid or --pid-payload\n");
    return 2;
  }
  if (o.sweep) return run_sweep(cfg, o);
  const sl::EvalSpec spec = spec_of(o);
  const auto controller = make_controller(cfg, o);
  const sl::EvalReport r = sl::run_evaluation(cfg, *controller, spec);
  const bool with_baselines = !o.checkpoint.empty() && !o.no_baselines;
  const auto baselines = with_baselines ? fly_baselines(cfg, spec) : std::vector<sl::EvalReport>{};
  std::printf("%s%s\n", sl::summary_markdown_header().c_str(), sl::format_summary_markdown(r).c_str());
  for (const auto& b : baselines) std::printf("%s\n", sl::format_summary_markdown(b).c_str());
  if (!o.out_dir.empty()) {
    sl::write_report(r, o.out_dir, baselines);
    std::printf("wrote %s/{summary.json,summary.md,trials.csv,trajectory_*.csv}\n", o.out_dir.c_str());
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"skyforge_eval: evaluate a policy checkpoint or the PID baseline with the paper's test protocol"};
  app.option_defaults()->always_capture_default();  // --help shows every default
  Options o;
  add_options(app, o);
  CLI11_PARSE(app, argc, argv);
  return skyforge::run_main<std::invalid_argument>("skyforge_eval", [&] { return run(o); });
}
