#include "skyforge/flight/flight_params.h"

#include "skyforge/common/config.h"

namespace skyforge {

int command_history(const config::Env& env) {
  if (env.command_history() > 0) return static_cast<int>(env.command_history());
  return env.observe_last_action() ? 1 : 0;
}

skyforge_fc_params layout_params(const config::Env& env) {
  skyforge_fc_params p{};
  p.frame = env.frame() == config::Env::HEADING ? SKYFORGE_FC_HEADING : SKYFORGE_FC_WORLD;
  p.observe_acceleration = env.observe_acceleration() ? 1 : 0;
  p.history = command_history(env);
  p.observe_fine_error = env.observe_fine_error() ? 1 : 0;
  p.fine_error_scale = env.fine_error_scale();
  p.observe_disturbance = env.observe_disturbance() ? 1 : 0;
  p.disturbance_time = env.disturbance_time_constant();
  p.observe_reference = env.observe_reference() ? 1 : 0;
  p.reference_lookahead = env.reference_lookahead();
  return p;
}

skyforge_fc_params flight_params(const config::Experiment& e) {
  const config::Env& env = e.env();
  skyforge_fc_params p = layout_params(env);
  p.motor_time = e.sim().model() == config::Sim::ROTOR ? e.sim().airframe().rotor().motor_time_constant() : 0.0;
  p.action_space = env.action() == config::Env::ACCELERATION ? SKYFORGE_FC_ACTION_ACCELERATION : SKYFORGE_FC_ACTION_ATTITUDE;
  p.max_accel_xy = env.max_accel_xy();
  p.max_accel_z = env.max_accel_z();
  p.tilt_disc = env.tilt_limit() == config::Env::DISC ? 1 : 0;
  p.max_tilt = env.max_tilt_command();
  switch (env.thrust_map()) {
    case config::Env::LINEAR: p.thrust_map = SKYFORGE_FC_THRUST_LINEAR; break;
    case config::Env::HOVER_CENTERED: p.thrust_map = SKYFORGE_FC_THRUST_HOVER; break;
  }
  p.max_thrust = env.max_thrust_command();
  p.hover_thrust = e.sim().airframe().mass() * e.sim().gravity();
  p.gravity = e.sim().gravity();
  p.dt = e.sim().dt();
  p.max_tilt_rate = env.max_tilt_rate();
  p.max_thrust_rate = env.max_thrust_rate();
  const bool governed = env.cruise_speed() > 0 && env.speed_governor_rate() > 0;
  p.max_speed = governed ? env.cruise_speed() : 0.0;
  p.governor_rate = governed ? env.speed_governor_rate() : 0.0;
  p.governor_lead = env.speed_governor_lead();
  p.governor_lead_z = env.speed_governor_lead_z();
  p.drag_linear = e.sim().airframe().drag_linear();
  p.drag_quadratic = e.sim().airframe().drag_quadratic();
  return p;
}

std::span<const FlightField> flight_fields() {
  using P = skyforge_fc_params;
  static const FlightField kFields[] = {
      {"frame", &P::frame, nullptr},
      {"observe_acceleration", &P::observe_acceleration, nullptr},
      {"history", &P::history, nullptr},
      {"observe_fine_error", &P::observe_fine_error, nullptr},
      {"fine_error_scale", nullptr, &P::fine_error_scale},
      {"observe_disturbance", &P::observe_disturbance, nullptr},
      {"disturbance_time", nullptr, &P::disturbance_time},
      {"motor_time", nullptr, &P::motor_time},
      {"action_space", &P::action_space, nullptr},
      {"max_accel_xy", nullptr, &P::max_accel_xy},
      {"max_accel_z", nullptr, &P::max_accel_z},
      {"tilt_disc", &P::tilt_disc, nullptr},
      {"max_tilt", nullptr, &P::max_tilt},
      {"thrust_map", &P::thrust_map, nullptr},
      {"max_thrust", nullptr, &P::max_thrust},
      {"hover_thrust", nullptr, &P::hover_thrust},
      {"gravity", nullptr, &P::gravity},
      {"dt", nullptr, &P::dt},
      {"max_tilt_rate", nullptr, &P::max_tilt_rate},
      {"max_thrust_rate", nullptr, &P::max_thrust_rate},
      {"max_speed", nullptr, &P::max_speed},
      {"governor_rate", nullptr, &P::governor_rate},
      {"governor_lead", nullptr, &P::governor_lead},
      {"governor_lead_z", nullptr, &P::governor_lead_z},
      {"drag_linear", nullptr, &P::drag_linear},
      {"drag_quadratic", nullptr, &P::drag_quadratic},
      {"observe_reference", &P::observe_reference, nullptr},
      {"reference_lookahead", nullptr, &P::reference_lookahead},
  };
  return kFields;
}

config::FlightCommand to_proto(const skyforge_fc_params& p) {
  config::FlightCommand m;
  const auto* d = m.GetDescriptor();
  const auto* r = m.GetReflection();
  for (const FlightField& f : flight_fields()) {
    const auto* fd = d->FindFieldByName(f.name);
    if (f.i) r->SetInt32(&m, fd, p.*f.i);
    else r->SetDouble(&m, fd, p.*f.d);
  }
  return m;
}

skyforge_fc_params from_proto(const config::FlightCommand& m) {
  skyforge_fc_params p{};
  const auto* d = m.GetDescriptor();
  const auto* r = m.GetReflection();
  for (const FlightField& f : flight_fields()) {
    const auto* fd = d->FindFieldByName(f.name);
    if (f.i) p.*f.i = r->GetInt32(m, fd);
    else p.*f.d = r->GetDouble(m, fd);
  }
  return p;
}

std::string first_difference(const skyforge_fc_params& a, const skyforge_fc_params& b) {
  for (const FlightField& f : flight_fields())
    if (f.get(a) != f.get(b)) return f.name;
  return "";
}

int observation_dim(const config::Env& env) {
  const skyforge_fc_params p = layout_params(env);
  return skyforge_fc_obs_dim(&p);
}

}  // namespace skyforge
