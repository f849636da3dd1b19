// skyforge_train: single-process TD3/DDPG training on the simulator with curriculum,
// periodic evaluation, checkpoints, a metrics CSV and live progress on the terminal.
#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include <atomic>
#include <cmath>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include <google/protobuf/text_format.h>

#include "skyforge/actor/snapshot.h"
#include "skyforge/common/checkpoint.h"
#include "skyforge/common/config.h"
#include "skyforge/common/log.h"
#include "skyforge/common/process_time.h"
#include "skyforge/learner/run_recorder.h"
#include "skyforge/learner/trainer.h"

namespace {

std::atomic<bool> g_stop{false};
void on_signal(int) { g_stop = true; }

}  // namespace

using skyforge::learner::format_count;
using skyforge::learner::format_duration;

int main(int argc, char** argv) {
  CLI::App app{"skyforge_train: single-process TD3/DDPG training on the Skyforge simulator"};
  std::string config_path, run_dir, log_level = "info";
  std::vector<std::string> sets;
  std::uint64_t seed = 0, steps = 0;
  bool seed_given = false, steps_given = false, print_config = false;
  std::string evaluate_path, resume_path;
  app.add_option("-c,--config", config_path, "Experiment config (protobuf text format)");
  app.add_option("--set", sets, "Config snippet laid over the file (repeatable)");
  app.add_option("--run-dir", run_dir, "Output directory (default: trainer.run_dir or runs/<name>)");
  app.add_option("--seed", seed, "Experiment seed")->each([&](const std::string&) { seed_given = true; });
  app.add_option("--steps", steps, "Total environment steps")->each([&](const std::string&) { steps_given = true; });
  app.add_flag("--print-config", print_config, "Print the resolved config and exit");
  app.add_option("--evaluate", evaluate_path,
                 "Evaluate this policy checkpoint with the training evaluation protocol (trainer.eval_*) and exit");
  app.add_option("--resume", resume_path,
                 "Continue a run from a state checkpoint (a state_<steps>.ckpt file, or a run directory: its newest). "
                 "The run's own config is used; --config/--set/--steps may change only how long and how loudly it runs");
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error, off");
  CLI11_PARSE(app, argc, argv);

  try {
    skyforge::init_logging(log_level);
    if (seed_given) sets.push_back("seed: " + std::to_string(seed));
    if (steps_given) sets.push_back("trainer { total_steps: " + std::to_string(steps) + " }");
    // --resume: the checkpoint's config, with the overlays given now on top (config file, then
    // --set snippets), checked to change nothing the state depends on.
    skyforge::config::TrainerCheckpoint ckpt;
    std::string resume_file;
    if (!resume_path.empty()) {
      resume_file = skyforge::resolve_resume_path(resume_path, "state_");
      skyforge::read_checkpoint(resume_file, "trainer", ckpt);
      std::vector<std::string> layered{ckpt.config()};
      if (!config_path.empty()) layered.push_back(skyforge::read_file(config_path));
      layered.insert(layered.end(), sets.begin(), sets.end());
      sets = layered;
      config_path.clear();
    }
    const skyforge::config::Experiment cfg = skyforge::load_experiment(config_path, sets);
    if (!resume_file.empty()) {
      skyforge::config::Experiment saved;
      if (!google::protobuf::TextFormat::ParseFromString(ckpt.config(), &saved))
        throw skyforge::CheckpointError(resume_file + ": its config does not parse");
      skyforge::check_resume_config(saved, cfg);
    }
    if (print_config) {
      std::printf("%s", skyforge::to_text(cfg).c_str());
      return 0;
    }
    if (!evaluate_path.empty()) {
      const auto snap = skyforge::actor::load_snapshot(evaluate_path);
      skyforge::actor::check_snapshot_fits(snap, cfg, evaluate_path);
      const skyforge::actor::Policy policy = skyforge::actor::policy_from_snapshot(snap);
      const int stage = cfg.trainer().eval_stage() >= 0 ? cfg.trainer().eval_stage()
                                                        : static_cast<int>(cfg.curriculum().start_stage());
      const auto r = skyforge::learner::evaluate_stage(cfg, policy, stage, static_cast<int>(cfg.trainer().eval_episodes()),
                                                       skyforge::learner::in_run_eval_seed(cfg));
      std::printf("%s on %s, %d trials: success %.0f%%, return %.1f +- %.1f, settled error %.4f +- %.4f m "
                  "(crossing %.4f), crashes %d, peak tilt %.1f deg, peak speed %.2f m/s, mean time %.2f s\n",
                  evaluate_path.c_str(), cfg.curriculum().stage(stage).name().c_str(), r.trials, 100 * r.success_rate,
                  r.mean_return, r.std_return, r.mean_error, r.precision, r.crossing_error, r.crashes, r.peak_tilt_deg,
                  r.peak_speed_mps, r.mean_time);
      return 0;
    }
    if (run_dir.empty() && !resume_file.empty()) {  // the run the checkpoint belongs to
      const std::filesystem::path p = std::filesystem::path(resume_file).parent_path();
      run_dir = (p.filename() == "checkpoints" ? p.parent_path() : p).string();
      if (run_dir.empty()) run_dir = ".";
    }
    if (run_dir.empty()) run_dir = cfg.trainer().run_dir().empty() ? "runs/" + cfg.name() : cfg.trainer().run_dir();
    skyforge::learner::RunRecorder rec = resume_file.empty()
                                             ? skyforge::learner::RunRecorder(run_dir, cfg)
                                             : skyforge::learner::RunRecorder(run_dir, cfg, {ckpt.env_steps()});

    std::signal(SIGINT, on_signal);
    std::signal(SIGTERM, on_signal);

    skyforge::learner::Trainer trainer(cfg);
    if (!resume_file.empty()) {
      trainer.restore_checkpoint(ckpt);
      spdlog::info("resumed from {} at {} env steps, {} updates, stage {}", resume_file, ckpt.env_steps(),
                   ckpt.updates(), cfg.curriculum().stage(ckpt.stage()).name());
      if (!ckpt.has_replay()) spdlog::warn("the checkpoint holds no replay contents: the replay refills from empty");
    }
    const double wall_offset = ckpt.wall_s();
    ckpt.Clear();  // may hold the whole replay
    const auto& tc = cfg.trainer();
    spdlog::info("training {} {}-{} on {} envs ({} model, stage {}), {} steps, run dir {}",
                 cfg.agent().algorithm() == skyforge::config::Agent::TD3 ? "TD3" : "DDPG",
                 cfg.agent().actor_hidden(0), cfg.agent().actor_hidden(cfg.agent().actor_hidden_size() - 1),
                 tc.num_envs(), cfg.sim().model() == skyforge::config::Sim::ROTOR ? "rotor" : "guidance",
                 cfg.curriculum().stage(trainer.counters().stage).name(), tc.total_steps(), run_dir);

    using clock = std::chrono::steady_clock;
    const auto t0 = clock::now();
    const double cpu0 = skyforge::process_cpu_seconds();
    auto last_print = t0;
    // The next multiple of each interval after the steps done (a resumed run keeps the grid).
    const std::uint64_t steps0 = trainer.counters().env_steps;
    auto next_after = [&](std::uint64_t interval) { return interval == 0 ? 0 : (steps0 / interval + 1) * interval; };
    std::uint64_t next_metrics = next_after(tc.metrics_interval_steps()), next_eval = next_after(tc.eval_interval_steps()),
                  next_ckpt = next_after(tc.checkpoint_interval_steps()), updates_at_print = trainer.counters().updates,
                  steps_at_print = steps0;
    bool stop_success = false;
    auto wall = [&] { return wall_offset + std::chrono::duration<double>(clock::now() - t0).count(); };
    const double cpu_offset = trainer.counters().env_steps > 0 ? wall_offset : 0.0;  // a resumed run: unknown, wall
    auto cpu = [&] { return cpu_offset + skyforge::process_cpu_seconds() - cpu0; };
    auto snapshot = [&] {
      auto s = trainer.snapshot();
      s.set_wall_s(wall());
      s.set_cpu_s(cpu());
      return s;
    };
    // A policy snapshot (to fly, evaluate or export) and the full state (to resume).
    auto checkpoint = [&](const std::string& tag) {
      const auto& c = trainer.counters();
      auto state = trainer.save_checkpoint(tc.checkpoint_replay());
      state.set_wall_s(wall());
      rec.state_checkpoint(state, "trainer", "state_", c.env_steps, tc.keep_checkpoints());
      return rec.checkpoint(snapshot(), tag);
    };
    std::uint64_t last_eval_step = ~0ull;
    auto run_eval = [&] {
      const auto& c = trainer.counters();
      if (c.env_steps == last_eval_step) return;
      last_eval_step = c.env_steps;
      const int stage = tc.eval_stage() >= 0 ? tc.eval_stage() : c.stage;
      const std::uint64_t eval_seed = skyforge::learner::in_run_eval_seed(cfg);
      const auto r = trainer.evaluate(stage, static_cast<int>(tc.eval_episodes()), eval_seed);
      rec.eval(c.env_steps, r, wall());
      spdlog::info("eval @ {} steps, {}: success {:.0f}%, settled error {:.4f} +- {:.4f} m, peak tilt {:.0f} deg, "
                   "peak speed {:.1f} m/s, return {:.1f}, crashes {}",
                   format_count(static_cast<double>(c.env_steps)), cfg.curriculum().stage(stage).name(), 100 * r.success_rate,
                   r.mean_error, r.precision, r.peak_tilt_deg, r.peak_speed_mps, r.mean_return, r.crashes);
      const int last = cfg.curriculum().stage_size() - 1;
      if (tc.stop_at_success() > 0 && stage == last && c.stage == last && r.success_rate >= tc.stop_at_success())
        stop_success = true;
      // The curriculum's evaluation gate judges the current stage: evaluate it if eval_stage is another.
      const auto gate = stage == c.stage ? r : trainer.evaluate(c.stage, static_cast<int>(tc.eval_episodes()), eval_seed);
      const int before = c.stage;
      if (trainer.record_evaluation(gate))
        spdlog::info("curriculum: promoted from {} to {} after {} passing evaluations", cfg.curriculum().stage(before).name(),
                     cfg.curriculum().stage(trainer.counters().stage).name(), cfg.curriculum().promote_evals());
    };
    // Policies by wall time, for learning curves (deploy/bench_learning.sh).
    const double snap_dt = tc.snapshot_interval_s();
    auto next_multiple = [&](double t) { return (std::floor(t / snap_dt) + 1) * snap_dt; };
    double next_snapshot = snap_dt > 0 ? next_multiple(wall()) : 0;
    auto timed_snapshot = [&] {
      if (snap_dt <= 0 || wall() < next_snapshot) return;
      const double t = wall();
      next_snapshot = next_multiple(t);
      rec.checkpoint(snapshot(), "w" + std::to_string(std::llround(t * 1000)));
    };

    while (!trainer.done() && !g_stop && !stop_success) {
      trainer.iterate();
      const auto& c = trainer.counters();
      for (const auto& e : trainer.take_finished()) rec.episode(c.env_steps, e);
      if (c.env_steps >= next_metrics) {
        next_metrics += tc.metrics_interval_steps();
        rec.metrics({c.env_steps, c.episodes, c.updates, c.stage, c.recent_return, c.recent_success, c.recent_error,
                     c.last_update, c.replay_size, wall()});
      }
      if (tc.eval_interval_steps() > 0 && c.env_steps >= next_eval) {
        next_eval += tc.eval_interval_steps();
        run_eval();
      }
      if (tc.checkpoint_interval_steps() > 0 && c.env_steps >= next_ckpt) {
        next_ckpt += tc.checkpoint_interval_steps();
        checkpoint(std::to_string(c.env_steps));
      }
      timed_snapshot();
      const auto now = clock::now();
      const double since = std::chrono::duration<double>(now - last_print).count();
      if (since >= tc.progress_interval_s()) {
        const double t = wall();
        const double sps = static_cast<double>(c.env_steps - steps_at_print) / since;
        const double ups = static_cast<double>(c.updates - updates_at_print) / since;
        const double eta = static_cast<double>(tc.total_steps() - std::min(tc.total_steps(), c.env_steps)) /
                           std::max(1.0, static_cast<double>(c.env_steps - steps0) / (t - wall_offset));
        spdlog::info("step {}/{} ({:.0f}%) ep {} ret {:.1f} succ {:.0f}% err {:.3f} m stage {} | upd {} ({:.0f}/s) "
                     "{} steps/s q {:.2f} | {} ETA {}",
                     format_count(static_cast<double>(c.env_steps)), format_count(static_cast<double>(tc.total_steps())),
                     100.0 * static_cast<double>(c.env_steps) / static_cast<double>(tc.total_steps()), c.episodes,
                     c.recent_return, 100 * c.recent_success, c.recent_error, c.stage + 1, format_count(static_cast<double>(c.updates)),
                     ups, format_count(sps), c.last_update.mean_q, format_duration(t), format_duration(eta));
        last_print = now;
        steps_at_print = c.env_steps;
        updates_at_print = c.updates;
      }
      if (tc.max_wall_time_s() > 0 && wall() >= tc.max_wall_time_s()) {
        spdlog::warn("max_wall_time_s reached");
        break;
      }
    }
    if (g_stop) spdlog::warn("interrupted: writing the final checkpoint");
    run_eval();
    const std::string final_path = checkpoint("final");
    const auto& c = trainer.counters();
    spdlog::info("done: {} env steps, {} episodes, {} updates in {}; policy {}; metrics {}/metrics.csv",
                 c.env_steps, c.episodes, c.updates, format_duration(wall()), final_path, run_dir);
    return g_stop ? 130 : 0;
  } catch (const skyforge::ConfigError& e) {
    std::fprintf(stderr, "skyforge_train: %s\n", e.what());
    return 2;
  } catch (const skyforge::CheckpointError& e) {
    std::fprintf(stderr, "skyforge_train: cannot resume: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "skyforge_train: error: %s\n", e.what());
    return 1;
  }
}
