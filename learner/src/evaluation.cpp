#include "skyforge/learner/evaluation.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "skyforge/common/rng.h"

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

double mean_of(const std::vector<double>& v) {
  if (v.empty()) return 0.0;
  double s = 0;
  for (double x : v) s += x;
  return s / static_cast<double>(v.size());
}

double median_of(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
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
  const double k = static_cast<double>(trials.size());
  std::vector<double> wp_times, first_times, wp_errors, tilts, speeds;
  std::size_t reached = 0, total = 0;
  long steps = 0, sat = 0;
  for (const auto& t : trials) {
    s.mean_return += t.episode_return;
    s.mean_error += t.final_error;
    s.crossing_error += t.crossing_error;
    s.mean_time += t.time;
    s.mean_effort += t.effort;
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
  s.mean_return /= k;
  s.mean_error /= k;
  s.crossing_error /= k;
  s.mean_time /= k;
  s.mean_effort /= k;
  s.success_rate = s.successes / k;
  for (const auto& t : trials) {
    s.std_return += (t.episode_return - s.mean_return) * (t.episode_return - s.mean_return);
    s.precision += (t.final_error - s.mean_error) * (t.final_error - s.mean_error);
  }
  s.std_return = std::sqrt(s.std_return / k);
  s.precision = std::sqrt(s.precision / k);
  s.mean_waypoint_time = mean_of(wp_times);
  s.mean_first_waypoint_time = mean_of(first_times);
  s.mean_waypoint_error = mean_of(wp_errors);
  s.waypoint_completion = total > 0 ? static_cast<double>(reached) / static_cast<double>(total) : 0.0;
  s.peak_tilt_deg = *std::max_element(tilts.begin(), tilts.end());
  s.median_peak_tilt_deg = median_of(tilts);
  s.peak_speed_mps = *std::max_element(speeds.begin(), speeds.end());
  s.median_peak_speed_mps = median_of(speeds);
  s.saturated_fraction = steps > 0 ? static_cast<double>(sat) / static_cast<double>(steps) : 0.0;
  return s;
}

EvalReport run_evaluation(const config::Experiment& cfg, Controller& controller, const EvalSpec& spec) {
  int stage = 0;
  const config::Experiment ecfg = evaluation_config(cfg, spec, stage);
  const sim::EnvModel model(ecfg);
  const auto n = static_cast<std::size_t>(spec.trials);
  const auto od = static_cast<std::size_t>(model.obs_dim());
  std::vector<sim::EnvState> states(n);
  std::vector<Rng> rngs;
  rngs.reserve(n);
  sim::ResetOptions opt;
  opt.test_mode = true;
  EvalReport r;
  r.controller = controller.name();
  r.stage_name = ecfg.curriculum().stage(stage).name();
  r.spec = spec;
  r.trials.resize(n);
  const auto keep = static_cast<std::size_t>(std::clamp(spec.keep_trajectories, 0, spec.trials));
  r.trajectories.resize(keep);
  std::vector<std::size_t> active;
  for (std::size_t i = 0; i < n; ++i) {
    rngs.emplace_back(derive_seed(spec.seed, i));
    model.reset(stage, opt, states[i], rngs[i]);
    controller.reset(i);
    r.trials[i].trial = static_cast<int>(i);
    r.trials[i].waypoints = states[i].cond.waypoints.size();
    r.trials[i].mass_start = states[i].mass;
    active.push_back(i);
  }
  std::vector<float> obs, act;
  const double dt = model.dt();
  const bool disc = ecfg.env().tilt_limit() == config::Env::DISC;
  while (!active.empty()) {
    obs.resize(active.size() * od);
    act.resize(active.size() * sim::kActionDim);
    for (std::size_t j = 0; j < active.size(); ++j)
      model.observe(states[active[j]], rngs[active[j]], std::span<float>(obs).subspan(j * od, od));
    controller.act(obs, active.size(), active, act);
    std::vector<std::size_t> still;
    still.reserve(active.size());
    for (std::size_t j = 0; j < active.size(); ++j) {
      const std::size_t i = active[j];
      auto& s = states[i];
      auto& t = r.trials[i];
      const std::span<const float> a(act.data() + j * sim::kActionDim, sim::kActionDim);
      const sim::StepResult res = model.step(a, s, rngs[i]);
      const auto c = model.clamp_action(a);
      for (double x : c) t.effort += x * x * dt;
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
      if (i < keep) {
        TrajectoryPoint p;
        p.t = s.time;
        p.position = s.vehicle.position;
        p.velocity = s.vehicle.velocity;
        p.euler = s.vehicle.euler;
        p.mass = s.mass;
        const std::size_t wi = std::min(s.waypoint_index, s.cond.waypoints.size() - 1);
        p.target = s.cond.waypoints[wi];
        p.waypoint_index = s.waypoint_index;
        std::copy(a.begin(), a.end(), p.action.begin());
        p.reward = res.reward;
        r.trajectories[i].push_back(p);
      }
      if (res.done()) {
        t.end = res.end;
        t.episode_return = s.episode_return;
        const bool ok = res.end == sim::EpisodeEnd::kSuccess;
        t.final_error = ok ? res.settled_error : res.distance;
        t.crossing_error = ok ? res.crossing_error : res.distance;
        t.final_position = s.vehicle.position;
        t.target = s.cond.waypoints[std::min(s.waypoint_index, s.cond.waypoints.size() - 1)];
        t.waypoints_reached = t.waypoint_times.size();
        t.time = s.time;
        t.mass_end = s.mass;
      } else {
        still.push_back(i);
      }
    }
    active.swap(still);
  }
  r.summary = summarize(r.trials);
  r.summary.stage = stage;
  return r;
}

std::uint64_t in_run_eval_seed(const config::Experiment& cfg) {
  return cfg.trainer().eval_seed() != 0 ? cfg.trainer().eval_seed() : derive_seed(cfg.seed(), 900);
}

EvalSummary evaluate_stage(const config::Experiment& cfg, const actor::Policy& policy, int stage, int trials,
                           std::uint64_t seed) {
  PolicyController c(policy, "policy");
  EvalSpec spec;
  spec.trials = trials;
  spec.stage = stage;
  spec.seed = seed;
  spec.keep_trajectories = 0;
  return run_evaluation(cfg, c, spec).summary;
}

namespace {

// JSON string literal: quotes, backslashes and control characters escaped.
std::string json_string(const std::string& in) {
  std::string o = "\"";
  for (unsigned char c : in) {
    if (c == '"' || c == '\\') {
      o += '\\';
      o += static_cast<char>(c);
    } else if (c < 0x20) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\u%04x", c);
      o += buf;
    } else {
      o += static_cast<char>(c);
    }
  }
  return o + "\"";
}

// JSON number; NaN and infinities (not JSON) become null.
std::string json_number(double v) {
  if (!std::isfinite(v)) return "null";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.10g", v);
  return buf;
}

constexpr const char* kMarkdownHeader =
    "| controller | condition | trials | avg return | std return | avg error (m) | precision (m) | success | "
    "crashes | crossing error (m) | peak tilt (deg) | peak speed (m/s) | saturated | first waypoint (s) | "
    "per waypoint (s) | effort |\n"
    "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";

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

std::string summary_json(const EvalReport& r, int indent) {
  const auto& s = r.summary;
  const auto& c = r.spec.conditions;
  const std::string pad(static_cast<std::size_t>(indent), ' ');
  std::string o = "{\n";
  bool first = true;
  auto field = [&](const char* key, const std::string& value) {
    if (!first) o += ",\n";
    first = false;
    o += pad + "  " + json_string(key) + ": " + value;
  };
  auto boolean = [](bool b) { return std::string(b ? "true" : "false"); };
  field("controller", json_string(r.controller));
  field("stage", json_string(r.stage_name));
  field("mode", json_string(r.spec.waypoints == 1 ? "single" : "multi"));
  field("waypoints", std::to_string(r.spec.waypoints));
  field("noise", boolean(c.noise));
  field("variable_mass", boolean(c.variable_mass));
  field("wind", boolean(c.wind));
  field("trials", std::to_string(s.trials));
  field("seed", std::to_string(r.spec.seed));
  field("success_rate", json_number(s.success_rate));
  field("mean_error", json_number(s.mean_error));
  field("precision", json_number(s.precision));
  field("crossing_error", json_number(s.crossing_error));
  field("mean_waypoint_error", json_number(s.mean_waypoint_error));
  field("peak_tilt_deg", json_number(s.peak_tilt_deg));
  field("median_peak_tilt_deg", json_number(s.median_peak_tilt_deg));
  field("peak_speed_mps", json_number(s.peak_speed_mps));
  field("median_peak_speed_mps", json_number(s.median_peak_speed_mps));
  field("saturated_fraction", json_number(s.saturated_fraction));
  field("crashes", std::to_string(s.crashes));
  field("mean_return", json_number(s.mean_return));
  field("std_return", json_number(s.std_return));
  field("successes", std::to_string(s.successes));
  field("out_of_range", std::to_string(s.out_of_range));
  field("time_limits", std::to_string(s.time_limits));
  field("mean_time_s", json_number(s.mean_time));
  field("mean_first_waypoint_time_s", json_number(s.mean_first_waypoint_time));
  field("mean_waypoint_time_s", json_number(s.mean_waypoint_time));
  field("waypoint_completion", json_number(s.waypoint_completion));
  field("mean_effort", json_number(s.mean_effort));
  return o + "\n" + pad + "}";
}

void write_report(const EvalReport& r, const std::string& dir, std::span<const EvalReport> baselines) {
  namespace fs = std::filesystem;
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw std::runtime_error("cannot create " + dir + ": " + ec.message());
  auto check = [&](const std::ofstream& f, const char* name) {
    if (!f) throw std::runtime_error(std::string("cannot write ") + name + " in " + dir);
  };
  {
    std::ofstream j(fs::path(dir) / "summary.json");
    std::string body = summary_json(r, 0);
    body.pop_back();  // the closing brace: baselines go inside the same object
    while (!body.empty() && (body.back() == '\n' || body.back() == ' ')) body.pop_back();
    j << body;
    if (!baselines.empty()) {
      j << ",\n  \"baselines\": [\n";
      for (std::size_t k = 0; k < baselines.size(); ++k)
        j << "    " << summary_json(baselines[k], 4) << (k + 1 < baselines.size() ? ",\n" : "\n");
      j << "  ]";
    }
    j << "\n}\n";
    j.flush();
    check(j, "summary.json");
  }
  {
    std::ofstream m(fs::path(dir) / "summary.md");
    m << kMarkdownHeader << format_summary_markdown(r) << "\n";
    for (const auto& b : baselines) m << format_summary_markdown(b) << "\n";
    m.flush();
    check(m, "summary.md");
  }
  {
    std::ofstream t(fs::path(dir) / "trials.csv");
    t.precision(9);
    t << "trial,end,success,return,final_error,crossing_error,final_x,final_y,final_z,target_x,target_y,target_z,"
         "waypoints_reached,waypoints,time_s,effort,mass_start,mass_end,first_waypoint_time_s,mean_waypoint_time_s,"
         "mean_waypoint_error,peak_tilt_deg,peak_speed_mps,saturated_fraction\n";
    for (const auto& x : r.trials) {
      const double first = x.waypoint_times.empty() ? std::nan("") : x.waypoint_times.front();
      const double per = x.waypoint_times.empty() ? std::nan("") : x.waypoint_times.back() / static_cast<double>(x.waypoint_times.size());
      const double wp_err = x.settled_errors.empty() ? std::nan("") : mean_of(x.settled_errors);
      t << x.trial << ',' << sim::to_string(x.end) << ',' << (x.end == sim::EpisodeEnd::kSuccess) << ','
        << x.episode_return << ',' << x.final_error << ',' << x.crossing_error << ',' << x.final_position.x() << ','
        << x.final_position.y() << ',' << x.final_position.z() << ',' << x.target.x() << ',' << x.target.y() << ','
        << x.target.z() << ',' << x.waypoints_reached << ',' << x.waypoints << ',' << x.time << ',' << x.effort << ','
        << x.mass_start << ',' << x.mass_end << ',' << first << ',' << per << ',' << wp_err << ','
        << x.peak_tilt * kRadToDeg << ',' << x.peak_speed << ','
        << (x.steps > 0 ? static_cast<double>(x.saturated_steps) / x.steps : 0.0) << '\n';
    }
    t.flush();
    check(t, "trials.csv");
  }
  for (std::size_t k = 0; k < r.trajectories.size(); ++k) {
    std::ofstream t(fs::path(dir) / ("trajectory_" + std::to_string(k) + ".csv"));
    t.precision(7);
    t << "t,x,y,z,vx,vy,vz,roll,pitch,yaw,mass,target_x,target_y,target_z,waypoint_index,a0,a1,a2,reward\n";
    for (const auto& p : r.trajectories[k])
      t << p.t << ',' << p.position.x() << ',' << p.position.y() << ',' << p.position.z() << ',' << p.velocity.x() << ','
        << p.velocity.y() << ',' << p.velocity.z() << ',' << p.euler.x() << ',' << p.euler.y() << ',' << p.euler.z()
        << ',' << p.mass << ',' << p.target.x() << ',' << p.target.y() << ',' << p.target.z() << ','
        << p.waypoint_index << ',' << p.action[0] << ',' << p.action[1] << ',' << p.action[2] << ',' << p.reward
        << '\n';
    t.flush();
    check(t, "a trajectory file");
  }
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
