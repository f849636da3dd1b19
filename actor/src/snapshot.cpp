#include "skyforge/actor/snapshot.h"

#include <cstdint>
#include <cmath>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "skyforge/common/checkpoint.h"
#include "skyforge/common/config.h"
#include "skyforge/flight/flight_params.h"
#include "skyforge/nn/policy_check.h"

namespace skyforge::actor {

config::PolicySnapshot make_snapshot(const nn::Mlp& actor, std::span<const double> mean, std::span<const double> std) {
  config::PolicySnapshot s;
  s.set_schema_version(kPolicySchemaVersion);
  const nn::MlpSpec& sp = actor.spec();
  s.add_layer_sizes(sp.inputs);
  for (int h : sp.hidden) s.add_layer_sizes(h);
  s.add_layer_sizes(sp.outputs);
  s.set_output(sp.output == nn::Output::kTanh ? "tanh" : "linear");
  s.mutable_params()->Add(actor.params().begin(), actor.params().end());
  s.mutable_norm_mean()->Add(mean.begin(), mean.end());
  s.mutable_norm_std()->Add(std.begin(), std.end());
  return s;
}

Policy policy_from_snapshot(const config::PolicySnapshot& s) {
  auto fail = [](const std::string& why) { throw std::runtime_error("invalid policy snapshot: " + why); };
  if (s.schema_version() != kPolicySchemaVersion)
    fail("schema_version " + std::to_string(s.schema_version()) + ", expected " + std::to_string(kPolicySchemaVersion));
  if (auto why = nn::check_policy({s.layer_sizes().data(), static_cast<std::size_t>(s.layer_sizes_size())},
                                  {s.params().data(), static_cast<std::size_t>(s.params_size())},
                                  {s.norm_mean().data(), static_cast<std::size_t>(s.norm_mean_size())},
                                  {s.norm_std().data(), static_cast<std::size_t>(s.norm_std_size())}))
    fail(*why);
  nn::MlpSpec spec;
  spec.inputs = s.layer_sizes(0);
  spec.outputs = s.layer_sizes(s.layer_sizes_size() - 1);
  for (int i = 1; i + 1 < s.layer_sizes_size(); ++i) spec.hidden.push_back(s.layer_sizes(i));
  if (s.output() == "tanh") spec.output = nn::Output::kTanh;
  else if (s.output() == "linear") spec.output = nn::Output::kLinear;
  else fail("unknown output activation '" + s.output() + "'");
  nn::Mlp net(spec);
  std::copy(s.params().begin(), s.params().end(), net.params().begin());
  return Policy(std::move(net), {s.norm_mean().begin(), s.norm_mean().end()}, {s.norm_std().begin(), s.norm_std().end()});
}

namespace {

std::string fmt_value(double v) {
  std::ostringstream ss;
  ss.precision(10);
  ss << v;
  return ss.str();
}

}  // namespace

void check_snapshot_fits(const config::PolicySnapshot& s, const config::Experiment& cfg, const std::string& what) {
  const auto& env = cfg.env();
  auto mismatch = [&](const std::string& field, const std::string& trained, const std::string& now) {
    throw ConfigError(what + " was trained with " + field + " " + trained + " but the config has " + now +
                      ": pass the run's config.pbtxt with --config");
  };
  auto b = [](bool v) { return std::string(v ? "true" : "false"); };
  if (s.observe_acceleration() != env.observe_acceleration())
    mismatch("env.observe_acceleration", b(s.observe_acceleration()), b(env.observe_acceleration()));
  if (s.observe_last_action() != env.observe_last_action())
    mismatch("env.observe_last_action", b(s.observe_last_action()), b(env.observe_last_action()));
  if (s.layer_sizes_size() == 0 || s.layer_sizes(0) != observation_dim(env))
    mismatch("an observation of", std::to_string(s.layer_sizes_size() ? s.layer_sizes(0) : 0) + " values",
             std::to_string(observation_dim(env)));
  // Snapshots from before the action scaling was recorded carry none: nothing to compare.
  if (s.has_max_tilt_command() && std::abs(s.max_tilt_command() - env.max_tilt_command()) > 1e-9)
    mismatch("env.max_tilt_command", std::to_string(s.max_tilt_command()), std::to_string(env.max_tilt_command()));
  if (s.has_max_thrust_command() && std::abs(s.max_thrust_command() - env.max_thrust_command()) > 1e-9)
    mismatch("env.max_thrust_command", std::to_string(s.max_thrust_command()), std::to_string(env.max_thrust_command()));
  if (s.observe_fine_error() != env.observe_fine_error())
    mismatch("env.observe_fine_error", b(s.observe_fine_error()), b(env.observe_fine_error()));
  if (s.observe_fine_error() && std::abs(s.fine_error_scale() - env.fine_error_scale()) > 1e-12)
    mismatch("env.fine_error_scale", std::to_string(s.fine_error_scale()), std::to_string(env.fine_error_scale()));
  if (s.has_thrust_hover_centered() && s.thrust_hover_centered() != (env.thrust_map() == config::Env::HOVER_CENTERED))
    mismatch("env.thrust_map HOVER_CENTERED", b(s.thrust_hover_centered()), b(env.thrust_map() == config::Env::HOVER_CENTERED));
  if (s.has_tilt_disc() && s.tilt_disc() != (env.tilt_limit() == config::Env::DISC))
    mismatch("env.tilt_limit DISC", b(s.tilt_disc()), b(env.tilt_limit() == config::Env::DISC));
  if (s.residual_base() != static_cast<int>(env.residual_base()))
    mismatch("env.residual_base", config::Env::ResidualBase_Name(static_cast<config::Env::ResidualBase>(s.residual_base())),
             config::Env::ResidualBase_Name(env.residual_base()));
  if (s.residual_base() != 0 && std::abs(s.residual_scale() - env.residual_scale()) > 1e-12)
    mismatch("env.residual_scale", std::to_string(s.residual_scale()), std::to_string(env.residual_scale()));
  if (s.residual_base() != 0 && s.residual_gains() != residual_gains(cfg))
    mismatch("the residual's base PID gains", "{" + s.residual_gains() + "}", "{" + residual_gains(cfg) + "}");
  if (s.has_flight()) {
    const skyforge_fc_params trained = from_proto(s.flight()), now = flight_params(cfg);
    const std::string field = first_difference(trained, now);
    for (const FlightField& f : flight_fields())
      if (field == f.name)
        mismatch("the flight command's " + field + " (flight/flight_command.h)", fmt_value(f.get(trained)),
                 fmt_value(f.get(now)));
  }
}

namespace {

// Files of the first checksummed format: a bare PolicySnapshot whose last field is its crc32c
// (field 23, wire type 5: tag 0xBD 0x01, then the value little-endian) over the bytes before it.
constexpr unsigned char kCrcTag[2] = {0xBD, 0x01};
constexpr std::size_t kCrcFieldBytes = 6;
// A sealed file (CheckpointFile) starts with its kind: field 1, wire type 2. A bare snapshot
// starts with schema_version: field 1, wire type 0 (0x08).
constexpr unsigned char kSealedFirstByte = 0x0A;

void check_known_fields(const config::PolicySnapshot& s, const std::string& path) {
  // A field this version does not know is corruption here (e.g. a flipped bit in a tag), or a
  // file from a newer Skyforge: either way not something to fly.
  if (!s.GetReflection()->GetUnknownFields(s).empty())
    throw std::runtime_error("'" + path + "' is corrupt or from a newer Skyforge: it holds fields this version does not know");
}

}  // namespace

std::string residual_gains(const config::Experiment& cfg) {
  if (cfg.env().residual_base() == config::Env::NO_BASE) return "";
  config::Pid g = cfg.env().residual_base() == config::Env::BASE_PID_PAYLOAD ? cfg.pid_payload() : cfg.pid();
  g.clear_label();
  return to_text(g);
}

void set_env_fields(const config::Experiment& cfg, config::PolicySnapshot& s) {
  const config::Env& env = cfg.env();
  s.set_observe_acceleration(env.observe_acceleration());
  s.set_observe_last_action(env.observe_last_action());
  s.set_max_tilt_command(env.max_tilt_command());
  s.set_tilt_disc(env.tilt_limit() == config::Env::DISC);
  s.set_max_thrust_command(env.max_thrust_command());
  s.set_observe_fine_error(env.observe_fine_error());
  s.set_fine_error_scale(env.fine_error_scale());
  s.set_thrust_hover_centered(env.thrust_map() == config::Env::HOVER_CENTERED);
  s.set_hover_thrust(cfg.sim().airframe().mass() * cfg.sim().gravity());
  s.set_cruise_speed(env.cruise_speed());
  s.set_speed_governor_rate(env.speed_governor_rate());
  s.set_gravity(cfg.sim().gravity());
  s.set_drag_linear(cfg.sim().airframe().drag_linear());
  s.set_drag_quadratic(cfg.sim().airframe().drag_quadratic());
  s.set_governor_dt(cfg.sim().dt());
  *s.mutable_flight() = to_proto(flight_params(cfg));
  if (env.residual_base() != config::Env::NO_BASE) {
    s.set_residual_base(env.residual_base());
    s.set_residual_scale(env.residual_scale());
    s.set_residual_gains(residual_gains(cfg));
  } else {
    s.clear_residual_base();
    s.clear_residual_scale();
    s.clear_residual_gains();
  }
}

skyforge_fc_params snapshot_flight(const config::PolicySnapshot& s) {
  if (s.has_flight()) return from_proto(s.flight());
  // Before the flight command was recorded whole: the world frame, the last action at most, no
  // rate limit and a governor without lead.
  skyforge_fc_params p{};
  p.frame = SKYFORGE_FC_WORLD;
  p.observe_acceleration = s.observe_acceleration() ? 1 : 0;
  p.history = s.observe_last_action() ? 1 : 0;
  p.observe_fine_error = s.observe_fine_error() ? 1 : 0;
  p.fine_error_scale = s.has_fine_error_scale() ? s.fine_error_scale() : 0.1;
  p.tilt_disc = s.tilt_disc() ? 1 : 0;
  p.max_tilt = s.max_tilt_command();
  p.thrust_map = s.thrust_hover_centered() ? SKYFORGE_FC_THRUST_HOVER : SKYFORGE_FC_THRUST_LINEAR;
  p.max_thrust = s.max_thrust_command();
  p.hover_thrust = s.hover_thrust();
  p.gravity = s.has_gravity() ? s.gravity() : 9.81;
  p.dt = s.governor_dt();
  const bool governed = s.cruise_speed() > 0 && s.speed_governor_rate() > 0 && s.governor_dt() > 0;
  p.max_speed = governed ? s.cruise_speed() : 0.0;
  p.governor_rate = governed ? s.speed_governor_rate() : 0.0;
  p.drag_linear = s.drag_linear();
  p.drag_quadratic = s.drag_quadratic();
  return p;
}

void save_snapshot(const std::string& path, const config::PolicySnapshot& s) {
  config::PolicySnapshot body = s;
  body.clear_crc32c();  // the envelope carries the checksum
  write_file_atomic(path, seal_checkpoint(kPolicyCheckpointKind, body));
}

config::PolicySnapshot load_snapshot(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot open policy '" + path + "'");
  std::ostringstream ss;
  ss << in.rdbuf();
  const std::string bytes = ss.str();
  config::PolicySnapshot s;
  if (!bytes.empty() && static_cast<unsigned char>(bytes[0]) == kSealedFirstByte) {
    try {
      open_checkpoint(bytes, kPolicyCheckpointKind, s, "'" + path + "'");
    } catch (const CheckpointError& e) {  // not a resume: a plain bad-input error for the tools
      throw std::runtime_error(std::string(e.what()) + " (not a valid policy file)");
    }
    check_known_fields(s, path);
  } else {
    if (!s.ParseFromString(bytes)) throw std::runtime_error("'" + path + "' is not a policy snapshot (parse failed)");
    check_known_fields(s, path);
    // The first checksummed format still loads; a file with no checksum at all cannot be told
    // from a damaged one, so it is refused.
    if (!s.has_crc32c())
      throw std::runtime_error("'" + path + "' has no checksum (a policy file from before 2026-12, or not one): "
                               "it cannot be checked, so it is not flown");
    const std::size_t n = bytes.size();
    const bool placed = n >= kCrcFieldBytes && static_cast<unsigned char>(bytes[n - 6]) == kCrcTag[0] &&
                        static_cast<unsigned char>(bytes[n - 5]) == kCrcTag[1];
    if (!placed || crc32c(std::string_view(bytes).substr(0, n - kCrcFieldBytes)) != s.crc32c())
      throw std::runtime_error("'" + path + "' is corrupt: its checksum does not match its contents");
  }
  policy_from_snapshot(s);  // validate
  return s;
}

}  // namespace skyforge::actor
