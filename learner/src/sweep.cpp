#include "skyforge/learner/sweep.h"

#include "skyforge/common/config.h"
#include "skyforge/common/json_text.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <numbers>
#include <sstream>
#include <stdexcept>

#include "skyforge/common/csv.h"
#include "skyforge/common/rng.h"
#include "skyforge/common/stats.h"

namespace skyforge::learner {
namespace {

void fix(config::Range* r, double v) {
  r->set_lo(v);
  r->set_hi(v);
}

bool within(const config::Range& r, double v) { return v >= r.lo() - 1e-9 && v <= r.hi() + 1e-9; }

bool has_noise(const config::Stage& s) {
  return s.noise_accel() > 0 || s.noise_position() > 0 || s.noise_velocity() > 0 || s.noise_attitude() > 0;
}

// The noise a point's scale multiplies: the first training stage with noise, else C4's levels.
std::array<double, 4> reference_noise(const config::Experiment& cfg) {
  for (const auto& s : cfg.curriculum().stage())
    if (has_noise(s)) return {s.noise_accel(), s.noise_position(), s.noise_velocity(), s.noise_attitude()};
  return {0.2, 0.01, 0.02, 0.005};
}

double trained_wind(const config::Experiment& cfg) {
  double w = 0.0;
  for (const auto& s : cfg.curriculum().stage()) w = std::max(w, s.wind().steady_speed().hi());
  return w;
}

bool trained_noise(const config::Experiment& cfg) {
  return std::any_of(cfg.curriculum().stage().begin(), cfg.curriculum().stage().end(), has_noise);
}

struct Axis {
  const char* name;
  const char* unit;
  std::vector<double> values;
};

std::vector<Axis> axes_for(const config::Experiment& cfg) {
  const config::Plant base = nominal_plant(cfg);
  auto with_base = [](std::vector<double> v, double b) {
    v.push_back(b);
    std::sort(v.begin(), v.end());
    v.erase(std::unique(v.begin(), v.end(), [](double a, double c) { return std::abs(a - c) < 1e-9; }), v.end());
    return v;
  };
  const double pi = std::numbers::pi;
  std::vector<Axis> out;
  if (cfg.sim().model() == config::Sim::ROTOR) {
    out.push_back({"attitude_response", "s", with_base({0.03, 0.05, 0.07, 0.1, 0.2, 0.25, 0.3}, base.attitude_response().lo())});
    out.push_back({"motor_time_constant", "s", with_base({0.01, 0.015, 0.045, 0.06, 0.08}, base.motor_time_constant().lo())});
  }
  out.push_back({"command_latency", "periods", {0, 1, 2}});
  out.push_back({"mass", "x dry", {0.8, 0.85, 1.0, 1.15, 1.3, 1.45, 1.6}});
  out.push_back({"thrust_coeff", "x model", {0.8, 0.85, 1.0, 1.15, 1.2}});
  out.push_back({"wind", "m/s", {0, 1, 2, 3}});
  out.push_back({"noise", "x training", {0, 0.5, 1, 1.5, 2}});
  out.push_back({"initial_yaw", "rad", {-pi, -pi / 2, 0, pi / 2, pi}});
  return out;
}

bool point_is_nominal(const config::Experiment& cfg, const std::string& axis, double v) {
  const config::Plant& pl = cfg.sim().plant();
  const config::Plant base = nominal_plant(cfg);
  auto plant_axis = [&](bool has, const config::Range& r, double b) { return has ? within(r, v) : std::abs(v - b) < 1e-9; };
  if (axis == "attitude_response") return plant_axis(pl.has_attitude_response(), pl.attitude_response(), base.attitude_response().lo());
  if (axis == "motor_time_constant")
    return plant_axis(pl.has_motor_time_constant(), pl.motor_time_constant(), base.motor_time_constant().lo());
  if (axis == "command_latency") return plant_axis(pl.has_command_latency(), pl.command_latency(), 0.0);
  if (axis == "mass") return plant_axis(pl.has_mass_scale(), pl.mass_scale(), 1.0);
  if (axis == "thrust_coeff") return plant_axis(pl.has_thrust_coeff_scale(), pl.thrust_coeff_scale(), 1.0);
  if (axis == "wind") return v <= trained_wind(cfg) + 1e-9;
  if (axis == "noise") return trained_noise(cfg) ? v <= 1.0 + 1e-9 : v == 0.0;
  if (axis == "initial_yaw") return plant_axis(pl.has_initial_yaw(), pl.initial_yaw(), 0.0);
  return false;
}

}  // namespace

const std::vector<std::string>& sweep_axes() {
  static const std::vector<std::string> kAxes = {"attitude_response", "motor_time_constant", "command_latency", "mass",
                                                 "thrust_coeff",      "wind",                "noise",           "initial_yaw"};
  return kAxes;
}

std::vector<SweepPoint> sweep_points(const config::Experiment& cfg, const std::vector<std::string>& axes) {
  for (const auto& a : axes)
    if (std::find(sweep_axes().begin(), sweep_axes().end(), a) == sweep_axes().end())
      throw std::invalid_argument("unknown sweep axis '" + a + "' (known: attitude_response, motor_time_constant, "
                                  "command_latency, mass, thrust_coeff, wind, noise, initial_yaw)");
  std::vector<SweepPoint> out;
  for (const Axis& a : axes_for(cfg)) {
    if (!axes.empty() && std::find(axes.begin(), axes.end(), a.name) == axes.end()) continue;
    for (double v : a.values) out.push_back({a.name, a.unit, v, point_is_nominal(cfg, a.name, v)});
  }
  if (out.empty()) throw std::invalid_argument("no sweep points: the axes asked for do not apply to this vehicle model");
  return out;
}

config::Experiment sweep_config(const config::Experiment& cfg, const SweepPoint& p, int& stage) {
  EvalSpec spec;
  spec.waypoints = 1;
  config::Experiment out = evaluation_config(cfg, spec, stage);
  config::Plant pl = nominal_plant(cfg);
  const std::string& a = p.axis;
  if (a == "attitude_response") fix(pl.mutable_attitude_response(), p.value);
  else if (a == "motor_time_constant") fix(pl.mutable_motor_time_constant(), p.value);
  else if (a == "command_latency") fix(pl.mutable_command_latency(), p.value);
  else if (a == "mass") fix(pl.mutable_mass_scale(), p.value);
  else if (a == "thrust_coeff") fix(pl.mutable_thrust_coeff_scale(), p.value);
  else if (a == "initial_yaw") fix(pl.mutable_initial_yaw(), p.value);
  *out.mutable_sim()->mutable_plant() = pl;
  config::Stage* st = out.mutable_curriculum()->mutable_stage(stage);
  st->set_name("SWEEP_" + a);
  if (a == "wind" && p.value > 0) {
    config::Wind* w = st->mutable_wind();
    fix(w->mutable_steady_speed(), p.value);
    w->set_gust_std(0.35 * p.value);
    w->set_gust_time_constant(1.0);
    w->set_gust_vertical_fraction(0.3);
  }
  if (a == "noise" && p.value > 0) {
    const auto n = reference_noise(cfg);
    st->set_noise_accel(p.value * n[0]);
    st->set_noise_position(p.value * n[1]);
    st->set_noise_velocity(p.value * n[2]);
    st->set_noise_attitude(p.value * n[3]);
  }
  return out;
}

HoverSwing hover_swing(const config::Experiment& point_cfg, int stage, Controller& controller, int trials,
                       std::uint64_t seed) {
  HoverSwing out;
  if (trials <= 0) return out;
  config::Experiment hc = controller.learned() ? point_cfg : without_residual(point_cfg);
  config::Task* task = hc.mutable_env()->mutable_task();
  task->set_time_limit_per_waypoint(kHoverTime);
  task->set_dwell_time(2.0 * kHoverTime);  // never arrives: the whole episode is the hold
  const sim::EnvModel model(hc);
  const auto& f = task->fixed_start();
  const sim::Vec3 start(f.x(), f.y(), f.z());
  std::vector<float> obs(static_cast<std::size_t>(model.obs_dim()));
  std::vector<float> action(sim::kActionDim);
  const std::size_t slot[1] = {0};
  std::vector<double> swings;
  for (int k = 0; k < trials; ++k) {
    // Streams of their own: the hover trials are not the reaching trials' first steps.
    Rng rng(derive_seed(seed ^ 0x686f766572ULL, static_cast<std::uint64_t>(k)));
    sim::ResetOptions opt;
    opt.test_mode = true;
    opt.start = start;
    opt.waypoints = {start};
    sim::EnvState s;
    model.reset(stage, opt, s, rng);
    controller.reset(0);
    double lo[2] = {0, 0}, hi[2] = {0, 0};
    bool seen = false;
    while (s.end == sim::EpisodeEnd::kNone) {
      model.observe(s, rng, obs);
      controller.act(obs, 1, slot, action);
      model.step(action, s, rng);
      if (s.end != sim::EpisodeEnd::kNone && s.end != sim::EpisodeEnd::kTimeLimit) break;
      if (s.time < kHoverTime - kHoverWindow - 1e-9) continue;
      const sim::Vec3 z = s.vehicle.attitude * sim::Vec3::UnitZ();
      const double tilt[2] = {std::asin(std::clamp(z.x(), -1.0, 1.0)), std::asin(std::clamp(z.y(), -1.0, 1.0))};
      for (int i = 0; i < 2; ++i) {
        lo[i] = seen ? std::min(lo[i], tilt[i]) : tilt[i];
        hi[i] = seen ? std::max(hi[i], tilt[i]) : tilt[i];
      }
      seen = true;
    }
    // A hover that crashed or left the range has no swing to speak of: count it as the whole
    // envelope, so that it cannot look calm.
    const bool held = seen && (s.end == sim::EpisodeEnd::kNone || s.end == sim::EpisodeEnd::kTimeLimit);
    swings.push_back(held ? std::max(hi[0] - lo[0], hi[1] - lo[1]) * 180.0 / std::numbers::pi : 180.0);
  }
  out.max_deg = *std::max_element(swings.begin(), swings.end());
  out.median_deg = stats::median(swings);
  return out;
}

std::vector<SweepRow> run_sweep(const config::Experiment& cfg, const std::vector<SweepPoint>& points,
                                const std::vector<ControllerFactory>& controllers, int trials, std::uint64_t seed,
                                int hover_trials) {
  std::vector<SweepRow> rows;
  for (const SweepPoint& p : points) {
    int stage = 0;
    const config::Experiment pc = sweep_config(cfg, p, stage);
    EvalSpec spec;
    spec.trials = trials;
    spec.stage = stage;
    spec.seed = seed;
    spec.keep_trajectories = 0;
    for (const auto& make : controllers) {
      const std::unique_ptr<Controller> c = make(pc);
      const EvalReport r = run_evaluation(pc, *c, spec);
      rows.push_back({p, c->name(), r.summary, hover_swing(pc, stage, *c, hover_trials, seed)});
    }
  }
  return rows;
}

namespace {

std::string json_string(const std::string& s) {
  std::string o;
  append_json_string(o, s);
  return o;
}

std::string json_num(double v) {
  if (!std::isfinite(v)) return "null";
  char b[32];
  std::snprintf(b, sizeof b, "%.10g", v);
  return b;
}

std::string fmt(const char* f, double v) {
  char b[48];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

}  // namespace

std::string sweep_markdown(const std::vector<SweepRow>& rows) {
  std::vector<std::string> controllers;
  for (const auto& r : rows)
    if (std::find(controllers.begin(), controllers.end(), r.controller) == controllers.end())
      controllers.push_back(r.controller);
  std::ostringstream o;
  std::string axis;
  for (std::size_t i = 0; i < rows.size();) {
    const SweepPoint& p = rows[i].point;
    if (p.axis != axis) {
      axis = p.axis;
      o << "\n**" << axis << "** (" << p.unit << ")\n\n| value | range |";
      for (const auto& c : controllers)
        o << " " << c << ": success, settled error (mm), peak speed (m/s), hover swing (deg) |";
      o << "\n|---|---|";
      for (std::size_t k = 0; k < controllers.size(); ++k) o << "---|";
      o << "\n";
    }
    o << "| " << fmt("%g", p.value) << " | " << (p.nominal ? "nominal" : "extreme") << " |";
    std::size_t j = i;
    for (const auto& c : controllers) {
      if (j < rows.size() && rows[j].point.axis == p.axis && rows[j].point.value == p.value && rows[j].controller == c) {
        const EvalSummary& s = rows[j].summary;
        o << " " << fmt("%.0f %%", 100 * s.success_rate) << ", " << fmt("%.1f", 1000 * s.mean_error) << ", "
          << fmt("%.2f", s.peak_speed_mps) << ", " << fmt("%.2f", rows[j].hover.max_deg) << " |";
        ++j;
      } else {
        o << " - |";
      }
    }
    o << "\n";
    i = std::max(j, i + 1);
  }
  // Per controller: the worst point of each kind.
  o << "\n| controller | nominal: lowest success | nominal: largest settled error (mm) | extremes: lowest success | "
       "largest peak speed (m/s) | largest hover tilt swing (deg, nominal) |\n|---|---|---|---|---|---|\n";
  for (const auto& c : controllers) {
    double nom_s = 1, nom_e = 0, ext_s = 1, speed = 0, hover = 0;
    for (const auto& r : rows) {
      if (r.controller != c) continue;
      if (r.point.nominal) {
        nom_s = std::min(nom_s, r.summary.success_rate);
        nom_e = std::max(nom_e, r.summary.mean_error);
      } else {
        ext_s = std::min(ext_s, r.summary.success_rate);
      }
      speed = std::max(speed, r.summary.peak_speed_mps);
      if (r.point.nominal) hover = std::max(hover, r.hover.max_deg);
    }
    o << "| " << c << " | " << fmt("%.0f %%", 100 * nom_s) << " | " << fmt("%.1f", 1000 * nom_e) << " | "
      << fmt("%.0f %%", 100 * ext_s) << " | " << fmt("%.2f", speed) << " | " << fmt("%.2f", hover) << " |\n";
  }
  return o.str();
}

// GCC 12 reports a false -Wrestrict in std::string's append inlined into CsvWriter::row here
// (GCC bug 105329); the code is plain appends.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wrestrict"
#endif
void write_sweep(const std::vector<SweepRow>& rows, const std::string& dir, int trials, std::uint64_t seed) {
  namespace fs = std::filesystem;
  fs::create_directories(dir);
  {
    CsvWriter f((fs::path(dir) / "sweep.csv").string(),
                {"axis", "value", "unit", "nominal", "controller", "trials", "success_rate", "mean_error", "precision",
                 "crashes", "peak_speed_mps", "peak_tilt_deg", "saturated_fraction", "mean_waypoint_time_s",
                 "hover_tilt_p2p_deg", "median_hover_tilt_p2p_deg"});
    for (const auto& r : rows) {
      const EvalSummary& s = r.summary;
      f.row(r.point.axis.c_str(), r.point.value, r.point.unit.c_str(), r.point.nominal ? 1 : 0, r.controller.c_str(), s.trials, s.success_rate,
            s.mean_error, s.precision, s.crashes, s.peak_speed_mps, s.peak_tilt_deg, s.saturated_fraction,
            s.mean_waypoint_time, r.hover.max_deg, r.hover.median_deg);
    }
    f.close();
  }
  auto write = [&](const char* name, const std::string& text) {
    const fs::path path = fs::path(dir) / name;
    std::ofstream f(path);
    f << text;
    f.close();
    if (!f) throw std::runtime_error("cannot write " + path.string());
  };
  std::ostringstream md;
  md << "# Robustness sweep (" << trials << " trials per point, trial seed " << seed << ")\n" << sweep_markdown(rows);
  write("sweep.md", md.str());
  std::ostringstream j;
  j << "{\"trials\": " << trials << ", \"seed\": " << json_string(std::to_string(seed)) << ", \"rows\": [";
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const auto& r = rows[i];
    const EvalSummary& s = r.summary;
    j << (i ? ",\n  " : "\n  ") << "{\"axis\": " << json_string(r.point.axis) << ", \"value\": " << json_num(r.point.value)
      << ", \"unit\": " << json_string(r.point.unit) << ", \"nominal\": " << (r.point.nominal ? "true" : "false")
      << ", \"controller\": " << json_string(r.controller) << ", \"success_rate\": " << json_num(s.success_rate)
      << ", \"mean_error\": " << json_num(s.mean_error) << ", \"crashes\": " << s.crashes
      << ", \"peak_speed_mps\": " << json_num(s.peak_speed_mps) << ", \"peak_tilt_deg\": " << json_num(s.peak_tilt_deg)
      << ", \"saturated_fraction\": " << json_num(s.saturated_fraction)
      << ", \"hover_tilt_p2p_deg\": " << json_num(r.hover.max_deg)
      << ", \"median_hover_tilt_p2p_deg\": " << json_num(r.hover.median_deg) << "}";
  }
  j << "\n]}\n";
  write("sweep.json", j.str());
}
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif

}  // namespace skyforge::learner
