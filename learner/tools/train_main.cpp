// skyforge_train: single-process TD3/DDPG training on the simulator with curriculum,
// periodic evaluation, checkpoints, a metrics CSV and live progress on the terminal. The
// cadence (what is due when) is learner::Cadence, shared with skyforge_learner.
#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include <cstdio>
#include <filesystem>

#include <google/protobuf/text_format.h>

#include "skyforge/actor/snapshot.h"
#include "skyforge/common/checkpoint.h"
#include "skyforge/common/config.h"
#include "skyforge/common/log.h"
#include "skyforge/common/process.h"
#include "skyforge/common/process_time.h"
#include "skyforge/learner/cadence.h"
#include "skyforge/learner/run_dir.h"
#include "skyforge/learner/run_recorder.h"
#include "skyforge/learner/trainer.h"

namespace skyforge::learner {
namespace {

struct TrainOptions {
  std::string config_path, run_dir, log_level = "info", evaluate_path, resume_path;
  std::vector<std::string> sets;
  std::uint64_t seed = 0, steps = 0;
  bool seed_given = false, steps_given = false, print_config = false, overwrite = false;
};

void add_options(CLI::App& app, TrainOptions& o) {
  app.add_option("-c,--config", o.config_path, "Experiment config (protobuf text format)");
  app.add_option("--set", o.sets, "Config snippet laid over the file (repeatable)");
  app.add_option("--run-dir", o.run_dir,
                 "Output directory; one that already holds a run is refused unless --resume or --overwrite "
                 "(default: trainer.run_dir, else a fresh runs/<name>/<UTC time> with runs/<name>/latest pointing at it)");
  app.add_flag("--overwrite", o.overwrite, "Replace the run that --run-dir already holds (its CSVs, checkpoints/, ...)");
  app.add_option("--seed", o.seed, "Experiment seed")->each([&o](const std::string&) { o.seed_given = true; });
  app.add_option("--steps", o.steps, "Total environment steps")->each([&o](const std::string&) { o.steps_given = true; });
  app.add_flag("--print-config", o.print_config, "Print the resolved config and exit");
  app.add_option("--evaluate", o.evaluate_path,
                 "Evaluate this policy checkpoint with the training evaluation protocol (trainer.eval_*) and exit");
  app.add_option("--resume", o.resume_path,
                 "Continue a run from a state checkpoint (a state_<steps>.ckpt file, or a run directory: its newest; "
                 "runs/<name> means runs/<name>/latest). "
                 "The run's own config is used; --config/--set/--steps may change only how long and how loudly it runs");
  app.add_option("--log-level", o.log_level, "trace, debug, info, warn, error, off");
}

// The experiment to run: the config file and --set snippets, or on --resume the checkpoint's
// config with those overlays on top, checked to change nothing the state depends on.
struct Setup {
  config::Experiment cfg;
  config::TrainerCheckpoint ckpt;  // --resume: the state to continue from
  std::string resume_file;
  std::string run_dir;     // empty: a fresh directory under fresh_base, made when training starts
  std::string fresh_base;
  RunDirUse use = RunDirUse::kFresh;
};

Setup resolve(TrainOptions o) {
  if (o.seed_given) o.sets.push_back("seed: " + std::to_string(o.seed));
  if (o.steps_given) o.sets.push_back("trainer { total_steps: " + std::to_string(o.steps) + " }");
  Setup s;
  if (o.overwrite && !o.resume_path.empty()) throw ConfigError("--overwrite and --resume exclude each other");
  if (!o.resume_path.empty()) {
    s.resume_file = read_resume_checkpoint(resolve_run_dir(o.resume_path).string(), "state_", "trainer", s.ckpt);
    std::vector<std::string> layered{s.ckpt.config()};
    if (!o.config_path.empty()) layered.push_back(read_file(o.config_path));
    layered.insert(layered.end(), o.sets.begin(), o.sets.end());
    o.sets = layered;
    o.config_path.clear();
  }
  s.cfg = load_experiment(o.config_path, o.sets);
  if (!s.resume_file.empty()) {
    config::Experiment saved;
    if (!google::protobuf::TextFormat::ParseFromString(s.ckpt.config(), &saved))
      throw CheckpointError(s.resume_file + ": its config does not parse");
    check_resume_config(saved, s.cfg);
  }
  s.run_dir = o.run_dir;
  if (s.run_dir.empty() && !s.resume_file.empty()) {  // the run the checkpoint belongs to
    const std::filesystem::path p = std::filesystem::path(s.resume_file).parent_path();
    s.run_dir = (p.filename() == "checkpoints" ? p.parent_path() : p).string();
    if (s.run_dir.empty()) s.run_dir = ".";
  }
  if (s.run_dir.empty()) s.run_dir = s.cfg.trainer().run_dir();
  if (s.run_dir.empty()) s.fresh_base = "runs/" + s.cfg.name();
  s.use = !s.resume_file.empty() ? RunDirUse::kResume : o.overwrite ? RunDirUse::kOverwrite : RunDirUse::kFresh;
  return s;
}

// --evaluate: the training evaluation protocol on a policy file.
int evaluate_only(const config::Experiment& cfg, const std::string& path) {
  const auto snap = actor::load_snapshot(path);
  actor::check_snapshot_fits(snap, cfg, path);
  const actor::Policy policy = actor::policy_from_snapshot(snap);
  const int stage = cfg.trainer().eval_stage() >= 0 ? cfg.trainer().eval_stage()
                                                    : static_cast<int>(cfg.curriculum().start_stage());
  const auto r = evaluate_stage(cfg, policy, stage, static_cast<int>(cfg.trainer().eval_episodes()), in_run_eval_seed(cfg));
  std::printf("%s on %s, %d trials: success %.0f%%, return %.1f +- %.1f, settled error %.4f +- %.4f m "
              "(crossing %.4f), crashes %d, peak tilt %.1f deg, peak speed %.2f m/s, mean time %.2f s\n",
              path.c_str(), cfg.curriculum().stage(stage).name().c_str(), r.trials, 100 * r.success_rate, r.mean_return,
              r.std_return, r.mean_error, r.precision, r.crossing_error, r.crashes, r.peak_tilt_deg, r.peak_speed_mps,
              r.mean_time);
  return kExitOk;
}

// One training run: the trainer, its run directory, and the cadence that drives them.
class TrainRun {
 public:
  explicit TrainRun(Setup& s);
  int run();

 private:
  double wall() const { return wall_offset_ + seconds_since(t0_); }
  double cpu() const { return cpu_offset_ + process_cpu_seconds() - cpu0_; }
  config::PolicySnapshot snapshot() const;
  std::string checkpoint(const std::string& tag);
  void run_eval();
  void on_due(const Cadence::Due& due);
  void print_progress();

  const config::Experiment cfg_;
  const config::Trainer& tc_ = cfg_.trainer();
  const std::string run_dir_;
  RunRecorder rec_;
  Trainer trainer_;
  double wall_offset_ = 0, cpu_offset_ = 0, cpu0_ = 0;
  std::chrono::steady_clock::time_point t0_;
  std::unique_ptr<Cadence> cadence_;
  std::uint64_t last_eval_step_ = ~0ull;
  InRunEvaluation last_eval_;  // the newest evaluation, for the end-of-run summary
  bool stop_success_ = false;
};

TrainRun::TrainRun(Setup& s)
    : cfg_(s.cfg),
      run_dir_(s.run_dir),
      rec_(s.resume_file.empty() ? RunRecorder(run_dir_, cfg_) : RunRecorder(run_dir_, cfg_, {s.ckpt.env_steps()})),
      trainer_(cfg_) {
  if (!s.resume_file.empty()) {
    trainer_.restore_checkpoint(s.ckpt);
    spdlog::info("resumed from {} at {} env steps, {} updates, stage {}", s.resume_file, s.ckpt.env_steps(),
                 s.ckpt.updates(), cfg_.curriculum().stage(s.ckpt.stage()).name());
    if (!s.ckpt.has_replay()) spdlog::warn("the checkpoint holds no replay contents: the replay refills from empty");
  }
  wall_offset_ = s.ckpt.wall_s();
  s.ckpt.Clear();  // may hold the whole replay
  const auto& c = trainer_.counters();
  cpu_offset_ = c.env_steps > 0 ? wall_offset_ : 0.0;  // a resumed run: its CPU time is unknown, wall stands in
  t0_ = std::chrono::steady_clock::now();
  cpu0_ = process_cpu_seconds();
  cadence_ = std::make_unique<Cadence>(tc_, c.env_steps, c.updates, wall_offset_);
  spdlog::info("training {} {}-{} on {} envs ({} model, stage {}), {} steps, run dir {}",
               cfg_.agent().algorithm() == config::Agent::TD3 ? "TD3" : "DDPG", cfg_.agent().actor_hidden(0),
               cfg_.agent().actor_hidden(cfg_.agent().actor_hidden_size() - 1), tc_.num_envs(),
               cfg_.sim().model() == config::Sim::ROTOR ? "rotor" : "guidance",
               cfg_.curriculum().stage(c.stage).name(), tc_.total_steps(), run_dir_);
}

config::PolicySnapshot TrainRun::snapshot() const {
  auto s = trainer_.snapshot();
  s.set_wall_s(wall());
  s.set_cpu_s(cpu());
  return s;
}

// A policy snapshot (to fly, evaluate or export) and the full state (to resume).
std::string TrainRun::checkpoint(const std::string& tag) {
  auto state = trainer_.save_checkpoint(tc_.checkpoint_replay());
  state.set_wall_s(wall());
  rec_.state_checkpoint(state, "trainer", "state_", trainer_.counters().env_steps, tc_.keep_checkpoints());
  return rec_.checkpoint(snapshot(), tag);
}

void TrainRun::run_eval() {
  const auto& c = trainer_.counters();
  if (c.env_steps == last_eval_step_) return;
  last_eval_step_ = c.env_steps;
  const auto& e = last_eval_ = evaluate_in_run(cfg_, trainer_.current_policy(), c.stage);
  rec_.eval(c.env_steps, e.result, wall());
  log_in_run_evaluation(cfg_, e, c.env_steps);
  stop_success_ = stop_success_ || e.stop;
  const int before = c.stage;
  if (trainer_.record_evaluation(e.gate))
    spdlog::info("curriculum: promoted from {} to {} after {} passing evaluations", cfg_.curriculum().stage(before).name(),
                 cfg_.curriculum().stage(trainer_.counters().stage).name(), cfg_.curriculum().promote_evals());
}

void TrainRun::on_due(const Cadence::Due& due) {
  const auto& c = trainer_.counters();
  if (due.metrics)
    rec_.metrics({c.env_steps, c.episodes, c.updates, c.stage, c.recent_return, c.recent_success, c.recent_error,
                  c.last_update, c.replay_size, wall()});
  if (due.eval) run_eval();
  if (due.checkpoint) checkpoint(std::to_string(c.env_steps));
  if (due.snapshot) rec_.checkpoint(snapshot(), Cadence::snapshot_tag(wall()));  // learning curves
  if (due.progress) print_progress();
}

void TrainRun::print_progress() {
  const auto& c = trainer_.counters();
  const double t = wall();
  const auto p = cadence_->progress(c.env_steps, c.updates, t);
  spdlog::info("step {}/{} ({:.0f}%) ep {} ret {:.1f} succ {:.0f}% err {:.3f} m stage {} | upd {} ({:.0f}/s) "
               "{} steps/s q {:.2f} | {} ETA {}",
               format_count(static_cast<double>(c.env_steps)), format_count(static_cast<double>(tc_.total_steps())),
               p.percent, c.episodes, c.recent_return, 100 * c.recent_success, c.recent_error, c.stage + 1,
               format_count(static_cast<double>(c.updates)), p.updates_per_s, format_count(p.steps_per_s),
               c.last_update.mean_q, format_duration(t), format_duration(p.eta_s));
}

int TrainRun::run() {
  while (!cadence_->steps_done(trainer_.counters().env_steps) && !stop_requested() && !stop_success_) {
    trainer_.iterate();
    const auto& c = trainer_.counters();
    for (const auto& e : trainer_.take_finished()) rec_.episode(c.env_steps, e);
    on_due(cadence_->poll(c.env_steps, wall()));
    if (cadence_->out_of_time(wall())) {
      spdlog::warn("max_wall_time_s reached");
      break;
    }
  }
  const bool interrupted = stop_requested();
  if (interrupted) spdlog::warn("interrupted: writing the final checkpoint");
  run_eval();
  const std::string final_path = checkpoint("final");
  rec_.close();  // a CSV row that did not reach the disk is an error (exit 1), not a silent loss
  const auto& c = trainer_.counters();
  spdlog::info("done: {} env steps, {} episodes, {} updates in {}; policy {}; metrics {}/metrics.csv", c.env_steps,
               c.episodes, c.updates, format_duration(wall()), final_path, run_dir_);
  std::printf("%s\n", final_summary(cfg_, last_eval_, final_path).c_str());
  std::fflush(stdout);
  return interrupted ? 130 : kExitOk;
}

}  // namespace
}  // namespace skyforge::learner

int main(int argc, char** argv) {
  namespace sl = skyforge::learner;
  CLI::App app{"skyforge_train: single-process TD3/DDPG training on the Skyforge simulator"};
  app.option_defaults()->always_capture_default();  // --help shows every default
  sl::TrainOptions opt;
  sl::add_options(app, opt);
  CLI11_PARSE(app, argc, argv);
  return skyforge::run_main("skyforge_train", [&] {
    skyforge::init_logging(opt.log_level);
    sl::Setup setup = sl::resolve(opt);
    if (opt.print_config) {
      std::printf("%s", skyforge::to_text(setup.cfg).c_str());
      return skyforge::kExitOk;
    }
    if (!opt.evaluate_path.empty()) return sl::evaluate_only(setup.cfg, opt.evaluate_path);
    if (setup.run_dir.empty())
      setup.run_dir = sl::fresh_run_dir(setup.fresh_base, std::time(nullptr)).string();
    else
      sl::prepare_run_dir(setup.run_dir, setup.use);
    skyforge::install_stop_signals();
    sl::TrainRun run(setup);
    return run.run();
  });
}
