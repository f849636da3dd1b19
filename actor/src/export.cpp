#include "skyforge/actor/export.h"

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

#include "skyforge/actor/snapshot.h"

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

// The layout the snapshot's env flags give (sim/env.h), checked against the network's input count.
std::string observation_note(const config::PolicySnapshot& s, int obs_dim) {
  const int expected = (s.observe_acceleration() ? 13 : 10) + (s.observe_last_action() ? 3 : 0) +
                       (s.observe_fine_error() ? 3 : 0);
  if (expected != obs_dim) return " *   " + std::to_string(obs_dim) + " values (not one of the simulator's layouts).\n";
  std::string o = " *   [";
  o += s.observe_acceleration() ? "a_x, a_y, a_z, " : "";
  o += "dx, dy, dz, v_x, v_y, v_z, roll, pitch, yaw, z";
  if (s.observe_last_action()) o += ", a_roll, a_pitch, a_thrust";
  if (s.observe_fine_error()) o += ",\n *    tanh(dx/s), tanh(dy/s), tanh(dz/s)";
  o += "]\n";
  if (s.observe_acceleration()) o += " *   a: world kinematic acceleration (m/s^2),\n";
  o += " *   d = p_target - p (m), v: world velocity (m/s), roll, pitch, yaw: ZYX Euler angles\n"
       " *   (rad), z: height (m)";
  if (s.observe_last_action()) o += ",\n *   a_*: the previous output of this policy, each clamped to [-1, 1]";
  if (s.observe_fine_error()) o += ",\n *   s = " + fmt_num(s.fine_error_scale()) + " m (env.fine_error_scale)";
  return o + ".\n";
}

bool governed(const config::PolicySnapshot& s) {
  return s.cruise_speed() > 0 && s.speed_governor_rate() > 0 && s.governor_dt() > 0;
}

std::string action_note(const config::PolicySnapshot& s, int action_dim, bool tanh_out) {
  std::string o;
  if (action_dim == 3) {
    const bool recorded = s.has_max_tilt_command();
    const std::string tilt = recorded ? fmt_num(s.max_tilt_command()) + " rad" : "max_tilt";
    o = " *   [roll, pitch, thrust], normalised to [-1, 1] (docs/SIMULATOR.md). Clamp each to [-1, 1],\n";
    if (s.tilt_disc())
      o += " *   then map (roll, pitch) from the square onto the unit disc along rays: multiply both\n"
           " *   by max(|roll|, |pitch|) / hypot(roll, pitch); then times " + tilt + " (the thrust axis\n"
           " *   never tilts more than that);\n";
    else
      o += " *   then roll, pitch times " + tilt + ";\n";
    const std::string tmax = recorded ? fmt_num(s.max_thrust_command()) + " N" : "max_thrust";
    if (s.thrust_hover_centered())
      o += " *   thrust a -> H (1 + a) for a <= 0, H + a (" + tmax + " - H) for a > 0, H = " + fmt_num(s.hover_thrust()) +
           " N\n *   (the dry airframe's hover thrust); yaw rate held at 0.\n";
    else
      o += " *   thrust a -> 0.5 (a + 1) " + tmax + "; yaw rate held at 0.\n";
  } else {
    o = " *   " + std::to_string(action_dim) + " values (not the simulator's 3-value layout).\n";
  }
  if (action_dim == 3 && s.has_max_tilt_command()) {
    o += " *   The C header's *_command() does all of this";
    if (governed(s))
      o += ", then the speed governor the policy was trained\n *   with (sim/speed_governor.h): the speed stays at most " +
           fmt_num(s.cruise_speed()) + " m/s (barrier rate " + fmt_num(s.speed_governor_rate()) +
           " /s);\n *   it needs the observation and the current mass";
    o += ".\n";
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
       observation_note(s, obs_dim) + " * Action (" + std::to_string(net.outputs()) + " floats):\n" +
       action_note(s, net.outputs(), tanh_out) +
       " *\n"
       " * Usage: float obs[" + n.P + "_OBS_DIM], action[" + n.P + "_ACTION_DIM];  " + n.prefix +
       "_forward(obs, action);\n"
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

// PREFIX_command(): the policy's action as a flight command, computed as the simulator computes
// it (sim/env.cpp EnvModel::command: clamp, the tilt disc, the tilt and thrust scaling, then the
// speed governor of sim/speed_governor.cpp, step for step), in double.
void append_command(std::string& o, const HeaderNames& n, const config::PolicySnapshot& s) {
  const std::string& p = n.prefix;
  const std::string F64 = n.P + "_TO_F64_", F32 = n.P + "_TO_F32_";
  const double t_max = s.max_thrust_command();
  const double hover = std::min(s.hover_thrust(), t_max);
  const int off = s.observe_acceleration() ? 0 : 3;  // the observation's indices shift without accelerations
  const auto at = [&](int full) { return "obs[" + std::to_string(full - off) + "]"; };
  o += "/* obs: the observation the action was computed from (its velocity and attitude); action:\n"
       " * this policy's output; mass: the current total mass (kg; airframe + material). command:\n"
       " * roll, pitch (rad), yaw rate (rad/s, always 0), collective thrust (N), as the simulator\n"
       " * flies them. */\n";
  o += "static inline void " + p + "_command(const float obs[" + n.P + "_OBS_DIM], const float action[3], float mass,\n"
       "    float command[4]) {\n"
       "  double a[3], roll, pitch, thrust;\n"
       "  int i;\n"
       "  for (i = 0; i < 3; ++i) {\n"
       "    const double x = " + F64 + "(action[i]);\n"
       "    a[i] = x != x ? 0.0 : (x < -1.0 ? -1.0 : (x > 1.0 ? 1.0 : x));\n"
       "  }\n";
  if (s.tilt_disc())
    o += "  {\n"
         "    const double r = hypot(a[0], a[1]);\n"
         "    if (r > 0.0) {\n"
         "      const double k = fmax(fabs(a[0]), fabs(a[1])) / r;\n"
         "      a[0] *= k;\n"
         "      a[1] *= k;\n"
         "    }\n"
         "  }\n";
  o += "  roll = " + double_literal(s.max_tilt_command()) + " * a[0];\n"
       "  pitch = " + double_literal(s.max_tilt_command()) + " * a[1];\n";
  if (s.thrust_hover_centered())
    o += "  thrust = a[2] <= 0.0 ? " + double_literal(hover) + " * (1.0 + a[2]) : " + double_literal(hover) + " + a[2] * " +
         double_literal(t_max - hover) + ";\n";
  else
    o += "  thrust = 0.5 * (a[2] + 1.0) * " + double_literal(t_max) + ";\n";
  if (governed(s)) {
    const double tilt = std::min(s.max_tilt_command(), 1.5707963267948966 - 1e-9);
    const double gamma = std::min(1.0, s.speed_governor_rate() * s.governor_dt());
    const std::string T = double_literal(t_max);
    o += "  {\n"
         "    /* Speed governor: the velocity after one control period, v_next = c + k T b (thrust T\n"
         "     * along b), must stay within radius r: r^2 = gamma v_max^2 + (1 - gamma) |v|^2. */\n"
         "    const double dt = " + double_literal(s.governor_dt()) + ", g = " + double_literal(s.gravity()) +
         ", m = " + F64 + "(mass);\n"
         "    const double v[3] = {" + F64 + "(" + at(6) + "), " + F64 + "(" + at(7) + "), " + F64 + "(" + at(8) + ")};\n"
         "    const double r_now = " + F64 + "(" + at(9) + "), p_now = " + F64 + "(" + at(10) + "), yaw = " + F64 + "(" +
         at(11) + ");\n"
         "    const double v2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];\n"
         "    const double cy = cos(yaw), sy = sin(yaw);\n"
         "    if (v2 < 1e300 && r_now == r_now && p_now == p_now && m > 0.0) {\n"
         "      const double kd = -(" + double_literal(s.drag_linear()) + " + " + double_literal(s.drag_quadratic()) +
         " * sqrt(v2));\n"
         "      const double k = dt / m;\n"
         "      const double r2 = " + double_literal(gamma * s.cruise_speed() * s.cruise_speed()) + " + " +
         double_literal(1.0 - gamma) + " * v2;\n"
         "      double c[3], bn[3], f[3], bx, by, bz, q, nn, lo_n, hi_n, lo_o, hi_o, lo, hi;\n"
         "      int cmd_ok, now_ok;\n"
         "      c[0] = v[0] + dt * (kd * v[0] / m);\n"
         "      c[1] = v[1] + dt * (kd * v[1] / m);\n"
         "      c[2] = v[2] + dt * (kd * v[2] / m - g);\n"
         "      /* thrust direction now (the loop below lags) and commanded, in the world */\n"
         "      bx = cos(r_now) * sin(p_now); by = -sin(r_now); bz = cos(r_now) * cos(p_now);\n"
         "      bn[0] = cy * bx - sy * by; bn[1] = sy * bx + cy * by; bn[2] = bz;\n"
         "      bx = cos(roll) * sin(pitch); by = -sin(roll); bz = cos(roll) * cos(pitch);\n"
         "      f[0] = thrust * (cy * bx - sy * by); f[1] = thrust * (sy * bx + cy * by); f[2] = thrust * bz;\n"
         "      nn = 0.0; q = 0.0;\n"
         "      for (i = 0; i < 3; ++i) {\n"
         "        const double x = c[i] + k * f[i], y = c[i] + k * thrust * bn[i];\n"
         "        nn += x * x;\n"
         "        q += y * y;\n"
         "      }\n"
         "      cmd_ok = nn <= r2;\n"
         "      now_ok = q <= r2;\n"
         "      if (!(cmd_ok && now_ok)) {\n"
         "        if (!cmd_ok) {\n"
         "          /* v_next onto the sphere of radius r, then back into the envelope */\n"
         "          const double scale = sqrt(r2 / nn);\n"
         "          double f_xy, max_xy, fx, fy;\n"
         "          for (i = 0; i < 3; ++i) f[i] = ((c[i] + k * f[i]) * scale - c[i]) / k;\n"
         "          f[2] = f[2] < 0.0 ? 0.0 : (f[2] > " + T + " ? " + T + " : f[2]);\n"
         "          f_xy = hypot(f[0], f[1]);\n"
         "          max_xy = fmin(f[2] * " + double_literal(std::tan(tilt)) + ", sqrt(fmax(0.0, " +
         double_literal(t_max * t_max) + " - f[2] * f[2])));\n"
         "          if (f_xy > max_xy) {\n"
         "            f[0] *= max_xy / f_xy;\n"
         "            f[1] *= max_xy / f_xy;\n"
         "          }\n"
         "          fx = cy * f[0] + sy * f[1];\n"
         "          fy = -sy * f[0] + cy * f[1];\n"
         "          pitch = atan2(fx, f[2]);\n"
         "          roll = atan2(-fy, hypot(fx, f[2]));\n"
         "          thrust = sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2]);\n"
         "        }\n"
         "        /* the thrusts that keep v_next inside along the present direction, and along the\n"
         "         * new one: keep the thrust in both, else in the present one's, else the slowest */\n"
         "        " + p + "_thrusts_inside_(c, k, bn, r2, &lo_n, &hi_n);\n"
         "        if (!(thrust >= lo_n && thrust <= hi_n)) {\n"
         "          double bo[3];\n"
         "          if (thrust > 0.0) {\n"
         "            bx = cos(roll) * sin(pitch); by = -sin(roll); bz = cos(roll) * cos(pitch);\n"
         "            bo[0] = thrust * (cy * bx - sy * by) / thrust;\n"
         "            bo[1] = thrust * (sy * bx + cy * by) / thrust;\n"
         "            bo[2] = thrust * bz / thrust;\n"
         "          } else {\n"
         "            for (i = 0; i < 3; ++i) bo[i] = bn[i];\n"
         "          }\n"
         "          " + p + "_thrusts_inside_(c, k, bo, r2, &lo_o, &hi_o);\n"
         "          lo = fmax(lo_n, lo_o);\n"
         "          hi = fmin(fmin(hi_n, hi_o), " + T + ");\n"
         "          if (lo <= hi) {\n"
         "            thrust = thrust < lo ? lo : (thrust > hi ? hi : thrust);\n"
         "          } else if (lo_n <= hi_n && lo_n <= " + T + ") {\n"
         "            hi = fmin(hi_n, " + T + ");\n"
         "            thrust = thrust < lo_n ? lo_n : (thrust > hi ? hi : thrust);\n"
         "          } else {\n"
         "            const double t = -(c[0] * bn[0] + c[1] * bn[1] + c[2] * bn[2]) / k;\n"
         "            thrust = t < 0.0 ? 0.0 : (t > " + T + " ? " + T + " : t);\n"
         "          }\n"
         "        }\n"
         "      }\n"
         "    }\n"
         "  }\n";
  } else {
    o += "  (void)obs;\n  (void)mass;\n";
  }
  o += "  command[0] = " + F32 + "(roll);\n"
       "  command[1] = " + F32 + "(pitch);\n"
       "  command[2] = 0.0f;\n"
       "  command[3] = " + F32 + "(thrust);\n"
       "}\n\n";
}

// The helper the governor in PREFIX_command() uses: the thrusts T >= 0 with |c + k T b| <= r,
// [lo, hi] (lo > hi when there are none), as sim/speed_governor.cpp computes them.
void append_thrusts_inside(std::string& o, const HeaderNames& n) {
  o += "static inline void " + n.prefix + "_thrusts_inside_(const double c[3], double k, const double b[3], double r2,\n"
       "    double* lo, double* hi) {\n"
       "  const double beta = c[0] * b[0] + c[1] * b[1] + c[2] * b[2];\n"
       "  const double disc = beta * beta - (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]) + r2;\n"
       "  if (disc < 0.0) {\n"
       "    *lo = 1.0;\n"
       "    *hi = 0.0;\n"
       "  } else {\n"
       "    const double root = sqrt(disc);\n"
       "    *lo = fmax(0.0, (-beta - root) / k);\n"
       "    *hi = (-beta + root) / k;\n"
       "  }\n"
       "}\n\n";
}

}  // namespace

std::string describe_observation(const config::PolicySnapshot& s, int obs_dim) {
  return strip_comment_margin(observation_note(s, obs_dim));
}

std::string describe_action(const config::PolicySnapshot& s, int action_dim, bool tanh_out) {
  return strip_comment_margin(action_note(s, action_dim, tanh_out));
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
  append_header_comment(o, s, names, net, tanh_out);
  append_guard_and_sizes(o, names, net);
  append_normaliser(o, names, policy);
  append_layer_arrays(o, names, net, tanh_out);
  append_cast_macros(o, names);
  append_forward(o, names, net, tanh_out);
  if (net.outputs() == 3 && s.has_max_tilt_command()) {
    if (governed(s)) append_thrusts_inside(o, names);
    append_command(o, names, s);
  }
  o += "#undef " + P + "_TO_F32_\n#undef " + P + "_TO_F64_\n\n";
  o += "#endif /* " + names.guard + " */\n";
  return o;
}

}  // namespace skyforge::actor
