#include "skyforge/actor/export.h"

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

#include "skyforge/actor/snapshot.h"
#include "skyforge/flight/flight_params.h"

namespace skyforge::embedded {
extern const char* const flight_command_h;
}  // namespace skyforge::embedded

namespace skyforge::actor {

namespace {

constexpr std::size_t kMaxPrefixLength = 48;
constexpr int kValuesPerLine = 6;

std::string upper(const std::string& s) {
  std::string u = s;
  for (char& c : u) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return u;
}

// A C float literal that parses back to exactly v: %.9g (9 significant digits round-trip any
// float), a '.' so that "1" does not become the invalid "1f", then the 'f' suffix.
std::string float_literal(float v) {
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.9g", static_cast<double>(v));
  std::string s = buf;
  if (s.find_first_of(".eEn") == std::string::npos) s += ".0";
  return s + "f";
}

// A C double literal that parses back to exactly v (%.17g).
std::string double_literal(double v) {
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  std::string s = buf;
  if (s.find_first_of(".eEn") == std::string::npos) s += ".0";
  return s;
}

// Text from the snapshot made safe inside a /* */ comment: printable ASCII only, no "*/".
std::string comment_safe(const std::string& s) {
  std::string out;
  for (char c : s) {
    const auto u = static_cast<unsigned char>(c);
    out += (u >= 0x20 && u < 0x7f) ? c : '?';
  }
  for (std::size_t p = out.find("*/"); p != std::string::npos; p = out.find("*/", p))
    out.replace(p, 2, "* /");
  return out.empty() ? "(none)" : out;
}

template <class Values, class Fmt>
void append_values(std::string& out, const Values& values, Fmt fmt, const char* indent) {
  std::size_t k = 0;
  const std::size_t n = values.size();
  for (auto v : values) {
    if (k % kValuesPerLine == 0) out += indent;
    out += fmt(v);
    ++k;
    if (k < n) out += k % kValuesPerLine == 0 ? ",\n" : ", ";
  }
  out += "\n";
}

std::string fmt_num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

// The names of the observation slots (flight_command.h), as the header's comment lists them.
const char* slot_name(int slot) {
  static const char* const kNames[SKYFORGE_FC_NUM_SLOTS] = {
      "a_x", "a_y", "a_z", "dx", "dy", "dz", "v_x", "v_y", "v_z", "roll", "pitch", "yaw", "z",
      "h1_roll", "h1_pitch", "h1_thrust", "tanh(dx/s)", "tanh(dy/s)", "tanh(dz/s)",
      "h2_roll", "h2_pitch", "h2_thrust", "h3_roll", "h3_pitch", "h3_thrust", "e_x", "e_y", "e_z"};
  return kNames[slot];
}

// The layout the policy's flight command gives (flight_command.h), checked against the
// network's input count.
std::string observation_note(const skyforge_fc_params& p, int obs_dim) {
  int index[SKYFORGE_FC_NUM_SLOTS];
  const int n = skyforge_fc_layout(&p, index);
  if (n != obs_dim) return " *   " + std::to_string(obs_dim) + " values (not one of the simulator's layouts).\n";
  std::vector<int> order(static_cast<std::size_t>(n));
  for (int k = 0; k < SKYFORGE_FC_NUM_SLOTS; ++k)
    if (index[k] >= 0) order[static_cast<std::size_t>(index[k])] = k;
  std::string o = " *   [";
  std::string line;
  for (int i = 0; i < n; ++i) {
    const std::string item = std::string(slot_name(order[static_cast<std::size_t>(i)])) + (i + 1 < n ? ", " : "]");
    if (line.size() + item.size() > 80) {
      o += line + "\n *    ";
      line.clear();
    }
    line += item;
  }
  o += line + "\n";
  if (p.frame == SKYFORGE_FC_HEADING)
    o += " *   in the heading frame (the world turned by the held heading, the yaw at the first\n"
         " *   observation after a reset); roll, pitch: the thrust axis's tilt at that heading,\n";
  else
    o += " *   in the world frame; roll, pitch, yaw: ZYX Euler angles (rad),\n";
  if (p.observe_acceleration) o += " *   a: kinematic acceleration (m/s^2, gravity excluded),\n";
  o += " *   d = p_target - p (m), v: velocity (m/s), z: height (m)";
  if (p.history > 0)
    o += ",\n *   h1..h" + std::to_string(p.history) +
         ": the last flown commands, newest first (roll / max_tilt, pitch / max_tilt, thrust action)";
  if (p.observe_fine_error) o += ",\n *   s = " + fmt_num(p.fine_error_scale) + " m (env.fine_error_scale)";
  if (p.observe_disturbance && p.observe_acceleration)
    o += ",\n *   e: the disturbance estimate (m/s^2, filtered over " + fmt_num(p.disturbance_time) + " s)";
  return o + ".\n *   skyforge_fc_observe() (below) builds it from a measured state.\n";
}

bool governed(const skyforge_fc_params& p) { return p.max_speed > 0 && p.governor_rate > 0; }

std::string action_note(const skyforge_fc_params& p, bool recorded, int action_dim, bool tanh_out) {
  std::string o;
  if (action_dim == 3) {
    const std::string tilt = recorded ? fmt_num(p.max_tilt) + " rad" : "max_tilt";
    o = " *   [roll, pitch, thrust], normalised to [-1, 1] (docs/SIMULATOR.md). Clamp each to [-1, 1],\n";
    if (p.tilt_disc)
      o += " *   then map (roll, pitch) from the square onto the unit disc along rays: multiply both\n"
           " *   by max(|roll|, |pitch|) / hypot(roll, pitch); then times " + tilt + " (the thrust axis\n"
           " *   never tilts more than that);\n";
    else
      o += " *   then roll, pitch times " + tilt + ";\n";
    const std::string tmax = recorded ? fmt_num(p.max_thrust) + " N" : "max_thrust";
    if (p.thrust_map == SKYFORGE_FC_THRUST_HOVER)
      o += " *   thrust a -> H (1 + a) for a <= 0, H + a (" + tmax + " - H) for a > 0, H = " + fmt_num(p.hover_thrust) +
           " N\n *   (the dry airframe's hover thrust); the heading is held.\n";
    else
      o += " *   thrust a -> 0.5 (a + 1) " + tmax + "; the heading is held.\n";
  } else {
    o = " *   " + std::to_string(action_dim) + " values (not the simulator's 3-value layout).\n";
  }
  if (action_dim == 3 && recorded) {
    o += " *   The C header's *_command() does all of this";
    if (governed(p))
      o += ", then the speed governor the policy was trained\n *   with (flight_command.h): the speed stays at most " +
           fmt_num(p.max_speed) + " m/s (barrier rate " + fmt_num(p.governor_rate) + " /s, lead " +
           fmt_num(p.governor_lead) + " s)";
    if (p.history > 0 && (p.max_tilt_rate > 0 || p.max_thrust_rate > 0))
      o += ",\n *   then the rate limit (tilt " + fmt_num(p.max_tilt_rate) + " rad/s, thrust " + fmt_num(p.max_thrust_rate) +
           " N/s)";
    o += ";\n *   *_control() builds the observation from a measured state as well.\n";
  }
  o += tanh_out ? " *   The tanh output keeps every value in [-1, 1].\n"
                : " *   Linear output: values are not bounded; clamp to [-1, 1] before use.\n";
  return o;
}

// A note written for the header's comment as plain text: each line without its leading " *"
// and the spaces after it, no trailing newline.
std::string strip_comment_margin(const std::string& note) {
  std::string out;
  std::size_t begin = 0;
  while (begin < note.size()) {
    std::size_t end = note.find('\n', begin);
    if (end == std::string::npos) end = note.size();
    std::string line = note.substr(begin, end - begin);
    if (line.rfind(" *", 0) == 0) line.erase(0, line.find_first_not_of(' ', 2));
    if (line.find_first_not_of(' ') == std::string::npos) line.clear();
    out += line;
    if (end < note.size()) out += '\n';
    begin = end + 1;
  }
  while (!out.empty() && out.back() == '\n') out.pop_back();
  return out;
}

// The names and sizes every part of the header is written from.
struct HeaderNames {
  std::string prefix;  // of every function and array
  std::string P;       // upper(prefix): of every macro
  std::string guard;   // the include guard
};

// Size of the two scratch buffers: the widest vector they hold, the input or a hidden layer's
// output (the last layer writes straight into the caller's action).
int max_width(const nn::Mlp& net) {
  int width = net.inputs();
  for (int l = 0; l + 1 < net.num_layers(); ++l) width = std::max(width, net.layer_out(l));
  return width;
}

// What follows layer l's affine map: ReLU inside the network, tanh or nothing at the output.
const char* layer_activation(const nn::Mlp& net, int l, bool tanh_out) {
  return l == net.num_layers() - 1 ? (tanh_out ? "tanh" : "linear") : "ReLU";
}

// The opening comment: where the policy comes from, its layers, and the observation and action
// it works on (what a flight-controller integrator needs to feed it and use its output).
void append_header_comment(std::string& o, const config::PolicySnapshot& s, const HeaderNames& n, const nn::Mlp& net,
                           bool tanh_out) {
  const int obs_dim = net.inputs();
  std::string arch = std::to_string(obs_dim);
  for (int l = 0; l < net.num_layers(); ++l) arch += " -> " + std::to_string(net.layer_out(l));
  o += "/* " + n.prefix + ": a Skyforge policy exported by skyforge_export. Generated file: do not edit.\n"
       " *\n"
       " * algorithm:   " + comment_safe(s.algorithm()) + "\n"
       " * version:     " + (s.has_version() ? std::to_string(s.version()) : "(none)") + " (actor updates)\n"
       " * env steps:   " + (s.has_env_steps() ? std::to_string(s.env_steps()) : "(none)") + "\n"
       " * stage:       " + (s.has_stage() ? std::to_string(s.stage()) : "(none)") + " (curriculum stage index)\n"
       " * experiment:  " + comment_safe(s.experiment()) + "\n"
       " * layers:      " + arch + " (hidden ReLU, output " + (tanh_out ? "tanh" : "linear") + "), " +
       std::to_string(net.params().size()) + " parameters\n"
       " *\n"
       " * Observation (" + std::to_string(obs_dim) +
       " floats): raw observation as the simulator produces it; normalised inside\n"
       " * as (obs - mean) / std in double, exactly as skyforge::actor::Policy::act does:\n" +
       observation_note(snapshot_flight(s), obs_dim) + " * Action (" + std::to_string(net.outputs()) + " floats):\n" +
       action_note(snapshot_flight(s), s.has_max_tilt_command(), net.outputs(), tanh_out) +
       " *\n"
       " * Usage: float obs[" + n.P + "_OBS_DIM], action[" + n.P + "_ACTION_DIM];  " + n.prefix +
       "_forward(obs, action);\n"
       " * or, once per control period from a measured state (" + n.P + "_CONTROL_API):\n"
       " *   " + n.prefix + "_state st; " + n.prefix + "_reset(&st, mass);  " + n.prefix +
       "_control(&st, pos, vel, acc, rpy, target, mass, command);\n"
       " * C99 or C++, only <math.h> (link with -lm in C), no allocation: two float stack buffers of\n"
       " * " + n.P + "_MAX_WIDTH. Weights are stored row-major [out][in].\n"
       " */\n";
}

// The include guard, the one include, and the sizes as macros (for the caller's buffers).
void append_guard_and_sizes(std::string& o, const HeaderNames& n, const nn::Mlp& net) {
  o += "#ifndef " + n.guard + "\n"
       "#define " + n.guard + "\n\n"
       "#include <math.h>\n\n"
       "#define " + n.P + "_OBS_DIM " + std::to_string(net.inputs()) + "\n"
       "#define " + n.P + "_ACTION_DIM " + std::to_string(net.outputs()) + "\n"
       "#define " + n.P + "_NUM_LAYERS " + std::to_string(net.num_layers()) + "\n"
       "#define " + n.P + "_MAX_WIDTH " + std::to_string(max_width(net)) + "\n"
       "#define " + n.P + "_NUM_PARAMS " + std::to_string(net.params().size()) + "\n\n";
}

// The normaliser as double arrays (Policy::act normalises in double; %.17g round-trips).
void append_normaliser(std::string& o, const HeaderNames& n, const Policy& policy) {
  const std::string obs_dim = std::to_string(policy.network().inputs());
  o += "static const double " + n.prefix + "_norm_mean[" + obs_dim + "] = {\n";
  append_values(o, policy.mean(), double_literal, "  ");
  o += "};\n";
  o += "static const double " + n.prefix + "_norm_std[" + obs_dim + "] = {\n";
  append_values(o, policy.std(), double_literal, "  ");
  o += "};\n";
}

// Each layer's weights (row-major [out][in], as the forward loop reads them) and biases as
// float arrays whose literals give back the snapshot's values bit for bit.
void append_layer_arrays(std::string& o, const HeaderNames& n, const nn::Mlp& net, bool tanh_out) {
  const auto params = net.params();
  std::vector<float> row;
  for (int l = 0; l < net.num_layers(); ++l) {
    const int in = net.layer_in(l), out = net.layer_out(l);
    const std::string L = std::to_string(l);
    o += "\n/* layer " + L + ": " + std::to_string(in) + " -> " + std::to_string(out) + ", " +
         layer_activation(net, l, tanh_out) + " */\n";
    o += "static const float " + n.prefix + "_w" + L + "[" + std::to_string(out) + "][" + std::to_string(in) +
         "] = {\n";
    // Mlp keeps W (out x in) column-major: W(r, c) at weight_offset + r + c * out.
    const float* w = params.data() + net.weight_offset(l);
    for (int r = 0; r < out; ++r) {
      row.clear();
      for (int c = 0; c < in; ++c)
        row.push_back(w[static_cast<std::size_t>(r) + static_cast<std::size_t>(c) * static_cast<std::size_t>(out)]);
      o += "  {\n";
      append_values(o, row, float_literal, "    ");
      o += r + 1 < out ? "  },\n" : "  }\n";
    }
    o += "};\n";
    o += "static const float " + n.prefix + "_b" + L + "[" + std::to_string(out) + "] = {\n";
    const float* b = params.data() + net.bias_offset(l);
    row.assign(b, b + out);
    append_values(o, row, float_literal, "  ");
    o += "};\n";
  }
}

// Casts that are clean under -Wold-style-cast (C++) and -Wconversion / -Wdouble-promotion.
void append_cast_macros(std::string& o, const HeaderNames& n) {
  o += "\n#ifdef __cplusplus\n"
       "#define " + n.P + "_TO_F32_(x) static_cast<float>(x)\n"
       "#define " + n.P + "_TO_F64_(x) static_cast<double>(x)\n"
       "#else\n"
       "#define " + n.P + "_TO_F32_(x) ((float)(x))\n"
       "#define " + n.P + "_TO_F64_(x) ((double)(x))\n"
       "#endif\n\n";
}

// PREFIX_forward(): the normaliser in double, then each layer in float, alternating between two
// stack buffers (the last layer writes the action), in Policy::act's order of operations.
void append_forward(std::string& o, const HeaderNames& n, const nn::Mlp& net, bool tanh_out) {
  const std::string& prefix = n.prefix;
  const std::string& P = n.P;
  const int layers = net.num_layers();
  o += "/* obs: raw observation; action: the policy's action (see the top of this file). */\n";
  o += "static inline void " + prefix + "_forward(const float obs[" + P + "_OBS_DIM], float action[" + P +
       "_ACTION_DIM]) {\n";
  o += "  float buf0[" + P + "_MAX_WIDTH];\n";
  if (layers > 1) o += "  float buf1[" + P + "_MAX_WIDTH];\n";
  o += "  int i, j;\n";
  o += "  for (i = 0; i < " + P + "_OBS_DIM; ++i)\n"
       "    buf0[i] = " + P + "_TO_F32_((" + P + "_TO_F64_(obs[i]) - " + prefix + "_norm_mean[i]) / " + prefix +
       "_norm_std[i]);\n";
  for (int l = 0; l < layers; ++l) {
    const std::string L = std::to_string(l);
    const bool last = l == layers - 1;
    const std::string src = (l % 2 == 0) ? "buf0" : "buf1";
    const std::string dst = last ? "action" : ((l % 2 == 0) ? "buf1" : "buf0");
    o += "  /* layer " + L + " */\n";
    o += "  for (i = 0; i < " + std::to_string(net.layer_out(l)) + "; ++i) {\n";
    o += "    float s = 0.0f;\n";
    o += "    for (j = 0; j < " + std::to_string(net.layer_in(l)) + "; ++j) s += " + prefix + "_w" + L + "[i][j] * " +
         src + "[j];\n";
    o += "    s += " + prefix + "_b" + L + "[i];\n";
    if (!last)
      o += "    " + dst + "[i] = s > 0.0f ? s : 0.0f;\n";
    else if (tanh_out)
      o += "    " + dst + "[i] = tanhf(s);\n";
    else
      o += "    " + dst + "[i] = s;\n";
    o += "  }\n";
  }
  o += "}\n\n";
}

// The shared flight command (flight_command.h, verbatim) and this policy's constants for it.
void append_flight_command(std::string& o, const HeaderNames& n, const skyforge_fc_params& p) {
  o += "/* ---- skyforge/flight/flight_command.h, as the simulator compiles it ---- */\n";
  o += embedded::flight_command_h;
  o += "/* ---- end of flight_command.h ---- */\n\n";
  o += "#define " + n.P + "_CONTROL_API 1\n\n";
  o += "/* The flight command this policy was trained with (skyforge_fc_params, in its order). */\n";
  o += "static const skyforge_fc_params " + n.prefix + "_flight = {\n";
  const auto fields = flight_fields();
  for (std::size_t k = 0; k < fields.size(); ++k) {
    const FlightField& f = fields[k];
    o += "  " + (f.i ? std::to_string(p.*f.i) : double_literal(p.*f.d)) + (k + 1 < fields.size() ? "," : "") + " /* " +
         f.name + " */\n";
  }
  o += "};\n\n";
}

// PREFIX_command() (the action as a flight command, from the observation it was taken on) and
// the state-level PREFIX_state / PREFIX_reset() / PREFIX_control(), each a call into the shared
// flight command as the simulator makes it.
void append_control(std::string& o, const HeaderNames& n) {
  const std::string& p = n.prefix;
  const std::string F64 = n.P + "_TO_F64_", F32 = n.P + "_TO_F32_";
  o += "/* obs: the observation the action was computed from; action: this policy's output; mass:\n"
       " * the current total mass (kg; airframe + material). command: roll, pitch (rad, at the held\n"
       " * heading), 0 (the heading is held), collective thrust (N), as the simulator flies them. */\n";
  o += "static inline void " + p + "_command(const float obs[" + n.P + "_OBS_DIM], const float action[3], float mass,\n"
       "    float command[4]) {\n"
       "  double c[4];\n"
       "  int i;\n"
       "  skyforge_fc_command(&" + p + "_flight, obs, action, " + F64 + "(mass), c);\n"
       "  for (i = 0; i < 4; ++i) command[i] = " + F32 + "(c[i]);\n"
       "}\n\n";
  o += "/* What the controller remembers between control periods (opaque to the caller). */\n"
       "typedef struct " + p + "_state {\n"
       "  skyforge_fc_state flight;\n"
       "} " + p + "_state;\n\n";
  o += "/* Before the first " + p + "_control() of a flight: mass_kg is the total mass at take-off. */\n"
       "static inline void " + p + "_reset(" + p + "_state* s, float mass_kg) {\n"
       "  skyforge_fc_reset(&" + p + "_flight, &s->flight, " + F64 + "(mass_kg));\n"
       "}\n\n";
  o += "/* Once per control period, from the measured state: world frame x-y-z with z up; pos (m),\n"
       " * vel (m/s), acc (kinematic acceleration, m/s^2, gravity excluded), rpy (ZYX Euler angles,\n"
       " * rad), target (m), mass_kg (the current total mass). command: roll, pitch, yaw (rad, the\n"
       " * attitude setpoint; the yaw is the heading held since the reset) and collective thrust (N),\n"
       " * with the envelope, the speed governor and the rate limit applied. */\n"
       "static inline void " + p + "_control(" + p + "_state* s, const float pos[3], const float vel[3],\n"
       "    const float acc[3], const float rpy[3], const float target[3], float mass_kg, float command[4]) {\n"
       "  double ps[3], vs[3], as[3], rs[3], ts[3], c[4];\n"
       "  const double m = " + F64 + "(mass_kg);\n"
       "  float obs[" + n.P + "_OBS_DIM], action[" + n.P + "_ACTION_DIM];\n"
       "  int i;\n"
       "  for (i = 0; i < 3; ++i) {\n"
       "    ps[i] = " + F64 + "(pos[i]);\n"
       "    vs[i] = " + F64 + "(vel[i]);\n"
       "    as[i] = " + F64 + "(acc[i]);\n"
       "    rs[i] = " + F64 + "(rpy[i]);\n"
       "    ts[i] = " + F64 + "(target[i]);\n"
       "  }\n"
       "  skyforge_fc_observe(&" + p + "_flight, &s->flight, ps, vs, as, rs, ts, m, obs);\n"
       "  " + p + "_forward(obs, action);\n"
       "  skyforge_fc_command(&" + p + "_flight, obs, action, m, c);\n"
       "  skyforge_fc_record(&" + p + "_flight, &s->flight, c, m);\n"
       "  command[0] = " + F32 + "(c[0]);\n"
       "  command[1] = " + F32 + "(c[1]);\n"
       "  command[2] = " + F32 + "(s->flight.yaw_setpoint);\n"
       "  command[3] = " + F32 + "(c[3]);\n"
       "}\n\n";
}

}  // namespace

std::string describe_observation(const config::PolicySnapshot& s, int obs_dim) {
  return strip_comment_margin(observation_note(snapshot_flight(s), obs_dim));
}

std::string describe_action(const config::PolicySnapshot& s, int action_dim, bool tanh_out) {
  return strip_comment_margin(action_note(snapshot_flight(s), s.has_max_tilt_command(), action_dim, tanh_out));
}

bool is_valid_export_prefix(const std::string& p) {
  if (p.empty() || p.size() > kMaxPrefixLength) return false;
  if (!std::isalpha(static_cast<unsigned char>(p[0]))) return false;  // no digit, no reserved '_'
  for (char c : p) {
    const auto u = static_cast<unsigned char>(c);
    if (u >= 0x80 || !(std::isalnum(u) || c == '_')) return false;
  }
  return p.find("__") == std::string::npos;
}

std::string export_c_header(const config::PolicySnapshot& s, const std::string& prefix) {
  if (!is_valid_export_prefix(prefix))
    throw std::invalid_argument(
        "export prefix '" + prefix +
        "' is not a valid C identifier prefix (letter first, then letters, digits or '_'; "
        "no \"__\"; at most " +
        std::to_string(kMaxPrefixLength) + " characters)");
  const Policy policy = policy_from_snapshot(s);  // the same checks as loading (throws)
  const nn::Mlp& net = policy.network();
  const bool tanh_out = net.spec().output == nn::Output::kTanh;
  const std::string P = upper(prefix);
  const HeaderNames names{prefix, P, P + "_H_"};

  // The header in the order a reader meets it: what it is, its sizes, the constants, the code.
  std::string o;
  o.reserve(net.params().size() * 18 + 8192);
  const bool commands = net.outputs() == 3 && s.has_max_tilt_command();
  const skyforge_fc_params flight = snapshot_flight(s);
  if (commands && flight.observe_reference)
    throw std::invalid_argument(
        "the snapshot observes a moving reference (env.observe_reference: a printing policy); the exported "
        "controller has no reference input yet, so it is not exported");
  if (s.residual_base() != 0)
    throw std::invalid_argument(
        "the snapshot is a residual policy (env.residual_base: a correction to a PID's command); the exported "
        "controller has no base PID, so it is not exported");
  if (commands && skyforge_fc_obs_dim(&flight) != net.inputs())
    throw std::invalid_argument("the snapshot's flight command observes " + std::to_string(skyforge_fc_obs_dim(&flight)) +
                                " values but its network takes " + std::to_string(net.inputs()));
  append_header_comment(o, s, names, net, tanh_out);
  append_guard_and_sizes(o, names, net);
  if (commands) append_flight_command(o, names, flight);
  append_normaliser(o, names, policy);
  append_layer_arrays(o, names, net, tanh_out);
  append_cast_macros(o, names);
  append_forward(o, names, net, tanh_out);
  if (commands) append_control(o, names);
  o += "#undef " + P + "_TO_F32_\n#undef " + P + "_TO_F64_\n\n";
  o += "#endif /* " + names.guard + " */\n";
  return o;
}

}  // namespace skyforge::actor
