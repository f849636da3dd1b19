// The paper's test protocol, for any controller (a trained policy or the PID baseline):
// `trials` episodes from the fixed stationary start (task.fixed_start), each with its own
// seeded random waypoint(s), in single-waypoint mode (1) or multi-waypoint mode (default 6),
// under a condition set (measurement noise on/off, fixed or variable mass, wind on/off). Trial k
// draws everything from derive_seed(seed, k), so two controllers evaluated with one seed fly
// exactly the same trials. Pure: no files (see write_report), no clock, no threads.
//
// Metrics as the paper's tables: average cumulative reward and its std, average positional
// error and precision (its std), success ratio; plus time to reach each waypoint, control
// effort (integral of the squared normalised action, s), the count of each failure kind, and
// how the flight looked: peak tilt and speed, the share of steps with an action at its bound.
// The positional error of a trial is the settled error at its last waypoint (the mean
// distance over the hold that the arrival criterion asks for: env.task.dwell_time) when it
// succeeded, else the distance at the end; the crossing error is the distance when that hold
// began (with dwell_time 0, the paper's criterion, the two are the same number).
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "skyforge/actor/policy.h"
#include "skyforge/config/config.pb.h"
#include "skyforge/sim/env.h"
#include "skyforge/sim/pid.h"

namespace skyforge::learner {

// What the evaluator flies. act() maps n raw observations (obs_dim each, one after another) to
// n normalised actions; reset(i) is called at the start of trial slot i.
class Controller {
 public:
  virtual ~Controller() = default;
  virtual std::string name() const = 0;
  virtual void reset(std::size_t slot) = 0;
  virtual void act(std::span<const float> obs, std::size_t n, std::span<const std::size_t> slots,
                   std::span<float> actions) = 0;
  // Whether the actions are a learned policy's: under env.residual_base they are corrections
  // to the base PID's. Every other controller flies without_residual(cfg).
  virtual bool learned() const { return false; }
};

class PolicyController final : public Controller {
 public:
  PolicyController(actor::Policy policy, std::string name) : policy_(std::move(policy)), name_(std::move(name)) {}
  std::string name() const override { return name_; }
  bool learned() const override { return true; }
  void reset(std::size_t) override {}
  void act(std::span<const float> obs, std::size_t n, std::span<const std::size_t>, std::span<float> actions) override {
    policy_.act(obs, n, actions);
  }

 private:
  actor::Policy policy_;
  std::string name_;
};

// One cascaded PID per trial slot, with the given gains: cfg.pid() (tuned for the nominal, dry
// mass) or cfg.pid_payload() (tuned for the payload range).
class PidBaseline final : public Controller {
 public:
  PidBaseline(const config::Experiment& cfg, const config::Pid& pid, std::size_t slots);
  std::string name() const override { return name_; }
  void reset(std::size_t slot) override { pids_[slot].reset(); }
  void act(std::span<const float> obs, std::size_t n, std::span<const std::size_t> slots,
           std::span<float> actions) override;

 private:
  sim::EnvModel model_;
  std::vector<sim::PidController> pids_;
  int obs_dim_;
  std::string name_;
};

struct Conditions {
  bool noise = false;
  bool variable_mass = false;
  bool wind = false;
};

struct EvalSpec {
  int trials = 100;
  // >= 0: fly that curriculum stage of the config as it is (its waypoint count and conditions;
  // test mode: fixed stationary start), as the trainers' periodic evaluations do; the two
  // fields below are then ignored.
  int stage = -1;
  int waypoints = 1;  // 1: single-waypoint mode; more: multi-waypoint mode
  Conditions conditions;
  std::uint64_t seed = 900;
  int keep_trajectories = 3;  // full trajectories of the first trials
};

struct TrialResult {
  int trial = 0;
  sim::EpisodeEnd end = sim::EpisodeEnd::kNone;
  double episode_return = 0.0;
  double final_error = 0.0;     // m: settled error at the last waypoint (success) or final distance
  double crossing_error = 0.0;  // m: distance when the last hold began (success) or final distance
  sim::Vec3 final_position = sim::Vec3::Zero(), target = sim::Vec3::Zero();
  std::size_t waypoints_reached = 0, waypoints = 0;
  double time = 0.0;    // s
  double effort = 0.0;  // integral of |a|^2 dt over the trial, s
  double mass_start = 0.0, mass_end = 0.0;
  std::vector<double> waypoint_times;  // s, when each reached waypoint was reached
  std::vector<double> settled_errors;  // m, of each reached waypoint
  double peak_tilt = 0.0;              // rad, thrust axis from vertical
  double peak_speed = 0.0;             // m/s
  int steps = 0, saturated_steps = 0;  // steps with any action component at its bound
};

struct TrajectoryPoint {
  double t = 0.0;
  sim::Vec3 position = sim::Vec3::Zero(), velocity = sim::Vec3::Zero(), euler = sim::Vec3::Zero();
  double mass = 0.0;
  sim::Vec3 target = sim::Vec3::Zero();
  std::size_t waypoint_index = 0;
  std::array<float, sim::kActionDim> action{};
  double reward = 0.0;
  // A printing episode: the nozzle tip, the reference it tracks, whether the reference extrudes
  // and whether the bead is being laid (extruding, the tip within the standoff of its layer).
  bool print = false;
  sim::Vec3 tip = sim::Vec3::Zero(), reference = sim::Vec3::Zero();
  bool extruding = false, laying = false;
};

struct EvalSummary {
  int stage = -1;  // the evaluated stage's index in the evaluation config
  int trials = 0;
  double mean_return = 0.0, std_return = 0.0;
  double mean_error = 0.0, precision = 0.0;  // settled error and its std (the paper's precision)
  double crossing_error = 0.0;               // mean
  double mean_waypoint_error = 0.0;          // settled error over every reached waypoint
  double peak_tilt_deg = 0.0, median_peak_tilt_deg = 0.0;  // max and median over trials
  double peak_speed_mps = 0.0, median_peak_speed_mps = 0.0;
  double saturated_fraction = 0.0;           // of all steps
  double success_rate = 0.0;
  int successes = 0, crashes = 0, out_of_range = 0, time_limits = 0;
  double mean_time = 0.0;                 // s per trial
  double mean_waypoint_time = 0.0;        // s from the previous waypoint (or start), over reached ones
  double mean_first_waypoint_time = 0.0;  // s, over trials that reached their first waypoint
  double waypoint_completion = 0.0;       // reached / total waypoints
  double mean_effort = 0.0;
};

struct EvalReport {
  std::string controller;
  std::string stage_name;
  EvalSpec spec;
  EvalSummary summary;
  std::vector<TrialResult> trials;
  std::vector<std::vector<TrajectoryPoint>> trajectories;  // trials 0 .. keep_trajectories-1
};

// The experiment with one stage appended that realises `spec` (waypoint count, conditions taken
// from the curriculum's own stages: noise from the first stage with measurement noise, the
// payload and extrusion from the first with a payload, wind from the first with wind; rewards
// from the first stage with that many waypoints). Throws std::invalid_argument when a condition
// is asked for that no stage defines.
config::Experiment evaluation_config(const config::Experiment& cfg, const EvalSpec& spec, int& stage_index);

// Population statistics (std with 1/N, as the paper's tables) over the trials.
EvalSummary summarize(std::span<const TrialResult> trials);

// Seed of the trainers' periodic evaluations: trainer.eval_seed, or one derived from the
// experiment seed. skyforge_eval's default trial seed (900) is neither, so a final test flies
// trials that no in-run evaluation (and so no curriculum decision) has seen.
std::uint64_t in_run_eval_seed(const config::Experiment& cfg);

// The periodic evaluation both trainers make (skyforge_train and skyforge_learner): the test
// protocol (trainer.eval_episodes trials from in_run_eval_seed) on trainer.eval_stage, or on the
// current stage when that is -1; and on the current stage too when eval_stage is another, since
// the curriculum's evaluation gate judges the current stage. stop: trainer.stop_at_success is
// reached on the last stage while training in it.
struct InRunEvaluation {
  int stage = 0;       // the stage `result` is of
  EvalSummary result;  // what the run directory's eval.csv records
  EvalSummary gate;    // of the current stage, for CurriculumController::record_evaluation
  bool stop = false;
  std::vector<TrajectoryPoint> first_trial;  // the flight of `result`'s first trial
};
InRunEvaluation evaluate_in_run(const config::Experiment& cfg, const actor::Policy& policy, int current_stage);
// The log line of an in-run evaluation at `env_steps`.
void log_in_run_evaluation(const config::Experiment& cfg, const InRunEvaluation& e, std::uint64_t env_steps);

// The end-of-run summary both trainers print: the final evaluation `e` next to both PID
// baselines (cfg.pid(), tuned for the dry mass, and cfg.pid_payload()) flown on exactly the same
// trials (stage e.stage, trainer.eval_episodes trials from in_run_eval_seed), and the policy's
// path. Several lines, no trailing newline.
std::string final_summary(const config::Experiment& cfg, const InRunEvaluation& e, const std::string& policy_path);

// The policy's actions fly `policy` with no exploration; the convenience both trainers use for
// their periodic evaluations of stage `stage` (test mode, `trials` trials from `seed`).
EvalSummary evaluate_stage(const config::Experiment& cfg, const actor::Policy& policy, int stage, int trials,
                           std::uint64_t seed);

EvalReport run_evaluation(const config::Experiment& cfg, Controller& controller, const EvalSpec& spec);

// Writes summary.json, summary.md, trials.csv and trajectory_<trial>.csv into `dir` (created);
// throws std::runtime_error (CsvError for the CSVs) naming a file that could not be written.
// `baselines` (the PIDs flown on the same trials) are summarised in summary.json and
// summary.md too.
void write_report(const EvalReport& r, const std::string& dir, std::span<const EvalReport> baselines = {});
// summary.json: the keys of config::EvalSummaryJson (common/proto/skyforge/config/eval.proto)
// for `r`, with `baselines` under "baselines" when there are any; protobuf's JSON printer
// (pretty, strings escaped; a NaN or infinite metric is null; text that is not UTF-8 loses its
// invalid bytes).
std::string summary_json(const EvalReport& r, std::span<const EvalReport> baselines = {});
// The table row printed by skyforge_eval and used in summary.md, and the table's header (two lines).
std::string format_summary_markdown(const EvalReport& r);
std::string summary_markdown_header();

// The reward surface of `stage` over x-y at the target's height, target at the origin, for a
// vehicle at rest (no progress term): rows of (x, y, reward) on a (2 half_width / step + 1)^2 grid.
std::vector<std::array<double, 3>> reward_surface(const config::Experiment& cfg, int stage, double half_width,
                                                  double step);

}  // namespace skyforge::learner
