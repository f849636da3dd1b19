#include "skyforge/common/config.h"

#include <google/protobuf/descriptor.h>
#include <google/protobuf/io/tokenizer.h>
#include <google/protobuf/text_format.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include "skyforge/config/options.pb.h"
#include "skyforge/flight/flight_params.h"

namespace skyforge {
namespace embedded {
extern const char* const default_experiment_pbtxt;
extern const char* const airframe_paper_100g_pbtxt;
extern const char* const airframe_crazyflie2_pbtxt;
extern const char* const airframe_printer_100g_pbtxt;
extern const char* const arm_skyforge_pbtxt;
extern const char* const arm_paper_pbtxt;
}  // namespace embedded

namespace pb = google::protobuf;

namespace {

class CollectErrors : public pb::io::ErrorCollector {
 public:
  explicit CollectErrors(std::string_view origin) : origin_(origin) {}
  void AddError(int line, pb::io::ColumnNumber column, const std::string& message) override {
    if (!text_.empty()) text_ += "\n";
    text_ += origin_ + ":" + std::to_string(line + 1) + ":" + std::to_string(column + 1) + ": " + message;
  }
  void AddWarning(int line, pb::io::ColumnNumber column, const std::string& message) override {
    AddError(line, column, "warning: " + message);
  }
  const std::string& text() const { return text_; }

 private:
  std::string origin_;
  std::string text_;
};

struct Preset {
  const char* name;
  const char* const* text;
};
constexpr Preset kPresets[] = {
    {"paper_100g", &embedded::airframe_paper_100g_pbtxt},
    {"crazyflie2", &embedded::airframe_crazyflie2_pbtxt},
    {"printer_100g", &embedded::airframe_printer_100g_pbtxt},
};

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ConfigError("cannot open config file '" + path + "'");
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw ConfigError("cannot read config file '" + path + "'");
  return ss.str();
}

std::string fmt_double(double v) {
  std::ostringstream ss;
  ss.precision(10);
  ss << v;
  return ss.str();
}

// Generic checks from the field options in options.proto, recursing into sub-messages.
void validate_fields(const pb::Message& m, const std::string& prefix, std::vector<std::string>& errors) {
  const pb::Descriptor* d = m.GetDescriptor();
  const pb::Reflection* r = m.GetReflection();
  for (int i = 0; i < d->field_count(); ++i) {
    const pb::FieldDescriptor* f = d->field(i);
    const std::string path = prefix.empty() ? f->name() : prefix + "." + f->name();
    if (f->cpp_type() == pb::FieldDescriptor::CPPTYPE_MESSAGE) {
      if (f->is_repeated()) {
        for (int k = 0; k < r->FieldSize(m, f); ++k)
          validate_fields(r->GetRepeatedMessage(m, f, k), path + "[" + std::to_string(k) + "]", errors);
      } else {
        validate_fields(r->GetMessage(m, f), path, errors);
      }
      continue;
    }
    const pb::FieldOptions& o = f->options();
    const bool has_rule = o.HasExtension(config::min) || o.HasExtension(config::max) ||
                          o.HasExtension(config::positive);
    auto numeric = [&](int k) -> double {
      switch (f->cpp_type()) {
        case pb::FieldDescriptor::CPPTYPE_DOUBLE:
          return k < 0 ? r->GetDouble(m, f) : r->GetRepeatedDouble(m, f, k);
        case pb::FieldDescriptor::CPPTYPE_FLOAT:
          return k < 0 ? r->GetFloat(m, f) : r->GetRepeatedFloat(m, f, k);
        case pb::FieldDescriptor::CPPTYPE_INT32:
          return k < 0 ? r->GetInt32(m, f) : r->GetRepeatedInt32(m, f, k);
        case pb::FieldDescriptor::CPPTYPE_UINT32:
          return k < 0 ? r->GetUInt32(m, f) : r->GetRepeatedUInt32(m, f, k);
        case pb::FieldDescriptor::CPPTYPE_INT64:
          return static_cast<double>(k < 0 ? r->GetInt64(m, f) : r->GetRepeatedInt64(m, f, k));
        case pb::FieldDescriptor::CPPTYPE_UINT64:
          return static_cast<double>(k < 0 ? r->GetUInt64(m, f) : r->GetRepeatedUInt64(m, f, k));
        default:
          return 0.0;
      }
    };
    const bool is_numeric = f->cpp_type() == pb::FieldDescriptor::CPPTYPE_DOUBLE ||
                            f->cpp_type() == pb::FieldDescriptor::CPPTYPE_FLOAT ||
                            f->cpp_type() == pb::FieldDescriptor::CPPTYPE_INT32 ||
                            f->cpp_type() == pb::FieldDescriptor::CPPTYPE_UINT32 ||
                            f->cpp_type() == pb::FieldDescriptor::CPPTYPE_INT64 ||
                            f->cpp_type() == pb::FieldDescriptor::CPPTYPE_UINT64;
    if (!is_numeric) continue;
    const int n = f->is_repeated() ? r->FieldSize(m, f) : 1;
    for (int k = 0; k < n; ++k) {
      const double v = numeric(f->is_repeated() ? k : -1);
      const std::string where = f->is_repeated() ? path + "[" + std::to_string(k) + "]" : path;
      if (!std::isfinite(v)) {
        errors.push_back(where + ": must be finite (got " + fmt_double(v) + ")");
        continue;
      }
      if (!has_rule) continue;
      if (o.GetExtension(config::positive) && !(v > 0))
        errors.push_back(where + ": must be > 0 (got " + fmt_double(v) + ")");
      if (o.HasExtension(config::min) && v < o.GetExtension(config::min))
        errors.push_back(where + ": must be >= " + fmt_double(o.GetExtension(config::min)) + " (got " +
                         fmt_double(v) + ")");
      if (o.HasExtension(config::max) && v > o.GetExtension(config::max))
        errors.push_back(where + ": must be <= " + fmt_double(o.GetExtension(config::max)) + " (got " +
                         fmt_double(v) + ")");
    }
  }
  // Every Range must be ordered.
  if (d == config::Range::descriptor()) {
    const auto& range = static_cast<const config::Range&>(m);
    if (range.lo() > range.hi())
      errors.push_back(prefix + ": lo must be <= hi (got lo=" + fmt_double(range.lo()) + ", hi=" +
                       fmt_double(range.hi()) + ")");
  }
}

void apply_preset(config::Experiment& e, const config::Airframe& user_airframe) {
  config::Airframe resolved = airframe_preset(e.sim().airframe().preset());
  overlay_message(resolved, user_airframe);
  *e.mutable_sim()->mutable_airframe() = resolved;
}

}  // namespace

void parse_text_config(std::string_view text, std::string_view origin, pb::Message& out) {
  out.Clear();
  CollectErrors errors(origin);
  pb::TextFormat::Parser parser;
  parser.RecordErrorsTo(&errors);
  if (!parser.ParseFromString(std::string(text), &out))
    throw ConfigError(errors.text().empty() ? std::string(origin) + ": cannot parse config" : errors.text());
}

namespace {

// Clears in `base` every repeated field that `overlay` sets, here and in every sub-message both
// set, so that MergeFrom (which appends to repeated fields) replaces those lists instead.
void clear_replaced_lists(pb::Message& base, const pb::Message& overlay) {
  const pb::Reflection* r = overlay.GetReflection();
  const pb::Reflection* br = base.GetReflection();
  std::vector<const pb::FieldDescriptor*> fields;
  r->ListFields(overlay, &fields);
  for (const pb::FieldDescriptor* f : fields) {
    if (f->is_repeated())
      br->ClearField(&base, f);
    else if (f->cpp_type() == pb::FieldDescriptor::CPPTYPE_MESSAGE && br->HasField(base, f))
      clear_replaced_lists(*br->MutableMessage(&base, f), r->GetMessage(overlay, f));
  }
}

}  // namespace

void overlay_message(pb::Message& base, const pb::Message& overlay) {
  if (base.GetDescriptor() != overlay.GetDescriptor())
    throw ConfigError("overlay of " + overlay.GetTypeName() + " onto " + base.GetTypeName());
  clear_replaced_lists(base, overlay);
  base.MergeFrom(overlay);
}

config::Airframe airframe_preset(const std::string& name) {
  for (const Preset& p : kPresets) {
    if (name == p.name) {
      config::Airframe a;
      parse_text_config(*p.text, "airframe preset " + name, a);
      a.set_preset(name);
      return a;
    }
  }
  std::string known;
  for (const Preset& p : kPresets) known += std::string(known.empty() ? "" : ", ") + p.name;
  throw ConfigError("sim.airframe.preset: unknown preset '" + name + "' (known: " + known + ")");
}

std::vector<std::string> airframe_preset_names() {
  std::vector<std::string> names;
  for (const Preset& p : kPresets) names.emplace_back(p.name);
  return names;
}

config::Experiment default_experiment() { return resolve_experiment("", "defaults"); }

config::Experiment arm_defaults(config::Experiment::Arm arm) {
  config::Experiment e;
  parse_text_config(embedded::default_experiment_pbtxt, "built-in defaults", e);
  config::Experiment overlay;
  const bool paper = arm == config::Experiment::PAPER;
  parse_text_config(paper ? embedded::arm_paper_pbtxt : embedded::arm_skyforge_pbtxt,
                    paper ? "arm PAPER defaults" : "arm SKYFORGE defaults", overlay);
  overlay_message(e, overlay);
  e.set_arm(arm);
  return e;
}

config::Experiment resolve_experiment(std::string_view text, std::string_view origin,
                                      const std::vector<std::string>& set_snippets) {
  // The user's layers first: they say which arm's defaults lie under them.
  config::Experiment user;
  parse_text_config(text, origin, user);
  std::vector<config::Experiment> snippets(set_snippets.size());
  config::Experiment::Arm arm = user.has_arm() ? user.arm() : config::Experiment::SKYFORGE;
  for (std::size_t i = 0; i < set_snippets.size(); ++i) {
    parse_text_config(set_snippets[i], "--set #" + std::to_string(i + 1), snippets[i]);
    if (snippets[i].has_arm()) arm = snippets[i].arm();
  }
  config::Experiment e = arm_defaults(arm);
  config::Airframe user_airframe = user.sim().airframe();
  overlay_message(e, user);
  for (const auto& snippet : snippets) {
    overlay_message(e, snippet);
    overlay_message(user_airframe, snippet.sim().airframe());
  }
  e.set_arm(arm);
  apply_preset(e, user_airframe);
  const std::vector<std::string> errors = validate_experiment(e);
  if (!errors.empty()) {
    std::string msg = "invalid configuration (" + std::string(origin) + "):";
    for (const auto& err : errors) msg += "\n  " + err;
    throw ConfigError(msg);
  }
  return e;
}

config::Experiment load_experiment(const std::string& path, const std::vector<std::string>& set_snippets) {
  if (path.empty()) return resolve_experiment("", "defaults", set_snippets);
  return resolve_experiment(read_file(path), path, set_snippets);
}

namespace {

// Each of sim.plant's ranges: lo <= hi and inside what the field can mean.
void validate_plant(const config::Experiment& e, std::vector<std::string>& errors) {
  if (!e.sim().has_plant()) return;
  const config::Plant& pl = e.sim().plant();
  auto check = [&](bool has, const config::Range& r, const char* name, double lo, double hi, bool open_lo) {
    if (!has) return;
    const std::string f = std::string("sim.plant.") + name;
    if (!(r.lo() <= r.hi())) errors.push_back(f + ": lo must be <= hi (got " + fmt_double(r.lo()) + ", " + fmt_double(r.hi()) + ")");
    if (open_lo ? !(r.lo() > lo) : !(r.lo() >= lo))
      errors.push_back(f + ".lo: must be " + (open_lo ? "> " : ">= ") + fmt_double(lo) + " (got " + fmt_double(r.lo()) + ")");
    if (!(r.hi() <= hi)) errors.push_back(f + ".hi: must be <= " + fmt_double(hi) + " (got " + fmt_double(r.hi()) + ")");
  };
  check(pl.has_attitude_response(), pl.attitude_response(), "attitude_response", 0.0, 10.0, true);
  check(pl.has_motor_time_constant(), pl.motor_time_constant(), "motor_time_constant", 0.0, 1.0, true);
  check(pl.has_command_latency(), pl.command_latency(), "command_latency", 0.0, kMaxCommandLatency, false);
  if (pl.has_command_latency() && (pl.command_latency().lo() != std::floor(pl.command_latency().lo()) ||
                                   pl.command_latency().hi() != std::floor(pl.command_latency().hi())))
    errors.push_back("sim.plant.command_latency: must be whole control periods");
  check(pl.has_observation_latency(), pl.observation_latency(), "observation_latency", 0.0, e.sim().dt(), false);
  check(pl.has_thrust_coeff_scale(), pl.thrust_coeff_scale(), "thrust_coeff_scale", 0.0, 10.0, true);
  check(pl.has_torque_coeff_scale(), pl.torque_coeff_scale(), "torque_coeff_scale", 0.0, 10.0, true);
  check(pl.has_inertia_scale(), pl.inertia_scale(), "inertia_scale", 0.0, 10.0, true);
  check(pl.has_mass_scale(), pl.mass_scale(), "mass_scale", 0.0, 10.0, true);
  check(pl.has_com_offset(), pl.com_offset(), "com_offset", 0.0, 1.0, false);
  check(pl.has_yaw_torque(), pl.yaw_torque(), "yaw_torque", 0.0, 1.0, false);
  check(pl.has_initial_yaw(), pl.initial_yaw(), "initial_yaw", -10.0, 10.0, false);
}

}  // namespace

config::Experiment without_residual(const config::Experiment& e) {
  config::Experiment c = e;
  c.mutable_env()->clear_residual_base();
  return c;
}

config::Plant nominal_plant(const config::Experiment& e) {
  const auto& r = e.sim().airframe().rotor();
  config::Plant p;
  auto fix = [](config::Range* range, double v) {
    range->set_lo(v);
    range->set_hi(v);
  };
  fix(p.mutable_attitude_response(), 1.0 / r.att_p());
  fix(p.mutable_motor_time_constant(), r.motor_time_constant());
  fix(p.mutable_command_latency(), 0.0);
  fix(p.mutable_observation_latency(), std::min(0.01, e.sim().dt()));
  fix(p.mutable_thrust_coeff_scale(), 1.0);
  fix(p.mutable_torque_coeff_scale(), 1.0);
  fix(p.mutable_inertia_scale(), 1.0);
  fix(p.mutable_mass_scale(), 1.0);
  fix(p.mutable_com_offset(), 0.0);
  fix(p.mutable_yaw_torque(), 0.0);
  fix(p.mutable_initial_yaw(), 0.0);
  return p;
}

std::vector<std::string> validate_experiment(const config::Experiment& e) {
  std::vector<std::string> errors;
  validate_fields(e, "", errors);
  const auto& rotor = e.sim().airframe().rotor();
  if (rotor.omega_min() >= rotor.omega_max())
    errors.push_back("sim.airframe.rotor.omega_min: must be < omega_max");
  const auto& cur = e.curriculum();
  if (cur.stage_size() == 0) errors.push_back("curriculum.stage: at least one stage is required");
  if (cur.start_stage() >= static_cast<unsigned>(std::max(1, cur.stage_size())))
    errors.push_back("curriculum.start_stage: must be < the number of stages (" +
                     std::to_string(cur.stage_size()) + ")");
  for (int i = 0; i < cur.stage_size(); ++i) {
    const auto& s = cur.stage(i);
    const std::string p = "curriculum.stage[" + std::to_string(i) + "]";
    if (s.min_waypoints() > s.max_waypoints()) errors.push_back(p + ".min_waypoints: must be <= max_waypoints");
    if (s.payload().lo() < 0) errors.push_back(p + ".payload.lo: must be >= 0");
    if (s.extrude_start().lo() < 0 || s.extrude_start().hi() > 1)
      errors.push_back(p + ".extrude_start: must lie within [0, 1]");
    if (s.wind().steady_speed().lo() < 0) errors.push_back(p + ".wind.steady_speed.lo: must be >= 0");
  }
  const auto& agent = e.agent();
  if (agent.actor_hidden_size() == 0) errors.push_back("agent.actor_hidden: at least one hidden layer is required");
  if (agent.critic_hidden_size() == 0) errors.push_back("agent.critic_hidden: at least one hidden layer is required");
  for (int i = 0; i < agent.actor_hidden_size(); ++i)
    if (agent.actor_hidden(i) <= 0 || agent.actor_hidden(i) > 65536)
      errors.push_back("agent.actor_hidden[" + std::to_string(i) + "]: must be in [1, 65536]");
  for (int i = 0; i < agent.critic_hidden_size(); ++i)
    if (agent.critic_hidden(i) <= 0 || agent.critic_hidden(i) > 65536)
      errors.push_back("agent.critic_hidden[" + std::to_string(i) + "]: must be in [1, 65536]");
  if (e.replay().min_size_to_sample() > e.replay().capacity())
    errors.push_back("replay.min_size_to_sample: must be <= replay.capacity");
  if (e.trainer().eval_stage() >= cur.stage_size())
    errors.push_back("trainer.eval_stage: must be -1 or a stage index < " + std::to_string(cur.stage_size()));
  if (e.trainer().eval_stage() < -1) errors.push_back("trainer.eval_stage: must be >= -1");
  const auto& norm = e.env().normalizer();
  const int obs_dim = observation_dim(e.env());
  if (norm.mean_size() != 0 || norm.std_size() != 0) {
    if (norm.mean_size() != obs_dim || norm.std_size() != obs_dim)
      errors.push_back("env.normalizer: mean and std must have " + std::to_string(obs_dim) +
                       " entries each (got " + std::to_string(norm.mean_size()) + " and " +
                       std::to_string(norm.std_size()) + ")");
    for (int i = 0; i < norm.std_size(); ++i)
      if (!(norm.std(i) > 0)) errors.push_back("env.normalizer.std[" + std::to_string(i) + "]: must be > 0");
  }
  if (e.env().speed_governor_rate() > 0 && !(e.env().cruise_speed() > 0))
    errors.push_back("env.speed_governor_rate: needs env.cruise_speed > 0 (the speed it bounds)");
  if ((e.env().max_tilt_rate() > 0 || e.env().max_thrust_rate() > 0) && command_history(e.env()) == 0)
    errors.push_back("env.max_tilt_rate: a rate limit needs the flown command observed "
                     "(env.command_history >= 1 or env.observe_last_action)");
  if (e.env().observe_disturbance() && !e.env().observe_acceleration())
    errors.push_back("env.observe_disturbance: needs env.observe_acceleration (the estimate is made from it)");
  validate_plant(e, errors);
  const auto& pr = e.print();
  for (int i = 0; i < cur.stage_size(); ++i) {
    const auto& st = cur.stage(i);
    const std::string at = "curriculum.stage[" + std::to_string(i) + "]";
    if (e.env().observe_reference() && !st.print_task())
      errors.push_back(at + ".print_task: env.observe_reference makes the target the nozzle tip's moving reference: "
                            "every stage must be a print_task");
    if (st.print_task() && (st.reward().w_progress() > 0 || st.reward().w_deviation() > 0 || st.reward().w_velocity() > 0))
      errors.push_back(at + ".reward: a print_task is rewarded on the tip's error to a moving reference "
                            "(w_exp, w_fine, w_dist, w_cross_track, w_along_track, w_action_rate, w_tilt); "
                            "w_progress, w_deviation and w_velocity mean nothing there");
  }
  if (e.agent().mirror_augmentation() && e.env().observe_reference() &&
      (pr.nozzle_offset().x() != 0 || pr.nozzle_offset().y() != 0))
    errors.push_back("agent.mirror_augmentation: a nozzle off the body's z axis (print.nozzle_offset x, y) breaks "
                     "the mirror symmetry");
  if (e.env().residual_base() != config::Env::NO_BASE) {
    const bool payload = e.env().residual_base() == config::Env::BASE_PID_PAYLOAD;
    const config::Pid& g = payload ? e.pid_payload() : e.pid();
    if (g.vel_ki() != 0 || g.vel_kd() != 0)
      errors.push_back(std::string("env.residual_base: the base runs without memory, so ") +
                       (payload ? "pid_payload" : "pid") + " needs vel_ki = 0 and vel_kd = 0 (has " +
                       std::to_string(g.vel_ki()) + ", " + std::to_string(g.vel_kd()) + ")");
  }
  if (pr.train_speed().lo() <= 0 || pr.train_speed().lo() > pr.train_speed().hi())
    errors.push_back("print.train_speed: needs 0 < lo <= hi");
  if (pr.min_print_speed() > pr.max_print_speed())
    errors.push_back("print.min_print_speed: must be <= print.max_print_speed");
  if (!pr.stage().empty()) {
    bool found = false;
    for (const auto& s : cur.stage()) found = found || s.name() == pr.stage();
    if (!found) errors.push_back("print.stage: no curriculum stage is named '" + pr.stage() + "'");
  }
  const auto& task = e.env().task();
  if (task.crash_height() >= task.fixed_start().z())
    errors.push_back("env.task.fixed_start.z: must be above env.task.crash_height");
  if (task.start_box().z().lo() <= task.crash_height())
    errors.push_back("env.task.start_box.z.lo: must be above env.task.crash_height");
  if (task.waypoint_box().z().lo() <= task.crash_height())
    errors.push_back("env.task.waypoint_box.z.lo: must be above env.task.crash_height");
  return errors;
}

std::string to_text(const pb::Message& m) {
  std::string out;
  pb::TextFormat::PrintToString(m, &out);
  return out;
}

}  // namespace skyforge
