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

PidBaseline::PidBaseline(const config::Experiment& cfg, std::size_t slots) : model_(cfg), obs_dim_(model_.obs_dim()) {
  pids_.reserve(slots);
  for (std::size_t i = 0; i < slots; ++i) pids_.emplace_back(cfg.pid(), model_);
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

}  // namespace

config::Experiment evaluation_config(const config::Experiment& cfg, const EvalSpec& spec, int& stage_index) {
  if (spec.trials < 1) throw std::invalid_argument("evaluation needs at least one trial");
  if (spec.waypoints < 1 || spec.waypoints > 64) throw std::invalid_argument("waypoints must be in [1, 64]");
  const auto& cur = cfg.curriculum();
  if (cur.stage_size() == 0) throw std::invalid_argument("the config has no curriculum stages");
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
  std::vector<double> wp_times, first_times;
  std::size_t reached = 0, total = 0;
  for (const auto& t : trials) {
    s.mean_return += t.episode_return;
    s.mean_error += t.final_error;
    s.mean_time += t.time;
    s.mean_effort += t.effort;
    s.successes += t.end == sim::EpisodeEnd::kSuccess;
    s.crashes += t.end == sim::EpisodeEnd::kCrash;
    s.out_of_range += t.end == sim::EpisodeEnd::kOutOfRange;
    s.time_limits += t.end == sim::EpisodeEnd::kTimeLimit;
    reached += t.waypoints_reached;
    total += t.waypoints;
    double prev = 0.0;
    for (std::size_t i = 0; i < t.waypoint_times.size(); ++i) {
      wp_times.push_back(t.waypoint_times[i] - prev);
      prev = t.waypoint_times[i];
      if (i == 0) first_times.push_back(t.waypoint_times[0]);
    }
  }
  s.mean_return /= k;
  s.mean_error /= k;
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
  s.waypoint_completion = total > 0 ? static_cast<double>(reached) / static_cast<double>(total) : 0.0;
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
      for (float x : a) {
        const double c = std::clamp(static_cast<double>(x), -1.0, 1.0);
        t.effort += c * c * dt;
      }
      if (res.waypoint_reached) t.waypoint_times.push_back(s.time);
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
        t.final_error = res.distance;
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
  return r;
}

namespace {

std::string json_escape(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '"' || c == '\\') o += '\\';
    o += c;
  }
  return o;
}

}  // namespace

std::string format_summary_markdown(const EvalReport& r) {
  const auto& s = r.summary;
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "| %s | %s | %d | %.1f | %.1f | %.4f | %.4f | %.0f %% | %d | %.2f | %.2f | %.2f |", r.controller.c_str(),
                r.stage_name.c_str(), s.trials, s.mean_return, s.std_return, s.mean_error, s.precision,
                100 * s.success_rate, s.crashes, s.mean_first_waypoint_time, s.mean_waypoint_time, s.mean_effort);
  return buf;
}

void write_report(const EvalReport& r, const std::string& dir) {
  namespace fs = std::filesystem;
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw std::runtime_error("cannot create " + dir + ": " + ec.message());
  const auto& s = r.summary;
  const auto& c = r.spec.conditions;
  {
    std::ofstream j(fs::path(dir) / "summary.json");
    j.precision(10);
    j << "{\n"
      << "  \"controller\": \"" << json_escape(r.controller) << "\",\n"
      << "  \"stage\": \"" << json_escape(r.stage_name) << "\",\n"
      << "  \"mode\": \"" << (r.spec.waypoints == 1 ? "single" : "multi") << "\",\n"
      << "  \"waypoints\": " << r.spec.waypoints << ",\n"
      << "  \"noise\": " << (c.noise ? "true" : "false") << ",\n"
      << "  \"variable_mass\": " << (c.variable_mass ? "true" : "false") << ",\n"
      << "  \"wind\": " << (c.wind ? "true" : "false") << ",\n"
      << "  \"trials\": " << s.trials << ",\n"
      << "  \"seed\": " << r.spec.seed << ",\n"
      << "  \"mean_return\": " << s.mean_return << ",\n"
      << "  \"std_return\": " << s.std_return << ",\n"
      << "  \"mean_error\": " << s.mean_error << ",\n"
      << "  \"precision\": " << s.precision << ",\n"
      << "  \"success_rate\": " << s.success_rate << ",\n"
      << "  \"successes\": " << s.successes << ",\n"
      << "  \"crashes\": " << s.crashes << ",\n"
      << "  \"out_of_range\": " << s.out_of_range << ",\n"
      << "  \"time_limits\": " << s.time_limits << ",\n"
      << "  \"mean_time_s\": " << s.mean_time << ",\n"
      << "  \"mean_first_waypoint_time_s\": " << s.mean_first_waypoint_time << ",\n"
      << "  \"mean_waypoint_time_s\": " << s.mean_waypoint_time << ",\n"
      << "  \"waypoint_completion\": " << s.waypoint_completion << ",\n"
      << "  \"mean_effort\": " << s.mean_effort << "\n"
      << "}\n";
    if (!j) throw std::runtime_error("cannot write summary.json in " + dir);
  }
  {
    std::ofstream m(fs::path(dir) / "summary.md");
    m << "| controller | condition | trials | avg return | std return | avg error (m) | precision (m) | success | "
         "crashes | first waypoint (s) | per waypoint (s) | effort |\n"
      << "|---|---|---|---|---|---|---|---|---|---|---|---|\n"
      << format_summary_markdown(r) << "\n";
  }
  {
    std::ofstream t(fs::path(dir) / "trials.csv");
    t.precision(9);
    t << "trial,end,success,return,final_error,final_x,final_y,final_z,target_x,target_y,target_z,waypoints_reached,"
         "waypoints,time_s,effort,mass_start,mass_end,first_waypoint_time_s,mean_waypoint_time_s\n";
    for (const auto& x : r.trials) {
      const double first = x.waypoint_times.empty() ? std::nan("") : x.waypoint_times.front();
      const double per = x.waypoint_times.empty() ? std::nan("") : x.waypoint_times.back() / static_cast<double>(x.waypoint_times.size());
      t << x.trial << ',' << sim::to_string(x.end) << ',' << (x.end == sim::EpisodeEnd::kSuccess) << ','
        << x.episode_return << ',' << x.final_error << ',' << x.final_position.x() << ',' << x.final_position.y() << ','
        << x.final_position.z() << ',' << x.target.x() << ',' << x.target.y() << ',' << x.target.z() << ','
        << x.waypoints_reached << ',' << x.waypoints << ',' << x.time << ',' << x.effort << ',' << x.mass_start << ','
        << x.mass_end << ',' << first << ',' << per << '\n';
    }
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
