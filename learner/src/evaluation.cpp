#include "skyforge/learner/evaluation.h"

#include <google/protobuf/util/json_util.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <stdexcept>

#include "skyforge/common/config.h"
#include "skyforge/common/csv.h"
#include "skyforge/sim/print_task.h"
#include "skyforge/learner/run_recorder.h"
#include "skyforge/common/rng.h"
#include "skyforge/common/stats.h"
#include "skyforge/config/eval.pb.h"

namespace skyforge::learner {

PidBaseline::PidBaseline(const config::Experiment& cfg, const config::Pid& pid, std::size_t slots)
    : model_(cfg), obs_dim_(model_.obs_dim()), name_(pid.label()) {
  pids_.reserve(slots);
  for (std::size_t i = 0; i < slots; ++i) pids_.emplace_back(pid, model_);
}

void PidBaseline::act(std::span<const float> obs, std::size_t n, std::span<const std::size_t> slots,
                      std::span<float> actions) {
  const auto od = static_cast<std::size_t>(obs_dim_);
  for (std::size_t i = 0; i < n; ++i) {
    const auto a = pids_[slots[i]].act(obs.subspan(i * od, od));
    std::copy(a.begin(), a.end(), actions.begin() + static_cast<std::ptrdiff_t>(i * sim::kActionDim));
  }
}

namespace {

bool has_noise(const config::Stage& s) {
  return s.noise_accel() > 0 || s.noise_position() > 0 || s.noise_velocity() > 0 || s.noise_attitude() > 0;
}
bool has_payload(const config::Stage& s) { return s.has_payload() && s.payload().hi() > 0; }
bool has_wind(const config::Stage& s) {
  return s.has_wind() && (s.wind().steady_speed().hi() > 0 || s.wind().gust_std() > 0 ||
                          s.wind().steady_vertical().hi() > 0 || s.wind().steady_vertical().lo() < 0);
}

template <class Pred>
const config::Stage* first_stage(const config::Curriculum& c, Pred&& p) {
  for (const auto& s : c.stage())
    if (p(s)) return &s;
  return nullptr;
}

constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;

// Whether a clamped normalised action has a component at its bound.
bool saturated(const std::array<double, sim::kActionDim>& a, bool disc) {
  constexpr double kEdge = 1.0 - 1e-3;
  if (std::abs(a[2]) >= kEdge) return true;
  if (disc) return std::hypot(a[0], a[1]) >= kEdge;
  return std::abs(a[0]) >= kEdge || std::abs(a[1]) >= kEdge;
}

}  // namespace

config::Experiment evaluation_config(const config::Experiment& cfg, const EvalSpec& spec, int& stage_index) {
  if (spec.trials < 1) throw std::invalid_argument("evaluation needs at least one trial");
  const auto& cur = cfg.curriculum();
  if (cur.stage_size() == 0) throw std::invalid_argument("the config has no curriculum stages");
  if (spec.stage >= 0) {
    if (spec.stage >= cur.stage_size())
      throw std::invalid_argument("evaluation stage " + std::to_string(spec.stage) + " does not exist (have " +
                                  std::to_string(cur.stage_size()) + ")");
    stage_index = spec.stage;
    return cfg;
  }
  if (spec.waypoints < 1 || spec.waypoints > 64) throw std::invalid_argument("waypoints must be in [1, 64]");
  const auto want = static_cast<std::uint32_t>(spec.waypoints);
  const config::Stage* base = first_stage(cur, [&](const config::Stage& s) { return s.max_waypoints() >= want; });
  if (!base) base = &cur.stage(0);
  config::Stage st;
  st.set_random_start(false);
  st.set_min_waypoints(want);
  st.set_max_waypoints(want);
  *st.mutable_reward() = base->reward();
  std::string name = spec.waypoints == 1 ? "EVAL_single" : "EVAL_multi" + std::to_string(spec.waypoints);
  if (spec.conditions.noise) {
    const config::Stage* s = first_stage(cur, has_noise);
    if (!s) throw std::invalid_argument("noise requested but no curriculum stage defines measurement noise");
    st.set_noise_accel(s->noise_accel());
    st.set_noise_position(s->noise_position());
    st.set_noise_velocity(s->noise_velocity());
    st.set_noise_attitude(s->noise_attitude());
    name += "_noise";
  }
  if (spec.conditions.variable_mass) {
    const config::Stage* s = first_stage(cur, has_payload);
    if (!s) throw std::invalid_argument("variable mass requested but no curriculum stage defines a payload");
    *st.mutable_payload() = s->payload();
    st.set_extrude_probability(s->extrude_probability());
    *st.mutable_extrude_start() = s->extrude_start();
    st.set_extrude_from_first_waypoint(s->extrude_from_first_waypoint());
    name += "_mass";
  }
  if (spec.conditions.wind) {
    const config::Stage* s = first_stage(cur, has_wind);
    if (!s) throw std::invalid_argument("wind requested but no curriculum stage defines wind");
    *st.mutable_wind() = s->wind();
    name += "_wind";
  }
  st.set_name(name);
  config::Experiment out = cfg;
  *out.mutable_curriculum()->add_stage() = st;
  stage_index = out.curriculum().stage_size() - 1;
  return out;
}

EvalSummary summarize(std::span<const TrialResult> trials) {
  EvalSummary s;
  s.trials = static_cast<int>(trials.size());
  if (trials.empty()) return s;
  std::vector<double> returns, errors, crossings, times, efforts, wp_times, first_times, wp_errors, tilts, speeds;
  std::size_t reached = 0, total = 0;
  long steps = 0, sat = 0;
  for (const auto& t : trials) {
    returns.push_back(t.episode_return);
    errors.push_back(t.final_error);
    crossings.push_back(t.crossing_error);
    times.push_back(t.time);
    efforts.push_back(t.effort);
    s.successes += t.end == sim::EpisodeEnd::kSuccess;
    s.crashes += t.end == sim::EpisodeEnd::kCrash;
    s.out_of_range += t.end == sim::EpisodeEnd::kOutOfRange;
    s.time_limits += t.end == sim::EpisodeEnd::kTimeLimit;
    reached += t.waypoints_reached;
    total += t.waypoints;
    steps += t.steps;
    sat += t.saturated_steps;
    tilts.push_back(t.peak_tilt * kRadToDeg);
    speeds.push_back(t.peak_speed);
    wp_errors.insert(wp_errors.end(), t.settled_errors.begin(), t.settled_errors.end());
    double prev = 0.0;
    for (std::size_t i = 0; i < t.waypoint_times.size(); ++i) {
      wp_times.push_back(t.waypoint_times[i] - prev);
      prev = t.waypoint_times[i];
      if (i == 0) first_times.push_back(t.waypoint_times[0]);
    }
  }
  s.mean_return = stats::mean(returns);
  s.std_return = stats::stddev(returns);
  s.mean_error = stats::mean(errors);
  s.precision = stats::stddev(errors);
  s.crossing_error = stats::mean(crossings);
  s.mean_time = stats::mean(times);
  s.mean_effort = stats::mean(efforts);
  s.success_rate = s.successes / static_cast<double>(trials.size());
  s.mean_waypoint_time = stats::mean(wp_times);
  s.mean_first_waypoint_time = stats::mean(first_times);
  s.mean_waypoint_error = stats::mean(wp_errors);
  s.waypoint_completion = total > 0 ? static_cast<double>(reached) / static_cast<double>(total) : 0.0;
  s.peak_tilt_deg = *std::max_element(tilts.begin(), tilts.end());
  s.median_peak_tilt_deg = stats::median(tilts);
  s.peak_speed_mps = *std::max_element(speeds.begin(), speeds.end());
  s.median_peak_speed_mps = stats::median(speeds);
  s.saturated_fraction = steps > 0 ? static_cast<double>(sat) / static_cast<double>(steps) : 0.0;
  return s;
}

namespace {

// One evaluation in flight: the trials' states and RNGs, the report being filled, and which
// trials are still flying.
struct TrialRollout {
  TrialRollout(const config::Experiment& cfg, Controller& controller, const EvalSpec& spec)
      : ecfg(evaluation_config(controller.learned() ? cfg : without_residual(cfg), spec, stage)),
        model(ecfg),
        disc(ecfg.env().tilt_limit() == config::Env::DISC),
        keep(static_cast<std::size_t>(std::clamp(spec.keep_trajectories, 0, spec.trials))) {
    const auto n = static_cast<std::size_t>(spec.trials);
    report.controller = controller.name();
    report.stage_name = ecfg.curriculum().stage(stage).name();
    report.spec = spec;
    report.trials.resize(n);
    report.trajectories.resize(keep);
    states.resize(n);
    rngs.reserve(n);
    sim::ResetOptions opt;
    opt.test_mode = true;
    for (std::size_t i = 0; i < n; ++i) {
      rngs.emplace_back(derive_seed(spec.seed, i));
      model.reset(stage, opt, states[i], rngs[i]);
      controller.reset(i);
      report.trials[i].trial = static_cast<int>(i);
      report.trials[i].waypoints = states[i].cond.waypoints.size();
      report.trials[i].mass_start = states[i].mass;
      active.push_back(i);
    }
  }

  // Steps trial i with action a; returns whether its episode ended.
  bool step(std::size_t i, std::span<const float> a) {
    auto& s = states[i];
    auto& t = report.trials[i];
    const auto flown = model.flown_action(a, s);  // a residual policy's correction on its base
    const sim::StepResult res = model.step(a, s, rngs[i]);
    const auto c = model.clamp_action(flown);
    for (double x : c) t.effort += x * x * model.dt();
    ++t.steps;
    t.saturated_steps += saturated(c, disc);
    const sim::Quat& q = s.vehicle.attitude;
    const double cos_tilt = std::clamp(1.0 - 2.0 * (q.x() * q.x() + q.y() * q.y()), -1.0, 1.0);
    t.peak_tilt = std::max(t.peak_tilt, std::acos(cos_tilt));
    t.peak_speed = std::max(t.peak_speed, s.vehicle.velocity.norm());
    if (res.waypoint_reached) {
      t.waypoint_times.push_back(s.time);
      t.settled_errors.push_back(res.settled_error);
    }
    if (i < keep) report.trajectories[i].push_back(point(s, flown, res.reward, ecfg.print().standoff()));
    if (res.done()) finish(t, s, res);
    return res.done();
  }

  static sim::Vec3 target(const sim::EnvState& s) {
    return s.cond.waypoints[std::min(s.waypoint_index, s.cond.waypoints.size() - 1)];
  }

  static TrajectoryPoint point(const sim::EnvState& s, std::span<const float> a, double reward, double standoff) {
    TrajectoryPoint p;
    p.t = s.time;
    p.position = s.vehicle.position;
    p.velocity = s.vehicle.velocity;
    p.euler = s.vehicle.euler;
    p.mass = s.mass;
    p.target = target(s);
    p.waypoint_index = s.waypoint_index;
    std::copy(a.begin(), a.end(), p.action.begin());
    p.reward = reward;
    if (s.print) {
      const sim::ReferenceSample r = s.print->reference.at(s.time);
      p.print = true;
      p.tip = sim::nozzle_tip(s.vehicle.position, s.vehicle.attitude, s.print->offset);
      p.reference = r.position;
      p.extruding = r.extruding;
      p.laying = r.extruding && sim::lays_bead(*s.print, r.layer, p.tip, standoff);
    }
    return p;
  }

  static void finish(TrialResult& t, const sim::EnvState& s, const sim::StepResult& res) {
    t.end = res.end;
    t.episode_return = s.episode_return;
    const bool ok = res.end == sim::EpisodeEnd::kSuccess;
    t.final_error = ok ? res.settled_error : res.distance;
    t.crossing_error = ok ? res.crossing_error : res.distance;
    t.final_position = s.vehicle.position;
    t.target = target(s);
    t.waypoints_reached = t.waypoint_times.size();
    t.time = s.time;
    t.mass_end = s.mass;
  }

  int stage = 0;
  const config::Experiment ecfg;
  const sim::EnvModel model;
  const bool disc;
  const std::size_t keep;
  EvalReport report;
  std::vector<sim::EnvState> states;
  std::vector<Rng> rngs;
  std::vector<std::size_t> active;
};

}  // namespace

EvalReport run_evaluation(const config::Experiment& cfg, Controller& controller, const EvalSpec& spec) {
  TrialRollout r(cfg, controller, spec);
  const auto od = static_cast<std::size_t>(r.model.obs_dim());
  std::vector<float> obs, act;
  while (!r.active.empty()) {
    obs.resize(r.active.size() * od);
    act.resize(r.active.size() * sim::kActionDim);
    for (std::size_t j = 0; j < r.active.size(); ++j)
      r.model.observe(r.states[r.active[j]], r.rngs[r.active[j]], std::span<float>(obs).subspan(j * od, od));
    controller.act(obs, r.active.size(), r.active, act);
    std::vector<std::size_t> still;
    still.reserve(r.active.size());
    for (std::size_t j = 0; j < r.active.size(); ++j)
      if (!r.step(r.active[j], std::span<const float>(act).subspan(j * sim::kActionDim, sim::kActionDim)))
        still.push_back(r.active[j]);
    r.active.swap(still);
  }
  r.report.summary = summarize(r.report.trials);
  r.report.summary.stage = r.stage;
  return std::move(r.report);
}

std::uint64_t in_run_eval_seed(const config::Experiment& cfg) {
  return cfg.trainer().eval_seed() != 0 ? cfg.trainer().eval_seed() : derive_seed(cfg.seed(), 900);
}

namespace {

// The test protocol on one curriculum stage of the config, as the trainers fly it.
EvalSpec stage_spec(int stage, int trials, std::uint64_t seed, int keep_trajectories) {
  EvalSpec spec;
  spec.trials = trials;
  spec.stage = stage;
  spec.seed = seed;
  spec.keep_trajectories = keep_trajectories;
  return spec;
}

}  // namespace

InRunEvaluation evaluate_in_run(const config::Experiment& cfg, const actor::Policy& policy, int current_stage) {
  const auto& tc = cfg.trainer();
  InRunEvaluation e;
  e.stage = tc.eval_stage() >= 0 ? tc.eval_stage() : current_stage;
  const std::uint64_t seed = in_run_eval_seed(cfg);
  const int trials = static_cast<int>(tc.eval_episodes());
  {
    PolicyController c(policy, "policy");
    auto report = run_evaluation(cfg, c, stage_spec(e.stage, trials, seed, 1));  // 1: the dashboard's flight
    e.result = report.summary;
    if (!report.trajectories.empty()) e.first_trial = std::move(report.trajectories.front());
  }
  e.gate = e.stage == current_stage ? e.result : evaluate_stage(cfg, policy, current_stage, trials, seed);
  const int last = cfg.curriculum().stage_size() - 1;
  e.stop = tc.stop_at_success() > 0 && e.stage == last && current_stage == last &&
           e.result.success_rate >= tc.stop_at_success();
  return e;
}

void log_in_run_evaluation(const config::Experiment& cfg, const InRunEvaluation& e, std::uint64_t env_steps) {
  const auto& r = e.result;
  spdlog::info("eval @ {} steps, {}: success {:.0f}%, settled error {:.4f} +- {:.4f} m, peak tilt {:.0f} deg, "
               "peak speed {:.1f} m/s, return {:.1f}, crashes {}",
               format_count(static_cast<double>(env_steps)), cfg.curriculum().stage(e.stage).name(),
               100 * r.success_rate, r.mean_error, r.precision, r.peak_tilt_deg, r.peak_speed_mps, r.mean_return,
               r.crashes);
}

std::string final_summary(const config::Experiment& cfg, const InRunEvaluation& e, const std::string& policy_path) {
  const EvalSpec spec = stage_spec(e.stage, e.result.trials, in_run_eval_seed(cfg), 0);
  std::vector<std::pair<std::string, EvalSummary>> rows{{"policy (" + std::string(cfg.agent().algorithm() == config::Agent::TD3 ? "TD3" : "DDPG") + ")", e.result}};
  for (const auto* gains : {&cfg.pid(), &cfg.pid_payload()}) {
    PidBaseline b(cfg, *gains, static_cast<std::size_t>(spec.trials));
    rows.emplace_back(b.name(), run_evaluation(cfg, b, spec).summary);
  }
  std::string out = fmt::format("final evaluation: {}, {} trials (seed {}), the same trials for every controller\n",
                                cfg.curriculum().stage(e.stage).name(), spec.trials, spec.seed);
  out += fmt::format("  {:<22} {:>7} {:>22} {:>7} {:>9} {:>10} {:>13}\n", "controller", "success", "settled error (m)",
                     "crashes", "peak tilt", "peak speed", "time/waypoint");
  for (const auto& [name, r] : rows)
    out += fmt::format("  {:<22} {:>6.0f}% {:>11.4f} +- {:<7.4f} {:>7} {:>5.0f} deg {:>6.2f} m/s {:>13}\n", name,
                       100 * r.success_rate, r.mean_error, r.precision, r.crashes, r.peak_tilt_deg, r.peak_speed_mps,
                       r.successes > 0 ? fmt::format("{:.2f} s", r.mean_waypoint_time) : "-");
  out += "  policy: " + policy_path;
  return out;
}

EvalSummary evaluate_stage(const config::Experiment& cfg, const actor::Policy& policy, int stage, int trials,
                           std::uint64_t seed) {
  PolicyController c(policy, "policy");
  return run_evaluation(cfg, c, stage_spec(stage, trials, seed, 0)).summary;
}

namespace {

constexpr const char* kMarkdownHeader =
    "| controller | condition | trials | avg return | std return | avg error (m) | precision (m) | success | "
    "crashes | crossing error (m) | peak tilt (deg) | peak speed (m/s) | saturated | first waypoint (s) | "
    "per waypoint (s) | effort |\n"
    "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";

// A JSON number, or null when v is not finite (JSON has neither NaN nor infinities).
google::protobuf::Value json_number(double v) {
  google::protobuf::Value out;
  if (std::isfinite(v)) out.set_number_value(v);
  else out.set_null_value(google::protobuf::NULL_VALUE);
  return out;
}

// The seed as a JSON number while a double holds it exactly, else as its decimal digits.
google::protobuf::Value json_seed(std::uint64_t seed) {
  google::protobuf::Value out;
  if (seed <= (std::uint64_t{1} << 53)) out.set_number_value(static_cast<double>(seed));
  else out.set_string_value(std::to_string(seed));
  return out;
}

config::EvalSummaryJson summary_message(const EvalReport& r) {
  const auto& s = r.summary;
  config::EvalSummaryJson j;
  j.set_controller(r.controller);
  j.set_stage(r.stage_name);
  j.set_mode(r.spec.waypoints == 1 ? "single" : "multi");
  j.set_waypoints(r.spec.waypoints);
  j.set_noise(r.spec.conditions.noise);
  j.set_variable_mass(r.spec.conditions.variable_mass);
  j.set_wind(r.spec.conditions.wind);
  j.set_trials(s.trials);
  *j.mutable_seed() = json_seed(r.spec.seed);
  *j.mutable_success_rate() = json_number(s.success_rate);
  *j.mutable_mean_error() = json_number(s.mean_error);
  *j.mutable_precision() = json_number(s.precision);
  *j.mutable_crossing_error() = json_number(s.crossing_error);
  *j.mutable_mean_waypoint_error() = json_number(s.mean_waypoint_error);
  *j.mutable_peak_tilt_deg() = json_number(s.peak_tilt_deg);
  *j.mutable_median_peak_tilt_deg() = json_number(s.median_peak_tilt_deg);
  *j.mutable_peak_speed_mps() = json_number(s.peak_speed_mps);
  *j.mutable_median_peak_speed_mps() = json_number(s.median_peak_speed_mps);
  *j.mutable_saturated_fraction() = json_number(s.saturated_fraction);
  j.set_crashes(s.crashes);
  *j.mutable_mean_return() = json_number(s.mean_return);
  *j.mutable_std_return() = json_number(s.std_return);
  j.set_successes(s.successes);
  j.set_out_of_range(s.out_of_range);
  j.set_time_limits(s.time_limits);
  *j.mutable_mean_time_s() = json_number(s.mean_time);
  *j.mutable_mean_first_waypoint_time_s() = json_number(s.mean_first_waypoint_time);
  *j.mutable_mean_waypoint_time_s() = json_number(s.mean_waypoint_time);
  *j.mutable_waypoint_completion() = json_number(s.waypoint_completion);
  *j.mutable_mean_effort() = json_number(s.mean_effort);
  return j;
}

// One file in `dir`, written whole; throws naming it when it cannot be written.
void write_text(const std::filesystem::path& path, const std::string& text) {
  std::ofstream f(path);
  f << text;
  f.close();
  if (!f) throw std::runtime_error("cannot write " + path.string());
}

void write_trials_csv(const EvalReport& r, const std::filesystem::path& path) {
  CsvWriter t(path.string(),
              {"trial", "end", "success", "return", "final_error", "crossing_error", "final_x", "final_y", "final_z",
               "target_x", "target_y", "target_z", "waypoints_reached", "waypoints", "time_s", "effort", "mass_start",
               "mass_end", "first_waypoint_time_s", "mean_waypoint_time_s", "mean_waypoint_error", "peak_tilt_deg",
               "peak_speed_mps", "saturated_fraction"});
  for (const auto& x : r.trials) {
    const bool none = x.waypoint_times.empty();
    const double first = none ? std::nan("") : x.waypoint_times.front();
    const double per = none ? std::nan("") : x.waypoint_times.back() / static_cast<double>(x.waypoint_times.size());
    const double wp_err = x.settled_errors.empty() ? std::nan("") : stats::mean(x.settled_errors);
    t.row(x.trial, sim::to_string(x.end), x.end == sim::EpisodeEnd::kSuccess, x.episode_return, x.final_error,
          x.crossing_error, x.final_position.x(), x.final_position.y(), x.final_position.z(), x.target.x(),
          x.target.y(), x.target.z(), x.waypoints_reached, x.waypoints, x.time, x.effort, x.mass_start, x.mass_end,
          first, per, wp_err, x.peak_tilt * kRadToDeg, x.peak_speed,
          x.steps > 0 ? static_cast<double>(x.saturated_steps) / x.steps : 0.0);
  }
  t.close();
}

void write_trajectory_csv(const std::vector<TrajectoryPoint>& points, const std::filesystem::path& path) {
  CsvWriter t(path.string(), {"t", "x", "y", "z", "vx", "vy", "vz", "roll", "pitch", "yaw", "mass", "target_x",
                              "target_y", "target_z", "waypoint_index", "a0", "a1", "a2", "reward"});
  for (const auto& p : points)
    t.row(p.t, p.position.x(), p.position.y(), p.position.z(), p.velocity.x(), p.velocity.y(), p.velocity.z(),
          p.euler.x(), p.euler.y(), p.euler.z(), p.mass, p.target.x(), p.target.y(), p.target.z(), p.waypoint_index,
          p.action[0], p.action[1], p.action[2], p.reward);
  t.close();
}

}  // namespace

std::string summary_markdown_header() { return kMarkdownHeader; }

std::string format_summary_markdown(const EvalReport& r) {
  const auto& s = r.summary;
  char buf[768];
  std::snprintf(buf, sizeof buf,
                "| %s | %s | %d | %.1f | %.1f | %.4f | %.4f | %.0f %% | %d | %.4f | %.1f | %.2f | %.1f %% | %.2f | %.2f | %.2f |",
                r.controller.c_str(), r.stage_name.c_str(), s.trials, s.mean_return, s.std_return, s.mean_error,
                s.precision, 100 * s.success_rate, s.crashes, s.crossing_error, s.peak_tilt_deg, s.peak_speed_mps,
                100 * s.saturated_fraction, s.mean_first_waypoint_time, s.mean_waypoint_time, s.mean_effort);
  return buf;
}

std::string summary_json(const EvalReport& r, std::span<const EvalReport> baselines) {
  config::EvalSummaryJson j = summary_message(r);
  for (const auto& b : baselines) *j.add_baselines() = summary_message(b);
  google::protobuf::util::JsonPrintOptions opt;
  opt.add_whitespace = true;
  opt.preserve_proto_field_names = true;
  std::string out;
  const auto status = google::protobuf::util::MessageToJsonString(j, &out, opt);
  if (!status.ok()) throw std::runtime_error("summary.json: " + status.ToString());
  if (out.empty() || out.back() != '\n') out += '\n';
  return out;
}

void write_report(const EvalReport& r, const std::string& dir, std::span<const EvalReport> baselines) {
  namespace fs = std::filesystem;
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw std::runtime_error("cannot create " + dir + ": " + ec.message());
  write_text(fs::path(dir) / "summary.json", summary_json(r, baselines));
  std::string md = kMarkdownHeader + format_summary_markdown(r) + "\n";
  for (const auto& b : baselines) md += format_summary_markdown(b) + "\n";
  write_text(fs::path(dir) / "summary.md", md);
  write_trials_csv(r, fs::path(dir) / "trials.csv");
  for (std::size_t k = 0; k < r.trajectories.size(); ++k)
    write_trajectory_csv(r.trajectories[k], fs::path(dir) / ("trajectory_" + std::to_string(k) + ".csv"));
}

std::vector<std::array<double, 3>> reward_surface(const config::Experiment& cfg, int stage, double half_width,
                                                  double step) {
  if (!(step > 0) || !(half_width > 0)) throw std::invalid_argument("reward surface: half width and step must be > 0");
  const sim::EnvModel model(cfg);
  if (stage < 0 || stage >= model.num_stages()) throw std::invalid_argument("reward surface: stage out of range");
  const sim::Vec3 target(0, 0, cfg.env().task().fixed_start().z());
  std::vector<std::array<double, 3>> out;
  const int k = static_cast<int>(std::floor(half_width / step + 1e-9));
  for (int i = -k; i <= k; ++i)
    for (int j = -k; j <= k; ++j) {
      const sim::Vec3 p(i * step, j * step, target.z());
      out.push_back({p.x(), p.y(), model.shaping_reward(stage, p, p, target, p)});
    }
  return out;
}

}  // namespace skyforge::learner
