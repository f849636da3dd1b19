// EnvState <-> EnvRecord (checkpoints). One visit() walks every field of an episode's state in
// a fixed order; saving and loading are the same walk with a writer or a reader, so the two
// can never disagree about the layout. Adding a field to EnvState means adding it here; a state
// of another layout is refused by its length ("shorter/longer than this build's layout": the
// printing task's fields and its larger observation made the layout longer). The schema version
// is shared with policy files, which did not change, so it stays.
#include <cmath>
#include <string>

#include "skyforge/common/checkpoint.h"
#include "skyforge/sim/batch_env.h"

namespace skyforge::sim {
namespace {

template <class F>
void visit_vehicle(VehicleState& v, F& f) {
  f(v.position), f(v.velocity), f(v.acceleration), f(v.attitude), f(v.euler), f(v.rates), f(v.thrust);
  for (double& w : v.motor_omega) f(w);
  for (double& p : v.motor_pwm) f(p);
  f(v.rate_integral), f(v.rate_prev);
}

// Returns whether the state is (read: was) in a printing episode.
template <class F>
bool visit(EnvState& s, F&& f) {
  visit_vehicle(s.vehicle, f);
  EpisodeConditions& c = s.cond;
  f(c.start), f(c.start_velocity), f(c.payload), f(c.extrude), f(c.extrude_start_time), f(c.steady_wind);
  PlantInstance& p = s.plant;
  f(p.attitude_p), f(p.motor_time_constant), f(p.command_latency), f(p.observation_latency), f(p.thrust_scale),
      f(p.torque_scale), f(p.inertia_scale), f(p.mass_scale), f(p.com_x), f(p.com_y), f(p.yaw_torque),
      f(p.initial_yaw);
  f(s.stage), f(s.waypoint_index), f(s.segment_start), f(s.time), f(s.time_limit), f(s.payload), f(s.mass),
      f(s.extruding), f(s.gust), f(s.last_force);
  for (double& a : s.last_action) f(a);
  f(s.flight.started), f(s.flight.yaw_setpoint);
  for (auto& h : s.flight.history)
    for (double& x : h) f(x);
  for (double& x : s.flight.disturbance) f(x);
  f(s.flight.thrust_root);
  for (float& o : s.obs) f(o);
  for (AttitudeCommand& q : s.pending) f(q.roll), f(q.pitch), f(q.yaw_rate), f(q.thrust), f(q.yaw);
  visit_vehicle(s.measured, f);
  f(s.hold_steps), f(s.hold_distance_sum), f(s.hold_entry_distance), f(s.test_mode), f(s.succeeded), f(s.settled_error);
  f(s.crossing_error), f(s.settle_steps), f(s.settle_sum);
  f(s.episode_return), f(s.steps), f(s.end);
  // The printing task: its part is not stored (a random training part, or one a caller gave);
  // whether there was one, and its tracking sums. BatchEnv::restore_state starts such an
  // episode over.
  bool printing = s.print != nullptr;
  f(printing);
  f(s.track_sum), f(s.track_max), f(s.track_steps);
  return printing;
}

struct Writer {
  config::EnvRecord* out;
  void operator()(double& x) const { out->add_values(x); }
  void operator()(float& x) const { out->add_values(static_cast<double>(x)); }
  void operator()(bool& x) const { out->add_values(x ? 1.0 : 0.0); }
  void operator()(int& x) const { out->add_values(static_cast<double>(x)); }
  void operator()(std::size_t& x) const { out->add_values(static_cast<double>(x)); }
  void operator()(EpisodeEnd& x) const { out->add_values(static_cast<double>(static_cast<int>(x))); }
  void operator()(Vec3& x) const { for (int i = 0; i < 3; ++i) out->add_values(x[i]); }
  void operator()(Quat& q) const { out->add_values(q.w()), out->add_values(q.x()), out->add_values(q.y()), out->add_values(q.z()); }
};

struct Reader {
  const config::EnvRecord* in;
  int* pos;
  double next() const {
    if (*pos >= in->values_size()) throw CheckpointError("environment state is shorter than this build's layout");
    const double v = in->values((*pos)++);
    if (!std::isfinite(v)) throw CheckpointError("environment state holds a non-finite value");
    return v;
  }
  static double whole(double v, double lo, double hi) {
    if (v != std::floor(v) || v < lo || v > hi) throw CheckpointError("environment state holds an invalid count");
    return v;
  }
  void operator()(double& x) const { x = next(); }
  void operator()(float& x) const { x = static_cast<float>(next()); }
  void operator()(bool& x) const { x = whole(next(), 0, 1) != 0.0; }
  void operator()(int& x) const { x = static_cast<int>(whole(next(), 0, 1e9)); }
  void operator()(std::size_t& x) const { x = static_cast<std::size_t>(whole(next(), 0, 1e9)); }
  void operator()(EpisodeEnd& x) const { x = static_cast<EpisodeEnd>(static_cast<int>(whole(next(), 0, 4))); }
  void operator()(Vec3& x) const { for (int i = 0; i < 3; ++i) x[i] = next(); }
  void operator()(Quat& q) const {
    const double w = next(), a = next(), b = next(), c = next();
    q = Quat(w, a, b, c);
  }
};

}  // namespace

config::BatchEnvState BatchEnv::save_state() const {
  config::BatchEnvState s;
  s.set_stage(stage_);
  for (std::size_t i = 0; i < size(); ++i) {
    EnvState copy = states_[i];
    config::EnvRecord* r = s.add_envs();
    visit(copy, Writer{r});
    for (const Vec3& w : copy.cond.waypoints) r->add_waypoints(w.x()), r->add_waypoints(w.y()), r->add_waypoints(w.z());
    *s.add_rngs() = save_rng(rngs_[i]);
  }
  s.mutable_obs()->Add(obs_.begin(), obs_.end());
  return s;
}

void BatchEnv::restore_state(const config::BatchEnvState& s) {
  if (static_cast<std::size_t>(s.envs_size()) != size() || static_cast<std::size_t>(s.rngs_size()) != size())
    throw CheckpointError("environment state holds " + std::to_string(s.envs_size()) + " environments, this run has " +
                          std::to_string(size()));
  if (static_cast<std::size_t>(s.obs_size()) != obs_.size())
    throw CheckpointError("environment state holds " + std::to_string(s.obs_size()) + " observation values, expected " +
                          std::to_string(obs_.size()) + " (observe_acceleration differs?)");
  (void)model_.stage(s.stage());  // range check
  std::vector<EnvState> states(size());
  std::vector<Rng> rngs;
  std::vector<std::size_t> printing;
  for (std::size_t i = 0; i < size(); ++i) {
    const config::EnvRecord& r = s.envs(static_cast<int>(i));
    int pos = 0;
    if (visit(states[i], Reader{&r, &pos})) printing.push_back(i);
    if (pos != r.values_size()) throw CheckpointError("environment state is longer than this build's layout");
    if (r.waypoints_size() % 3 != 0 || r.waypoints_size() == 0)
      throw CheckpointError("environment state has an invalid waypoint list");
    for (int k = 0; k < r.waypoints_size(); k += 3)
      states[i].cond.waypoints.emplace_back(r.waypoints(k), r.waypoints(k + 1), r.waypoints(k + 2));
    if (states[i].waypoint_index >= states[i].cond.waypoints.size() && states[i].end == EpisodeEnd::kNone)
      throw CheckpointError("environment state tracks a waypoint beyond its list");
    (void)model_.stage(states[i].stage);
    rngs.push_back(load_rng(s.rngs(static_cast<int>(i)), "environment " + std::to_string(i)));
  }
  states_ = std::move(states);
  rngs_ = std::move(rngs);
  std::copy(s.obs().begin(), s.obs().end(), obs_.begin());
  stage_ = s.stage();
  // A printing episode in flight: its part was not stored, so it starts over with a new part.
  const auto dim = static_cast<std::size_t>(model_.obs_dim());
  for (std::size_t i : printing) {
    model_.reset(states_[i].stage, reset_opt_, states_[i], rngs_[i]);
    model_.observe(states_[i], rngs_[i], std::span<float>(obs_.data() + i * dim, dim));
  }
}

}  // namespace skyforge::sim
