#include "skyforge/sim/env.h"

#include "skyforge/common/config.h"
#include "skyforge/flight/flight_params.h"
#include "skyforge/sim/pid.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

namespace skyforge::sim {
namespace {

double sample(const config::Range& r, Rng& rng) { return r.lo() == r.hi() ? r.lo() : rng.uniform(r.lo(), r.hi()); }

double box_center(const config::Range& r) { return 0.5 * (r.lo() + r.hi()); }

}  // namespace



const char* to_string(EpisodeEnd e) {
  switch (e) {
    case EpisodeEnd::kNone: return "running";
    case EpisodeEnd::kSuccess: return "success";
    case EpisodeEnd::kCrash: return "crash";
    case EpisodeEnd::kOutOfRange: return "out_of_range";
    case EpisodeEnd::kTimeLimit: return "time_limit";
  }
  return "unknown";
}

double cross_track_distance(const Vec3& p, const Vec3& a, const Vec3& b) {
  const Vec3 ab = b - a;
  const double len2 = ab.squaredNorm();
  if (len2 < 1e-12) return (p - b).norm();
  const double t = std::clamp((p - a).dot(ab) / len2, 0.0, 1.0);
  return (p - (a + t * ab)).norm();
}

EnvModel::EnvModel(const config::Experiment& cfg)
    : cfg_(cfg),
      vehicle_(make_vehicle(cfg.sim())),
      flight_(flight_params(cfg)),
      obs_dim_(observation_dim(cfg.env())),
      dwell_steps_(std::max(1, static_cast<int>(std::ceil(cfg.env().task().dwell_time() / cfg.sim().dt() - 1e-9)))),
      settle_steps_(static_cast<int>(std::ceil(cfg.env().task().settle_time() / cfg.sim().dt() - 1e-9))) {
  const auto& dep = cfg_.env().deposition();
  const double area = std::numbers::pi * dep.nozzle_diameter() * dep.nozzle_diameter() / 4.0;
  mass_flow_ = dep.density() * area * dep.exit_speed();
  deposition_force_ = mass_flow_ * dep.exit_speed();
  if (cfg_.curriculum().stage_size() == 0) throw std::invalid_argument("curriculum: no stages");
  skyforge_fc_layout(&flight_, index_.data());

  // Built-in normaliser: zero mean except height (centre of the waypoint box); standard
  // deviations of the order of each variable's spread over the task.
  const auto& task = cfg_.env().task();
  const double half_extent = 0.5 * std::max({task.waypoint_box().x().hi() - task.waypoint_box().x().lo(),
                                             task.waypoint_box().y().hi() - task.waypoint_box().y().lo(),
                                             task.waypoint_box().z().hi() - task.waypoint_box().z().lo(), 0.2});
  std::array<double, kMaxObsDim> full_mean{}, full_std{};
  full_std.fill(0.5);  // the command history and the fine-scale error
  full_mean[kObsZ] = box_center(task.waypoint_box().z());
  for (int k = 0; k < 3; ++k) {
    full_std[kObsAx + k] = 3.0;
    full_std[kObsDx + k] = half_extent;
    full_std[kObsVx + k] = 1.5;
  }
  full_std[kObsRoll] = full_std[kObsPitch] = full_std[kObsYaw] = 0.3;
  full_mean[kObsDistZ] = -cfg_.sim().gravity();  // at hover the estimate is gravity alone
  full_std[kObsDistX] = full_std[kObsDistY] = full_std[kObsDistZ] = 1.0;
  full_std[kObsZ] = std::max(0.1, half_extent / 2);
  for (int k = 0; k < 3; ++k) {
    full_std[kObsRefVx + k] = 0.2;  // print speeds
    full_std[kObsAhead1X + k] = full_std[kObsAhead2X + k] = 0.1;
  }
  if (flight_.observe_reference) {
    // A moving reference (the printing task): the target centimetres away, the body the
    // nozzle's length above the plate.
    const auto& pr = cfg_.print();
    for (int k = 0; k < 3; ++k) full_std[kObsDx + k] = 0.1;
    full_mean[kObsZ] = pr.plate_height() - pr.nozzle_offset().z();
    full_std[kObsZ] = 0.1;
  }
  layout_.assign(static_cast<std::size_t>(obs_dim_), 0);
  for (int k = 0; k < kMaxObsDim; ++k) {
    const int at = index_[static_cast<std::size_t>(k)];
    if (at >= 0) layout_[static_cast<std::size_t>(at)] = k;
  }
  const auto& norm = cfg_.env().normalizer();
  int i = 0;
  for (int k : layout_) {
    if (norm.mean_size() == obs_dim()) {
      norm_mean_[i] = norm.mean(i);
      norm_std_[i] = norm.std(i);
    } else {
      norm_mean_[i] = full_mean[k];
      norm_std_[i] = full_std[k];
    }
    ++i;
  }
}

const config::Stage& EnvModel::stage(int i) const {
  if (i < 0 || i >= num_stages())
    throw std::out_of_range("curriculum stage " + std::to_string(i) + " does not exist (have " +
                            std::to_string(num_stages()) + ")");
  return cfg_.curriculum().stage(i);
}

std::vector<int> EnvModel::observation_layout() const { return layout_; }

std::array<double, kActionDim> EnvModel::clamp_action(std::span<const float> a) const {
  double c[kActionDim];
  skyforge_fc_clamp_action(&flight_, a.data(), c);
  return {c[0], c[1], c[2]};
}

std::array<double, 2> EnvModel::tilt_to_square(double u, double v) const {
  if (cfg_.env().tilt_limit() != config::Env::DISC) return {std::clamp(u, -1.0, 1.0), std::clamp(v, -1.0, 1.0)};
  double r = std::hypot(u, v);
  if (r > 1.0) u /= r, v /= r, r = 1.0;
  const double m = std::max(std::abs(u), std::abs(v));
  if (m <= 0.0) return {0.0, 0.0};
  return {u * r / m, v * r / m};
}

AttitudeCommand EnvModel::scale_action(std::span<const float> a, double mass) const {
  const auto c = clamp_action(a);
  AttitudeCommand cmd;
  cmd.roll = flight_.max_tilt * c[0];
  cmd.pitch = flight_.max_tilt * c[1];
  cmd.thrust = thrust_of(c[2], mass);
  return cmd;
}

AttitudeCommand EnvModel::command(std::span<const float> a, const EnvState& s) const {
  double c[4];
  skyforge_fc_command(&flight_, s.obs.data(), a.data(), s.mass, c);
  AttitudeCommand cmd;
  cmd.roll = c[0];
  cmd.pitch = c[1];
  cmd.thrust = c[3];
  cmd.yaw = s.flight.yaw_setpoint;
  return cmd;
}

double EnvModel::thrust_of(double a, double mass) const {
  return skyforge_fc_thrust_of(&flight_, a, mass > 0.0 ? mass : dry_mass());
}

double EnvModel::thrust_action(double thrust, double mass) const {
  return skyforge_fc_thrust_action(&flight_, thrust, mass > 0.0 ? mass : dry_mass());
}

std::array<float, kActionDim> EnvModel::unscale_action(const AttitudeCommand& cmd, double mass) const {
  const double tilt = flight_.max_tilt;
  const auto rp = tilt_to_square(cmd.roll / tilt, cmd.pitch / tilt);
  return {static_cast<float>(rp[0]), static_cast<float>(rp[1]), static_cast<float>(thrust_action(cmd.thrust, mass))};
}

Vec3 EnvModel::sample_in_box(const config::Box& b, Rng& rng) const {
  const double x = sample(b.x(), rng);
  const double y = sample(b.y(), rng);
  const double z = sample(b.z(), rng);
  return {x, y, z};
}

EpisodeConditions EnvModel::sample_conditions(const config::Stage& st, const ResetOptions& opt, Rng& rng) const {
  const auto& task = cfg_.env().task();
  EpisodeConditions c;
  const Vec3 fixed(task.fixed_start().x(), task.fixed_start().y(), task.fixed_start().z());
  // Always draw the same number of values whatever the overrides, so that the rest of the
  // episode's randomness does not depend on which overrides were given.
  const Vec3 random_start = sample_in_box(task.start_box(), rng);
  if (opt.start) c.start = *opt.start;
  else if (st.random_start() && !opt.test_mode) c.start = random_start;
  else c.start = fixed;

  const std::uint64_t span = st.max_waypoints() - st.min_waypoints() + 1;
  const auto n = static_cast<std::size_t>(st.min_waypoints() + rng.uniform_index(span));
  Vec3 prev = c.start;
  std::vector<Vec3> sampled;
  for (std::size_t i = 0; i < n; ++i) {
    // Rejection sampling for the minimum separation, bounded so a tiny box cannot hang us.
    Vec3 w = sample_in_box(task.waypoint_box(), rng);
    for (int tries = 0; tries < 64 && (w - prev).norm() < task.min_waypoint_separation(); ++tries)
      w = sample_in_box(task.waypoint_box(), rng);
    sampled.push_back(w);
    prev = w;
  }
  c.waypoints = opt.waypoints.empty() ? sampled : opt.waypoints;

  const double payload = sample(st.payload(), rng);
  c.payload = opt.payload ? *opt.payload : payload;
  c.extrude = rng.uniform01() < st.extrude_probability();
  const double time_limit = task.time_limit_per_waypoint() * static_cast<double>(c.waypoints.size());
  c.extrude_start_time = sample(st.extrude_start(), rng) * time_limit;

  const double speed = sample(st.wind().steady_speed(), rng);
  const double heading = rng.uniform(0.0, 2.0 * std::numbers::pi);
  const double vertical = sample(st.wind().steady_vertical(), rng);
  c.steady_wind = Vec3(speed * std::cos(heading), speed * std::sin(heading), vertical);
  // Initial velocity: drawn only when the stage asks for one, so that other stages keep
  // their random streams.
  if (st.start_speed().hi() > 0) {
    const double v = sample(st.start_speed(), rng);
    Vec3 dir(rng.normal(), rng.normal(), rng.normal());
    if (dir.norm() < 1e-9) dir = Vec3::UnitX();
    if (!opt.test_mode && !opt.start) c.start_velocity = v * dir.normalized();
  }
  return c;
}

// The plant's deviations from the model, each drawn only when sim.plant sets its range (and it
// is not a single value), in a fixed order, so that configs without them keep their streams.
PlantInstance EnvModel::sample_plant(Rng& rng) const {
  PlantInstance p;
  if (!cfg_.sim().has_plant()) return p;
  const config::Plant& pl = cfg_.sim().plant();
  if (pl.has_attitude_response()) p.attitude_p = 1.0 / sample(pl.attitude_response(), rng);
  if (pl.has_motor_time_constant()) p.motor_time_constant = sample(pl.motor_time_constant(), rng);
  if (pl.has_command_latency()) {
    const auto lo = static_cast<int>(pl.command_latency().lo()), hi = static_cast<int>(pl.command_latency().hi());
    p.command_latency = lo == hi ? lo : lo + static_cast<int>(rng.uniform_index(static_cast<std::uint64_t>(hi - lo + 1)));
  }
  if (pl.has_observation_latency()) {
    const double h = dt() / vehicle_->substeps();
    p.observation_latency = static_cast<int>(std::lround(sample(pl.observation_latency(), rng) / h));
  }
  if (pl.has_thrust_coeff_scale()) p.thrust_scale = sample(pl.thrust_coeff_scale(), rng);
  if (pl.has_torque_coeff_scale()) p.torque_scale = sample(pl.torque_coeff_scale(), rng);
  if (pl.has_inertia_scale()) p.inertia_scale = sample(pl.inertia_scale(), rng);
  if (pl.has_mass_scale()) p.mass_scale = sample(pl.mass_scale(), rng);
  if (pl.has_com_offset()) {
    const double r = sample(pl.com_offset(), rng), phi = rng.uniform(0.0, 2.0 * std::numbers::pi);
    p.com_x = r * std::cos(phi);
    p.com_y = r * std::sin(phi);
  }
  if (pl.has_yaw_torque()) p.yaw_torque = sample(pl.yaw_torque(), rng) * (rng.uniform01() < 0.5 ? -1.0 : 1.0);
  if (pl.has_initial_yaw()) p.initial_yaw = sample(pl.initial_yaw(), rng);
  return p;
}

void EnvModel::reset(int stage_index, const ResetOptions& opt, EnvState& s, Rng& rng) const {
  const config::Stage& st = stage(stage_index);
  s = EnvState{};
  s.stage = stage_index;
  s.test_mode = opt.test_mode;
  s.cond = sample_conditions(st, opt, rng);
  s.plant = sample_plant(rng);
  if (opt.print || st.print_task()) {
    // The printing task: the tip at rest on the reference's first point, level; the extruder
    // (print_step) feeds the material, the stage's extrusion is off.
    s.print = opt.print ? opt.print : training_episode(cfg_.print(), rng);
    const Vec3 first = s.print->reference.at(0.0).position;
    if (!opt.start) s.cond.start = first - s.print->offset;
    s.cond.start_velocity = Vec3::Zero();
    s.cond.waypoints = {first};
    s.cond.extrude = false;
  }
  s.payload = s.cond.payload;
  s.mass = dry_mass() + s.payload;
  s.segment_start = s.cond.start;
  s.time_limit = s.print ? s.print->reference.duration()
                         : cfg_.env().task().time_limit_per_waypoint() * static_cast<double>(s.cond.waypoints.size());
  // Gusts start from their stationary distribution.
  const double g = st.wind().gust_std();
  for (int i = 0; i < 3; ++i) s.gust[i] = g > 0 ? g * (i == 2 ? st.wind().gust_vertical_fraction() : 1.0) * rng.normal() : 0.0;
  // At rest with the rotors at the model's hover for the model's mass: a vehicle that differs
  // from the model starts to drift as it would leaving a hand.
  vehicle_->reset(s.cond.start, s.plant.initial_yaw, s.mass, s.vehicle);
  s.vehicle.velocity = s.cond.start_velocity;
  s.measured = s.vehicle;
  // The controller starts from the hover command: the history and every pending command hold it.
  skyforge_fc_reset(&flight_, &s.flight, s.mass);
  AttitudeCommand hover;
  hover.thrust = s.mass * cfg_.sim().gravity();
  hover.yaw = s.plant.initial_yaw;
  s.pending.fill(hover);
  const auto a = unscale_action(hover, s.mass);
  for (int i = 0; i < kActionDim; ++i) s.last_action[i] = a[i];
}

double EnvModel::shaping_reward(int stage_index, const Vec3& p_prev, const Vec3& p, const Vec3& target,
                                const Vec3& segment_start) const {
  const config::Reward& r = stage(stage_index).reward();
  const double d = (p - target).norm();
  const double ds = d / r.exp_scale();
  double reward = r.w_exp() * std::exp(-ds * ds) - r.w_dist() * d;
  if (r.w_fine() > 0) {
    const double df = d / r.fine_scale();
    reward += r.w_fine() * std::exp(-df * df);
  }
  if (r.w_progress() > 0) {
    // Progress towards the target; with a cruise speed, progress faster than it earns nothing.
    double progress = (p_prev - target).norm() - d;
    const double cruise = cfg_.env().cruise_speed();
    if (cruise > 0) progress = std::min(progress, cruise * vehicle_->dt());
    reward += r.w_progress() * progress;
  }
  if (r.w_deviation() > 0) reward -= r.w_deviation() * cross_track_distance(p, segment_start, target);
  return reward;
}

namespace {

// The policy's output as the smoothness cost and the observation's last action see it: each
// component clamped to [-1, 1] (NaN -> 0), before scale_action's disc mapping. Records it as the
// last action and returns its squared change since the previous step, |a - a_prev|^2.
double record_action(std::span<const float> action, EnvState& s) {
  std::array<double, kActionDim> a;
  for (int i = 0; i < kActionDim; ++i) a[i] = std::isnan(action[i]) ? 0.0 : std::clamp(static_cast<double>(action[i]), -1.0, 1.0);
  double action_rate2 = 0.0;
  for (int i = 0; i < kActionDim; ++i) action_rate2 += (a[i] - s.last_action[i]) * (a[i] - s.last_action[i]);
  s.last_action = a;
  return action_rate2;
}

// Gusts over one step of length dt: first-order Gauss-Markov per axis, discretised exactly so
// that the stationary spread stays gust_std whatever dt (the vertical axis a fraction of it).
// Draws from rng only when the stage has gusts, so calm stages keep their random streams.
void advance_gusts(const config::Wind& wind, double dt, Vec3& gust, Rng& rng) {
  const double gust_std = wind.gust_std();
  if (gust_std > 0) {
    const double ga = std::exp(-dt / wind.gust_time_constant());
    const double gb = gust_std * std::sqrt(1.0 - ga * ga);
    for (int i = 0; i < 3; ++i) gust[i] = ga * gust[i] + gb * (i == 2 ? wind.gust_vertical_fraction() : 1.0) * rng.normal();
  }
}

// How the step's end counts for learning. Terminal (nothing to bootstrap past it): a crash, out
// of range, and a success when task.success_terminates, unless the training episode held the
// last waypoint on to the time limit (task.hold_after_success). Truncated (the state still has
// value): the time limit and every other success.
void mark_terminal_or_truncated(const config::Task& task, bool test_mode, StepResult& res) {
  const bool held_to_limit = res.end == EpisodeEnd::kSuccess && task.hold_after_success() && !test_mode;
  const bool success_terminal = res.end == EpisodeEnd::kSuccess && task.success_terminates() && !held_to_limit;
  res.terminated = success_terminal || res.end == EpisodeEnd::kCrash || res.end == EpisodeEnd::kOutOfRange;
  res.truncated = res.end == EpisodeEnd::kTimeLimit || (res.end == EpisodeEnd::kSuccess && !success_terminal);
}

}  // namespace

// What the vehicle model integrates over a step before any deposition: the flown mass (the
// plant's dry mass and the payload), the payload, the plant, the wind with this step's gusts.
StepInputs EnvModel::flight_inputs(const EnvState& s) const {
  StepInputs in;
  in.payload = s.payload;
  in.mass = dry_mass() * s.plant.mass_scale + s.payload;
  in.plant = &s.plant;
  in.wind = s.cond.steady_wind + s.gust;
  return in;
}

// Deposition: while extruding, mass flows out and the reaction force pushes in -z. The last
// step may use up less than mdot dt: force and mass loss are scaled to what remains (the mass
// is taken off after the step, so the vehicle model sees the mass at its start).
EnvModel::StepLoad EnvModel::step_load(const config::Stage& st, double dt, EnvState& s) const {
  StepLoad load;
  StepInputs& in = load.inputs = flight_inputs(s);
  const bool started = st.extrude_from_first_waypoint()
                           ? (s.cond.waypoints.size() == 1 || s.waypoint_index >= 1)
                           : s.time >= s.cond.extrude_start_time;
  s.extruding = s.cond.extrude && started && s.payload > 0.0;
  if (s.extruding) {
    load.extruded = std::min(s.payload, mass_flow_ * dt);
    in.external_force = Vec3(0.0, 0.0, -deposition_force_ * load.extruded / (mass_flow_ * dt));
  }
  s.last_force = in.external_force;
  return load;
}

// A deposition the caller sets (the printing task's extruder): `kg` of payload (at most what is
// left) leaves during the step, with the reaction force of that flow, F = (kg / dt) exit_speed.
EnvModel::StepLoad EnvModel::given_load(double kg, double dt, EnvState& s) const {
  StepLoad load;
  StepInputs& in = load.inputs = flight_inputs(s);
  load.extruded = std::clamp(kg, 0.0, s.payload);
  s.extruding = load.extruded > 0.0;
  const double exit_speed = mass_flow_ > 0 ? deposition_force_ / mass_flow_ : 0.0;
  in.external_force = Vec3(0.0, 0.0, -exit_speed * load.extruded / dt);
  s.last_force = in.external_force;
  return load;
}

// The step's reward before its events (the waypoint and success bonuses, the crash penalty):
// the shaping terms, then the costs on overspeed, on the action's rate of change, on speed near
// the target (what makes a policy settle instead of orbit) and on tilt, each when weighted.
double EnvModel::step_reward(const config::Reward& rw, const EnvState& s, const Vec3& p_prev, const Vec3& target,
                             double d, double speed, std::span<const float> action,
                             double action_rate2) const {
  double reward = shaping_reward(s.stage, p_prev, s.vehicle.position, target, s.segment_start);
  const double cruise = cfg_.env().cruise_speed();
  if (rw.w_overspeed() > 0 && cruise > 0 && speed > cruise) reward -= rw.w_overspeed() * (speed - cruise) * (speed - cruise);
  if (rw.w_action_rate() > 0) reward -= rw.w_action_rate() * action_rate2;
  if (rw.w_velocity() > 0) {
    const double dv = d / rw.velocity_scale();
    reward -= rw.w_velocity() * speed * speed * std::exp(-dv * dv);
  }
  if (rw.w_tilt() > 0) {
    const auto c = clamp_action(action);
    reward -= rw.w_tilt() * (c[0] * c[0] + c[1] * c[1]);
  }
  return reward;
}

// Arrival: a hold of dwell_steps consecutive steps inside the criterion (within
// success_tolerance of the target, slower than success_speed) reaches the waypoint: its bonus,
// and the next waypoint's segment starts there. Reaching the last one pays the success bonus and
// ends the episode, unless a training episode holds it on to the time limit.
void EnvModel::track_arrival(const config::Reward& rw, const Vec3& target, double d, double speed, StepResult& res,
                             EnvState& s) const {
  const auto& task = cfg_.env().task();
  if (s.succeeded && s.settle_steps < settle_steps_) {
    // The settle window after the last waypoint: its mean distance is the settled error.
    s.settle_sum += d;
    if (++s.settle_steps == settle_steps_) {
      s.settled_error = s.settle_sum / settle_steps_;
      res.settled_error = s.settled_error;
      res.crossing_error = s.crossing_error;
      if (!task.hold_after_success() || s.test_mode) res.end = EpisodeEnd::kSuccess;
    }
    return;
  }
  if (d <= task.success_tolerance() && speed < task.success_speed()) {
    if (s.hold_steps == 0) s.hold_entry_distance = d;
    ++s.hold_steps;
    s.hold_distance_sum += d;
  } else {
    s.hold_steps = 0;
    s.hold_distance_sum = 0.0;
  }
  if (s.hold_steps >= dwell_steps_ && !s.succeeded) {
    res.waypoint_reached = true;
    res.settled_error = s.hold_distance_sum / s.hold_steps;
    res.crossing_error = s.hold_entry_distance;
    s.hold_steps = 0;
    s.hold_distance_sum = 0.0;
    res.reward += rw.waypoint_bonus();
    s.segment_start = target;
    if (++s.waypoint_index == s.cond.waypoints.size()) {
      res.reward += rw.success_bonus();
      s.waypoint_index = s.cond.waypoints.size() - 1;  // keep tracking the last one
      s.succeeded = true;
      s.settled_error = res.settled_error;
      s.crossing_error = res.crossing_error;
      const bool ends = (!task.hold_after_success() || s.test_mode) && settle_steps_ == 0;
      if (ends) res.end = EpisodeEnd::kSuccess;
    }
  }
}

// The other ways a step ends the episode, when arrival did not: a crash below crash_height, out
// of range of the waypoint now tracked (or a numerical blow-up), both paying the crash penalty;
// or the time limit, a success with the last waypoint's settled error if it was reached and held.
void EnvModel::check_failure_or_time_limit(const config::Reward& rw, const EnvState& s, StepResult& res) const {
  const auto& task = cfg_.env().task();
  const Vec3& p = s.vehicle.position;
  const double d_now = (p - s.cond.waypoints[s.waypoint_index]).norm();
  if (p.z() < task.crash_height()) res.end = EpisodeEnd::kCrash;
  else if (d_now > task.max_distance()) res.end = EpisodeEnd::kOutOfRange;
  else if (!std::isfinite(d_now)) res.end = EpisodeEnd::kOutOfRange;  // numerical blow-up
  else if (s.time >= s.time_limit - 1e-9) res.end = s.succeeded ? EpisodeEnd::kSuccess : EpisodeEnd::kTimeLimit;
  if (res.end == EpisodeEnd::kCrash || res.end == EpisodeEnd::kOutOfRange) res.reward -= rw.crash_penalty();
  if (res.end == EpisodeEnd::kSuccess) {  // held on to the time limit (a settle window cut short by it counts)
    res.settled_error = s.settle_steps > 0 ? s.settle_sum / s.settle_steps : s.settled_error;
    res.crossing_error = s.crossing_error;
  }
}

double EnvModel::fly(std::span<const float> action, EnvState& s, Rng& rng, std::optional<double> extrude_kg) const {
  const config::Stage& st = stage(s.stage);
  const double dt = vehicle_->dt();

  // The flight command for the action, computed from the observation it was taken on; kept in
  // the observed history, and flown after the plant's command latency.
  const AttitudeCommand cmd = command(action, s);
  const double flown[4] = {cmd.roll, cmd.pitch, 0.0, cmd.thrust};
  skyforge_fc_record(&flight_, &s.flight, flown, s.mass);
  const double action_rate2 = record_action(action, s);
  for (int k = kMaxCommandDelay; k > 0; --k) s.pending[static_cast<std::size_t>(k)] = s.pending[static_cast<std::size_t>(k - 1)];
  s.pending[0] = cmd;
  const AttitudeCommand& applied = s.pending[static_cast<std::size_t>(std::min(s.plant.command_latency, kMaxCommandDelay))];

  // What the vehicle model integrates over dt: the wind with this step's gusts, the mass and
  // the deposition's reaction force (the stage's extrusion, or the caller's).
  advance_gusts(st.wind(), dt, s.gust, rng);
  const StepLoad load = extrude_kg ? given_load(*extrude_kg, dt, s) : step_load(st, dt, s);

  vehicle_->step(applied, load.inputs, s.vehicle, StepProbe{s.plant.observation_latency, &s.measured});
  if (s.plant.observation_latency <= 0) s.measured = s.vehicle;
  s.payload -= load.extruded;
  s.mass = dry_mass() + s.payload;
  s.time += dt;
  ++s.steps;
  return action_rate2;
}

std::array<float, kActionDim> EnvModel::flown_action(std::span<const float> action, const EnvState& s) const {
  std::array<float, kActionDim> out{};
  const auto base_kind = cfg_.env().residual_base();
  if (base_kind == config::Env::NO_BASE) {
    std::copy_n(action.begin(), kActionDim, out.begin());
    return out;
  }
  // A fresh controller is the PID without memory (validate_experiment: vel_ki = vel_kd = 0).
  PidController base(base_kind == config::Env::BASE_PID_PAYLOAD ? cfg_.pid_payload() : cfg_.pid(), *this);
  const auto b = base.act(std::span<const float>(s.obs.data(), static_cast<std::size_t>(obs_dim_)));
  const auto scale = static_cast<float>(cfg_.env().residual_scale());
  for (int i = 0; i < kActionDim; ++i)  // a NaN stays NaN: the flight command's own handling
    out[i] = std::clamp(b[i] + scale * action[i], -1.0f, 1.0f);
  return out;
}

StepResult EnvModel::step(std::span<const float> action, EnvState& s, Rng& rng) const {
  if (s.end != EpisodeEnd::kNone) throw std::logic_error("EnvModel::step on an ended episode: reset first");
  std::array<float, kActionDim> flown;
  if (cfg_.env().residual_base() != config::Env::NO_BASE) {
    flown = flown_action(action, s);
    action = flown;
  }
  if (s.print) return print_step(action, s, rng);
  const config::Stage& st = stage(s.stage);
  const Vec3 p_prev = s.vehicle.position;
  const double action_rate2 = fly(action, s, rng);

  // Reward and termination against the waypoint tracked during this step.
  StepResult res;
  const Vec3 target = s.cond.waypoints[s.waypoint_index];
  const double d = (s.vehicle.position - target).norm();
  const double speed = s.vehicle.velocity.norm();
  res.distance = d;
  res.reward = step_reward(st.reward(), s, p_prev, target, d, speed, action, action_rate2);
  track_arrival(st.reward(), target, d, speed, res, s);
  if (res.end == EpisodeEnd::kNone) check_failure_or_time_limit(st.reward(), s, res);
  mark_terminal_or_truncated(cfg_.env().task(), s.test_mode, res);
  s.end = res.end;
  s.episode_return += res.reward;
  return res;
}

// The printing task's step (docs/SIMULATOR.md, "Printing a part"): the extruder feeds what the
// reference passes over the step, the tip's error to the reference where it is at the step's
// end is rewarded (the exp and fine terms and w_dist on its distance, w_cross_track and
// w_along_track on its parts across and along the reference's direction, the smoothness and
// tilt costs), a crash (the body under crash_height, the tip more than the standoff into the
// plate, a non-finite state) or the tip farther than print.max_tracking_error ends it with the
// crash penalty, and the reference's end ends it: a success when the tip's mean error over the
// extruding steps is within task.success_tolerance (the settled error is that mean, the
// crossing error the largest).
StepResult EnvModel::print_step(std::span<const float> action, EnvState& s, Rng& rng) const {
  const config::Stage& st = stage(s.stage);
  const config::Reward& rw = st.reward();
  const config::Print& pc = cfg_.print();
  const PrintEpisode& ep = *s.print;
  const double dt = vehicle_->dt();
  const ReferenceSample before = ep.reference.at(s.time);
  const ReferenceSample after = ep.reference.at(s.time + dt);
  const double fed = ep.kg_per_e * std::max(0.0, after.extruded_e - before.extruded_e);
  const double action_rate2 = fly(action, s, rng, fed);

  StepResult res;
  const Vec3 tip = nozzle_tip(s.vehicle.position, s.vehicle.attitude, ep.offset);
  const Vec3 e = tip - after.position;
  const double d = e.norm();
  double along = 0.0, cross = d;
  if (after.speed > 1e-9) {
    const Vec3 dir = after.velocity / after.speed;
    along = e.dot(dir);
    cross = (e - along * dir).norm();
  }
  res.distance = d;
  const double ds = d / rw.exp_scale();
  double reward = rw.w_exp() * std::exp(-ds * ds) - rw.w_dist() * d - rw.w_cross_track() * cross -
                  rw.w_along_track() * std::fabs(along);
  if (rw.w_fine() > 0) {
    const double df = d / rw.fine_scale();
    reward += rw.w_fine() * std::exp(-df * df);
  }
  if (rw.w_action_rate() > 0) reward -= rw.w_action_rate() * action_rate2;
  if (rw.w_tilt() > 0) {
    const auto c = clamp_action(action);
    reward -= rw.w_tilt() * (c[0] * c[0] + c[1] * c[1]);
  }
  if (before.extruding || after.extruding) {
    s.track_sum += d;
    s.track_max = std::max(s.track_max, d);
    ++s.track_steps;
  }
  const auto& task = cfg_.env().task();
  const Vec3& p = s.vehicle.position;
  if (!p.allFinite() || !std::isfinite(d) || p.z() < task.crash_height() || tip.z() < pc.plate_height() - pc.standoff())
    res.end = EpisodeEnd::kCrash;
  else if (d > pc.max_tracking_error())
    res.end = EpisodeEnd::kOutOfRange;
  else if (s.time >= s.time_limit - 1e-9) {
    const double mean = s.track_steps > 0 ? s.track_sum / s.track_steps : 0.0;
    res.end = mean <= task.success_tolerance() ? EpisodeEnd::kSuccess : EpisodeEnd::kTimeLimit;
    res.settled_error = mean;
    res.crossing_error = s.track_max;
    if (res.end == EpisodeEnd::kSuccess) {
      s.succeeded = true;
      s.settled_error = mean;
      s.crossing_error = s.track_max;
    }
  }
  if (res.end == EpisodeEnd::kCrash || res.end == EpisodeEnd::kOutOfRange) reward -= rw.crash_penalty();
  res.reward = reward;
  mark_terminal_or_truncated(task, s.test_mode, res);
  s.end = res.end;
  s.episode_return += res.reward;
  return res;
}

// In the printing task the body's target: where the body puts the tip on the reference when it
// is level (the reference point moved back by the nozzle offset), so that d, and the fine error,
// are zero on track.
Vec3 EnvModel::target(const EnvState& s) const {
  return s.print ? Vec3(s.print->reference.at(s.time).position - s.print->offset) : s.cond.waypoints[s.waypoint_index];
}

void EnvModel::observe_reference(const EnvState& s, const skyforge_fc_state& flight, std::span<float> out) const {
  if (!flight_.observe_reference) return;
  double v[3] = {0, 0, 0}, a1[3] = {0, 0, 0}, a2[3] = {0, 0, 0};  // a waypoint: a reference at rest
  if (s.print) {
    const Reference& r = s.print->reference;
    const ReferenceSample now = r.at(s.time);
    const double L = flight_.reference_lookahead;
    const Vec3 d1 = r.at(s.time + L).position - now.position, d2 = r.at(s.time + 2 * L).position - now.position;
    for (int k = 0; k < 3; ++k) v[k] = now.velocity[k], a1[k] = d1[k], a2[k] = d2[k];
  }
  skyforge_fc_observe_reference(&flight_, &flight, v, a1, a2, out.data());
}

void EnvModel::observation_of(const Vec3& acc, const Vec3& pos, const Vec3& vel, const Vec3& euler, const Vec3& target,
                              double mass, skyforge_fc_state& flight, std::span<float> out) const {
  skyforge_fc_observe(&flight_, &flight, pos.data(), vel.data(), acc.data(), euler.data(), target.data(), mass,
                      out.data());
}

void EnvModel::observe_true(const EnvState& s, std::span<float> out) const {
  const VehicleState& v = s.vehicle;
  skyforge_fc_state flight = s.flight;
  observation_of(v.acceleration, v.position, v.velocity, v.euler, target(s), s.mass, flight, out);
  observe_reference(s, flight, out);
}

void EnvModel::observe(EnvState& s, Rng& rng, std::span<float> out) const {
  const config::Stage& st = stage(s.stage);
  const VehicleState& v = s.measured;
  // Uniform noise on each measured quantity (not on derived ones separately): the position
  // error and the height share the position measurement's noise, as a real sensor would.
  auto noisy = [&rng](const Vec3& x, double w) {
    if (w <= 0) return x;
    Vec3 y = x;
    for (int i = 0; i < 3; ++i) y[i] += rng.uniform(-w, w);
    return y;
  };
  const Vec3 acc = observes_acceleration() ? noisy(v.acceleration, st.noise_accel()) : v.acceleration;
  const Vec3 pos = noisy(v.position, st.noise_position());
  const Vec3 vel = noisy(v.velocity, st.noise_velocity());
  const Vec3 euler = noisy(v.euler, st.noise_attitude());
  observation_of(acc, pos, vel, euler, target(s), s.mass, s.flight, out);
  observe_reference(s, s.flight, out);
  std::copy(out.begin(), out.begin() + obs_dim_, s.obs.begin());
}

void EnvModel::normalize(std::span<float> obs) const {
  for (int i = 0; i < obs_dim(); ++i)
    obs[i] = static_cast<float>((obs[i] - norm_mean_[i]) / norm_std_[i]);
}

Environment::Environment(const config::Experiment& cfg, std::uint64_t seed) : model_(cfg), rng_(seed) {
  reset(static_cast<int>(cfg.curriculum().start_stage()));
}

void Environment::reset(int stage, const ResetOptions& opt) {
  model_.reset(stage, opt, state_, rng_);
  model_.observe(state_, rng_, obs_);
}

StepResult Environment::step(std::span<const float> action) {
  const StepResult r = model_.step(action, state_, rng_);
  model_.observe(state_, rng_, obs_);
  return r;
}

}  // namespace skyforge::sim
