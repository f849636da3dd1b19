// Policy export: the generated C header, compiled as C99 and as C++17 by the system compilers
// and run on random observations, must reproduce actor::Policy::act; its literals must give back
// the snapshot's parameters bit for bit; bad prefixes and bad snapshots are rejected; the
// skyforge_export CLI writes the same header and exits 2 on bad input.
#include "skyforge/actor/export.h"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "skyforge/actor/policy.h"
#include "skyforge/actor/snapshot.h"
#include "skyforge/common/config.h"
#include "skyforge/common/rng.h"
#include "skyforge/sim/env.h"
#include "export_test_util.h"

#ifndef SKYFORGE_CC
#error "SKYFORGE_CC (the C compiler) must be defined by the build"
#endif
#ifndef SKYFORGE_CXX
#error "SKYFORGE_CXX (the C++ compiler) must be defined by the build"
#endif
#ifndef SKYFORGE_EXPORT_BIN
#error "SKYFORGE_EXPORT_BIN (the skyforge_export binary) must be defined by the build"
#endif
#ifndef SKYFORGE_FLIGHT_COMMAND_H
#error "SKYFORGE_FLIGHT_COMMAND_H (the path of flight_command.h) must be defined by the build"
#endif

namespace skyforge::actor {
namespace {

namespace fs = std::filesystem;
using namespace export_test;

// Its name must stay inside the header's comment.
constexpr const char* kHostileName = "export test */ #include <evil.h>\n";

constexpr const char* kPrefix = "tp";
constexpr double kTolerance = 1e-5;



// 200 raw observations (obs_dim each): 150 within +-3 std of the normaliser's mean, 50 far
// outside (5 to 1000 std away), where the C code must match the reference just as well.
std::vector<float> random_observations(const config::PolicySnapshot& s, std::size_t n,
                                       std::uint64_t seed) {
  Rng rng(seed);
  const int d = s.layer_sizes(0);
  std::vector<float> obs(n * static_cast<std::size_t>(d));
  for (std::size_t j = 0; j < n; ++j)
    for (int i = 0; i < d; ++i) {
      double z = rng.uniform(-3.0, 3.0);
      if (j >= 150)
        z = (rng.uniform01() < 0.5 ? -1.0 : 1.0) *
            std::exp(rng.uniform(std::log(5.0), std::log(1000.0)));
      obs[j * static_cast<std::size_t>(d) + static_cast<std::size_t>(i)] =
          static_cast<float>(s.norm_mean(i) + z * s.norm_std(i));
    }
  return obs;
}

// A driver that includes the header. `run N FILE`: N observations from FILE, prints actions.
// `params`: prints every weight and bias (row-major, layer by layer) and the normaliser.
std::string driver_source(int layers) {
  std::string p = kPrefix, P = "TP";
  std::string src =
      "#include <stdio.h>\n#include <string.h>\n#include \"policy.h\"\n"
      "#ifdef __cplusplus\n#define D_(x) static_cast<double>(x)\n#define I_(x) "
      "static_cast<int>(x)\n"
      "#else\n#define D_(x) ((double)(x))\n#define I_(x) ((int)(x))\n#endif\n"
      "int main(int argc, char** argv) {\n"
      "  int i, j, k, n;\n"
      "  if (argc == 2 && strcmp(argv[1], \"params\") == 0) {\n"
      "    for (i = 0; i < " +
      P + "_OBS_DIM; ++i) printf(\"%.17g %.17g\\n\", " + p + "_norm_mean[i], " + p +
      "_norm_std[i]);\n";
  for (int l = 0; l < layers; ++l) {
    const std::string w = p + "_w" + std::to_string(l), b = p + "_b" + std::to_string(l);
    src += "    for (i = 0; i < I_(sizeof " + w + " / sizeof " + w +
           "[0]); ++i)\n"
           "      for (j = 0; j < I_(sizeof " +
           w + "[0] / sizeof " + w + "[0][0]); ++j) printf(\"%.9g\\n\", D_(" + w +
           "[i][j]));\n"
           "    for (i = 0; i < I_(sizeof " +
           b + " / sizeof " + b + "[0]); ++i) printf(\"%.9g\\n\", D_(" + b + "[i]));\n";
  }
  src +=
      "    return 0;\n"
      "  }\n"
      "  if (argc != 4 || strcmp(argv[1], \"run\") != 0 || sscanf(argv[2], \"%d\", &n) != 1) "
      "return 64;\n"
      "  {\n"
      "    FILE* f = fopen(argv[3], \"r\");\n"
      "    if (!f) return 65;\n"
      "    for (k = 0; k < n; ++k) {\n"
      "      float obs[" +
      P + "_OBS_DIM], action[" + P +
      "_ACTION_DIM];\n"
      "      for (i = 0; i < " +
      P +
      "_OBS_DIM; ++i)\n"
      "        if (fscanf(f, \"%f\", &obs[i]) != 1) return 66;\n"
      "      " +
      p +
      "_forward(obs, action);\n"
      "      for (i = 0; i < " +
      P + "_ACTION_DIM; ++i) printf(i + 1 < " + P +
      "_ACTION_DIM ? \"%.9g \" : \"%.9g\\n\", D_(action[i]));\n"
      "    }\n"
      "    fclose(f);\n"
      "  }\n"
      "  return 0;\n"
      "}\n";
  return src;
}

std::vector<double> parse_numbers(const std::string& text) {
  std::vector<double> v;
  std::istringstream in(text);
  std::string tok;
  while (in >> tok) v.push_back(std::strtod(tok.c_str(), nullptr));
  return v;
}

// The policy in double precision throughout (the normalised input rounded to float as in
// Policy::act): how far the float32 implementations are from the exact result.
std::vector<double> forward_double(const Policy& policy, std::span<const float> obs) {
  const nn::Mlp& m = policy.network();
  std::vector<double> x(obs.size());
  for (std::size_t i = 0; i < obs.size(); ++i)
    x[i] = static_cast<float>((static_cast<double>(obs[i]) - policy.mean()[i]) / policy.std()[i]);
  for (int l = 0; l < m.num_layers(); ++l) {
    const auto in = static_cast<std::size_t>(m.layer_in(l)),
               out = static_cast<std::size_t>(m.layer_out(l));
    std::vector<double> y(out);
    for (std::size_t r = 0; r < out; ++r) {
      double s = m.params()[m.bias_offset(l) + r];
      for (std::size_t c = 0; c < in; ++c)
        s += static_cast<double>(m.params()[m.weight_offset(l) + r + c * out]) * x[c];
      const bool last = l == m.num_layers() - 1;
      y[r] = !last ? std::max(s, 0.0) : (m.spec().output == nn::Output::kTanh ? std::tanh(s) : s);
    }
    x = std::move(y);
  }
  return x;
}

class ExportTest : public TempDirTest {
 protected:
  const char* prefix() const override { return "skyforge_export_"; }

  // Compiles driver.c against policy.h with `compiler` and `flags`; returns the binary.
  fs::path compile(const std::string& compiler, const std::string& flags, const std::string& name) {
    const fs::path bin = dir_ / name;
    const fs::path log = dir_ / (name + ".log");
    const std::string cmd = "cd '" + dir_.string() + "' && '" + compiler + "' " + flags +
                            " driver.c -o '" + bin.string() + "' -lm";
    const int rc = run(cmd, log);
    EXPECT_EQ(rc, 0) << cmd << "\n" << read_text(log);
    return bin;
  }

  // The header's forward pass on `obs` vs Policy::act (batched, and one observation at a time
  // as a flight controller calls it) and vs the exact (double) result. Fails outputs beyond
  // tolerance(); returns the max abs differences.
  struct Diff {
    double in_range = 0, far = 0, exact = 0, reference_exact = 0;
  };
  Diff compare(const fs::path& bin, const config::PolicySnapshot& s,
               const std::vector<float>& obs) {
    const auto d = static_cast<std::size_t>(s.layer_sizes(0));
    const auto a = static_cast<std::size_t>(s.layer_sizes(s.layer_sizes_size() - 1));
    const std::size_t n = obs.size() / d;
    std::string text;
    char buf[32];
    for (std::size_t k = 0; k < obs.size(); ++k) {
      std::snprintf(buf, sizeof buf, "%.9g%c", static_cast<double>(obs[k]),
                    (k + 1) % d ? ' ' : '\n');
      text += buf;
    }
    write_text(dir_ / "obs.txt", text);
    const fs::path out = dir_ / (bin.filename().string() + ".out");
    const int rc = run("'" + bin.string() + "' run " + std::to_string(n) + " '" +
                           (dir_ / "obs.txt").string() + "'",
                       out);
    EXPECT_EQ(rc, 0) << read_text(out);
    const std::vector<double> got = parse_numbers(read_text(out));
    EXPECT_EQ(got.size(), n * a);
    if (got.size() != n * a) return {INFINITY, INFINITY, INFINITY, INFINITY};

    Policy policy = policy_from_snapshot(s);
    std::vector<float> batched(n * a), single(a);
    policy.act(obs, n, batched);
    Diff diff;
    int failures = 0;
    for (std::size_t j = 0; j < n; ++j) {
      const auto o = std::span<const float>(obs).subspan(j * d, d);
      policy.act(o, 1, single);
      const std::vector<double> exact = forward_double(policy, o);
      // Float32 rounding grows with the size of the normalised input: 1e-5 within +-3 std,
      // scaled by |z|max / 3 beyond (and by the output's size for a linear output).
      double zmax = 0;
      for (std::size_t i = 0; i < d; ++i)
        zmax = std::max(zmax,
                        std::abs((static_cast<double>(o[i]) - policy.mean()[i]) / policy.std()[i]));
      const bool far = zmax > 3.0;
      for (std::size_t i = 0; i < a; ++i) {
        const double c = got[j * a + i],
                     e = std::max(std::abs(c - batched[j * a + i]), std::abs(c - single[i]));
        const double tol = kTolerance * std::max({1.0, zmax / 3.0, std::abs(exact[i])});
        (far ? diff.far : diff.in_range) = std::max(far ? diff.far : diff.in_range, e);
        diff.exact = std::max(diff.exact, std::abs(c - exact[i]));
        diff.reference_exact =
            std::max({diff.reference_exact, std::abs(static_cast<double>(single[i]) - exact[i]),
                      std::abs(static_cast<double>(batched[j * a + i]) - exact[i])});
        if (!(e <= tol && std::abs(c - exact[i]) <= tol) && ++failures <= 10)
          ADD_FAILURE() << bin.filename() << " observation " << j << " (|z|max " << zmax
                        << ") action " << i << ": C " << c << ", Policy::act " << batched[j * a + i]
                        << " (batched) " << single[i] << " (one), exact " << exact[i]
                        << ", tolerance " << tol;
      }
    }
    return diff;
  }

  // Exports, compiles as C99 and C++17 (strict warnings), checks the literals and the forward
  // pass.
  void roundtrip(const Net& net, std::uint64_t seed) {
    const config::PolicySnapshot s = random_snapshot(net, seed, kHostileName);
    const std::string header = export_c_header(s, kPrefix);
    write_text(dir_ / "policy.h", header);
    const int layers = static_cast<int>(net.hidden.size()) + 1;
    write_text(dir_ / "driver.c", driver_source(layers));

    // Self-contained: the only include is <math.h>; no allocation. The snapshot's text (the
    // experiment name holds "*/ #include") stays inside the leading comment.
    std::size_t includes = 0;
    for (std::size_t p = header.find("\n#include"); p != std::string::npos;
         p = header.find("\n#include", p + 1))
      ++includes;
    EXPECT_EQ(includes, 1u);
    EXPECT_NE(header.find("\n#include <math.h>\n"), std::string::npos);
    EXPECT_EQ(header.find("*/"), header.find(" */\n#ifndef TP_H_\n") + 1);
    EXPECT_EQ(header.find("malloc"), std::string::npos);
    EXPECT_NE(header.find("#define TP_OBS_DIM " + std::to_string(net.inputs) + "\n"),
              std::string::npos);
    EXPECT_NE(header.find("#define TP_ACTION_DIM " + std::to_string(net.outputs) + "\n"),
              std::string::npos);
    EXPECT_NE(header.find("raw observation as the simulator produces it; normalised inside"),
              std::string::npos);

    const std::string strict =
        "-O2 -Wall -Wextra -Werror -pedantic -Wshadow -Wconversion -Wdouble-promotion";
    const fs::path c_bin = compile(SKYFORGE_CC, "-std=c99 -x c " + strict, "driver_c");
    const fs::path cxx_bin =
        compile(SKYFORGE_CXX, "-std=c++17 -x c++ -Wold-style-cast " + strict, "driver_cxx");
    if (::testing::Test::HasFailure()) return;

    // Literals round-trip: the compiled arrays hold exactly the snapshot's values.
    const fs::path params_out = dir_ / "params.out";
    EXPECT_EQ(run("'" + c_bin.string() + "' params", params_out), 0);
    const std::vector<double> vals = parse_numbers(read_text(params_out));
    const Policy policy = policy_from_snapshot(s);
    const nn::Mlp& m = policy.network();
    std::vector<double> want;
    for (int i = 0; i < net.inputs; ++i) {
      want.push_back(s.norm_mean(i));
      want.push_back(s.norm_std(i));
    }
    for (int l = 0; l < m.num_layers(); ++l) {
      const auto out = static_cast<std::size_t>(m.layer_out(l));
      for (std::size_t r = 0; r < out; ++r)
        for (std::size_t c = 0; c < static_cast<std::size_t>(m.layer_in(l)); ++c)
          want.push_back(m.params()[m.weight_offset(l) + r + c * out]);
      for (std::size_t r = 0; r < out; ++r) want.push_back(m.params()[m.bias_offset(l) + r]);
    }
    EXPECT_EQ(vals.size(), want.size());
    std::size_t mismatches = 0;
    // The normaliser is printed with %.17g (exact for a double), weights with %.9g (exact once
    // read back as a float).
    const std::size_t n_norm = 2 * static_cast<std::size_t>(net.inputs);
    for (std::size_t i = 0; i < std::min(vals.size(), want.size()); ++i)
      mismatches += i < n_norm ? vals[i] != want[i]
                               : static_cast<float>(vals[i]) != static_cast<float>(want[i]);
    EXPECT_EQ(mismatches, 0u) << "literals that did not round-trip";

    const std::vector<float> obs = random_observations(s, 200, seed + 1);
    const Diff dc = compare(c_bin, s, obs);
    const Diff dcxx = compare(cxx_bin, s, obs);
    // In the normaliser's range the plain 1e-5 bound holds for every output.
    EXPECT_LE(dc.in_range, kTolerance) << "C99 build";
    EXPECT_LE(dcxx.in_range, kTolerance) << "C++17 build";
    std::string arch = std::to_string(net.inputs);
    for (int h : net.hidden) arch += "-" + std::to_string(h);
    arch +=
        "-" + std::to_string(net.outputs) + (net.output == nn::Output::kTanh ? " tanh" : " linear");
    for (const auto& [name, r] : {std::pair{"C99  ", dc}, std::pair{"C++17", dcxx}})
      std::printf(
          "  %-16s %s: max |C - Policy::act| %.3g within 3 std, %.3g far outside; max |C - exact| "
          "%.3g "
          "(Policy::act: %.3g)\n",
          arch.c_str(), name, r.in_range, r.far, r.exact, r.reference_exact);
  }
};

// The header's flight command, compiled as C99 and C++17 with strict warnings, against the
// simulator's: PREFIX_command() (an action and the observation it was taken on) against
// EnvModel::command on random observations and actions (some out of range or NaN), and the
// state-level PREFIX_control() against the simulator's own controller (EnvModel::observe,
// Policy::act, EnvModel::command, the history the env keeps) along random trajectories. The
// Skyforge arm (heading frame, acceleration actions against the disturbance estimate, the rate
// limit, the governor) and the paper arm (world frame, per-axis tilt, linear thrust, nothing
// else).
class ExportCommandTest : public ExportTest {
 protected:
  static config::Experiment arm_config(const std::string& arm) {
    return resolve_experiment("", "export_test", {"arm: " + arm});
  }

  // Writes policy.h for a random network with the arm's flight command, compiles `driver` both
  // ways; returns the two binaries (empty on failure).
  std::vector<fs::path> build(const config::Experiment& cfg, const std::string& driver, std::uint64_t seed,
                              config::PolicySnapshot* snapshot) {
    const sim::EnvModel model(cfg);
    config::PolicySnapshot s = random_snapshot({model.obs_dim(), {16}, 3, nn::Output::kTanh}, seed, "command test");
    // A normaliser around the simulator's own, so the policy's outputs vary over the envelope.
    for (int i = 0; i < model.obs_dim(); ++i) {
      s.set_norm_mean(i, model.norm_mean()[static_cast<std::size_t>(i)]);
      s.set_norm_std(i, model.norm_std()[static_cast<std::size_t>(i)]);
    }
    set_env_fields(cfg, s);
    if (snapshot) *snapshot = s;
    write_text(dir_ / "policy.h", export_c_header(s, kPrefix));
    write_text(dir_ / "driver.c", driver);
    const std::string strict = "-O2 -Wall -Wextra -Werror -pedantic -Wshadow -Wconversion -Wdouble-promotion";
    const fs::path c_bin = compile(SKYFORGE_CC, "-std=c99 -x c " + strict, "cmd_c");
    const fs::path cxx_bin = compile(SKYFORGE_CXX, "-std=c++17 -x c++ -Wold-style-cast " + strict, "cmd_cxx");
    if (::testing::Test::HasFailure()) return {};
    return {c_bin, cxx_bin};
  }

  // Runs each binary on `input`; compares its numbers with `want` (4 per line) within tol.
  void expect_outputs(const std::vector<fs::path>& bins, const std::string& input, const std::vector<double>& want,
                      double tol, const std::string& what) {
    write_text(dir_ / "in.txt", input);
    for (const fs::path& bin : bins) {
      const fs::path out = dir_ / (bin.filename().string() + ".out");
      EXPECT_EQ(run("'" + bin.string() + "' < '" + (dir_ / "in.txt").string() + "'", out), 0) << read_text(out);
      const std::vector<double> got = parse_numbers(read_text(out));
      ASSERT_EQ(got.size(), want.size()) << what << " " << bin;
      int bad = 0;
      double worst = 0;
      for (std::size_t j = 0; j < want.size(); ++j) {
        const double e = std::abs(got[j] - want[j]);
        worst = std::max(worst, e);
        if (!(e <= tol * std::max(1.0, std::abs(want[j]))) && ++bad <= 10)
          ADD_FAILURE() << what << " " << bin.filename() << " line " << j / 4 << " component " << j % 4 << ": C "
                        << got[j] << ", simulator " << want[j];
      }
      std::printf("  %s %s: %zu commands, max |C - simulator| %.3g\n", what.c_str(), bin.filename().c_str(),
                  want.size() / 4, worst);
    }
  }

  // PREFIX_command() on n random observations; returns how many commands the governor changed.
  int check_command(const std::string& arm, int n, std::uint64_t seed) {
    const config::Experiment cfg = arm_config(arm);
    config::Experiment ungoverned = cfg;
    ungoverned.mutable_env()->set_speed_governor_rate(0);
    const sim::EnvModel model(cfg), free_model(ungoverned);
    const auto bins = build(cfg,
                            "#include <stdio.h>\n#include \"policy.h\"\n"
                            "#ifdef __cplusplus\n#define D_(x) static_cast<double>(x)\n#else\n#define D_(x) ((double)(x))\n#endif\n"
                            "int main(void) {\n"
                            "  float obs[TP_OBS_DIM], action[3], mass, command[4];\n"
                            "  int i;\n"
                            "  for (;;) {\n"
                            "    for (i = 0; i < TP_OBS_DIM; ++i)\n"
                            "      if (scanf(\"%f\", &obs[i]) != 1) return 0;\n"
                            "    for (i = 0; i < 3; ++i)\n"
                            "      if (scanf(\"%f\", &action[i]) != 1) return 66;\n"
                            "    if (scanf(\"%f\", &mass) != 1) return 66;\n"
                            "    tp_command(obs, action, mass, command);\n"
                            "    printf(\"%.9g %.9g %.9g %.9g\\n\", D_(command[0]), D_(command[1]), D_(command[2]), D_(command[3]));\n"
                            "  }\n"
                            "}\n",
                            seed, nullptr);
    if (bins.empty()) return 0;
    Rng rng(seed);
    std::string input;
    std::vector<double> want;
    int governed = 0;
    char buf[40];
    auto at = [&](int slot) { return model.obs_index(slot); };
    for (int j = 0; j < n; ++j) {
      sim::EnvState st;
      std::fill(st.obs.begin(), st.obs.end(), 0.0f);
      for (int i = 0; i < model.obs_dim(); ++i)
        st.obs[static_cast<std::size_t>(i)] = static_cast<float>(model.norm_mean()[static_cast<std::size_t>(i)] +
                                                                 rng.uniform(-2, 2) * model.norm_std()[static_cast<std::size_t>(i)]);
      // Speeds around the bound (and far above it), attitudes within the envelope and beyond.
      const double speed = j % 5 == 0 ? rng.uniform(0, 6) : rng.uniform(1.5, 2.5);
      sim::Vec3 dir(rng.normal(), rng.normal(), rng.normal());
      const sim::Vec3 v = speed * dir.normalized();
      for (int i = 0; i < 3; ++i) st.obs[static_cast<std::size_t>(at(sim::kObsVx) + i)] = static_cast<float>(v[i]);
      st.obs[static_cast<std::size_t>(at(sim::kObsRoll))] = static_cast<float>(rng.uniform(-0.8, 0.8));
      st.obs[static_cast<std::size_t>(at(sim::kObsPitch))] = static_cast<float>(rng.uniform(-0.8, 0.8));
      if (at(sim::kObsYaw) >= 0) st.obs[static_cast<std::size_t>(at(sim::kObsYaw))] = static_cast<float>(rng.uniform(-3.1, 3.1));
      std::array<float, 3> action;
      for (auto& a : action) a = static_cast<float>(rng.uniform(-1.3, 1.3));
      if (j % 17 == 3) action[static_cast<std::size_t>(j % 3)] = std::numeric_limits<float>::quiet_NaN();
      st.mass = static_cast<float>(rng.uniform(0.1, 0.15));
      const sim::AttitudeCommand c = model.command(action, st), f = free_model.command(action, st);
      want.insert(want.end(), {c.roll, c.pitch, 0.0, c.thrust});
      governed += c.roll != f.roll || c.pitch != f.pitch || c.thrust != f.thrust;
      for (int i = 0; i < model.obs_dim(); ++i) {
        std::snprintf(buf, sizeof buf, "%.9g ", static_cast<double>(st.obs[static_cast<std::size_t>(i)]));
        input += buf;
      }
      for (float a : action) {
        std::snprintf(buf, sizeof buf, "%.9g ", static_cast<double>(a));
        input += buf;
      }
      std::snprintf(buf, sizeof buf, "%.9g\n", st.mass);
      input += buf;
    }
    expect_outputs(bins, input, want, 1e-6, arm + " _command");
    return governed;
  }

  // PREFIX_control() along `trajectories` random flights of `steps` control periods each: every
  // period a measured state (random walks of position, velocity, acceleration and attitude, the
  // target jumping now and then, the mass draining) goes to both the header and the simulator's
  // controller, which keep their own memory (heading, history, estimate) from the reset on.
  void check_control(const std::string& arm, int trajectories, int steps, std::uint64_t seed) {
    config::Experiment cfg = arm_config(arm);
    // Measurement only: no noise, no latency (the controller sees the state as given).
    for (auto& st : *cfg.mutable_curriculum()->mutable_stage()) {
      st.set_noise_accel(0);
      st.set_noise_position(0);
      st.set_noise_velocity(0);
      st.set_noise_attitude(0);
    }
    const sim::EnvModel model(cfg);
    config::PolicySnapshot snap;
    const auto bins = build(cfg,
                            "#include <stdio.h>\n#include \"policy.h\"\n"
                            "#ifdef __cplusplus\n#define D_(x) static_cast<double>(x)\n#else\n#define D_(x) ((double)(x))\n#endif\n"
                            "int main(void) {\n"
                            "  tp_state s;\n"
                            "  float pos[3], vel[3], acc[3], rpy[3], target[3], mass, command[4];\n"
                            "  int i, n, k;\n"
                            "  while (scanf(\"%d %f\", &n, &mass) == 2) {\n"
                            "    tp_reset(&s, mass);\n"
                            "    for (k = 0; k < n; ++k) {\n"
                            "      for (i = 0; i < 3; ++i) if (scanf(\"%f\", &pos[i]) != 1) return 66;\n"
                            "      for (i = 0; i < 3; ++i) if (scanf(\"%f\", &vel[i]) != 1) return 66;\n"
                            "      for (i = 0; i < 3; ++i) if (scanf(\"%f\", &acc[i]) != 1) return 66;\n"
                            "      for (i = 0; i < 3; ++i) if (scanf(\"%f\", &rpy[i]) != 1) return 66;\n"
                            "      for (i = 0; i < 3; ++i) if (scanf(\"%f\", &target[i]) != 1) return 66;\n"
                            "      if (scanf(\"%f\", &mass) != 1) return 66;\n"
                            "      tp_control(&s, pos, vel, acc, rpy, target, mass, command);\n"
                            "      printf(\"%.9g %.9g %.9g %.9g\\n\", D_(command[0]), D_(command[1]), D_(command[2]), D_(command[3]));\n"
                            "    }\n"
                            "  }\n"
                            "  return 0;\n"
                            "}\n",
                            seed, &snap);
    if (bins.empty()) return;
    Policy policy = policy_from_snapshot(snap);
    Rng rng(seed + 1);
    std::string input;
    std::vector<double> want;
    char buf[48];
    auto f32 = [](double x) { return static_cast<double>(static_cast<float>(x)); };
    auto put = [&](const sim::Vec3& v) {
      for (int i = 0; i < 3; ++i) {
        std::snprintf(buf, sizeof buf, "%.9g ", f32(v[i]));
        input += buf;
      }
    };
    std::vector<float> obs(static_cast<std::size_t>(model.obs_dim()));
    std::array<float, 3> action{};
    for (int t = 0; t < trajectories; ++t) {
      sim::EnvState s;
      s.cond.waypoints = {sim::Vec3(0, 0, 1)};
      s.mass = f32(rng.uniform(0.1, 0.15));
      skyforge_fc_reset(&model.flight(), &s.flight, s.mass);
      std::snprintf(buf, sizeof buf, "%d %.9g\n", steps, s.mass);
      input += buf;
      sim::Vec3 p(rng.uniform(-2, 2), rng.uniform(-2, 2), rng.uniform(0.5, 3)), v = sim::Vec3::Zero(),
          a = sim::Vec3::Zero(), rpy(0, 0, rng.uniform(-3.1, 3.1));
      for (int k = 0; k < steps; ++k) {
        if (k % 20 == 0) s.cond.waypoints[0] = sim::Vec3(rng.uniform(-2, 2), rng.uniform(-2, 2), rng.uniform(0.5, 3));
        for (int i = 0; i < 3; ++i) {
          a[i] = std::clamp(a[i] + rng.uniform(-1.5, 1.5), -6.0, 6.0);
          v[i] = std::clamp(v[i] + 0.04 * a[i], -3.0, 3.0);
          p[i] += 0.04 * v[i];
        }
        rpy[0] = std::clamp(rpy[0] + rng.uniform(-0.08, 0.08), -0.6, 0.6);
        rpy[1] = std::clamp(rpy[1] + rng.uniform(-0.08, 0.08), -0.6, 0.6);
        rpy[2] += rng.uniform(-0.02, 0.02);
        s.mass = f32(s.mass - 1e-4);
        // The simulator's controller, on the float values the header gets.
        sim::VehicleState& m = s.measured;
        for (int i = 0; i < 3; ++i) {
          m.position[i] = f32(p[i]);
          m.velocity[i] = f32(v[i]);
          m.acceleration[i] = f32(a[i]);
          m.euler[i] = f32(rpy[i]);
        }
        s.cond.waypoints[0] = s.cond.waypoints[0].unaryExpr([&](double x) { return f32(x); });
        Rng unused(0);
        model.observe(s, unused, obs);
        policy.act(obs, 1, action);
        const sim::AttitudeCommand c = model.command(action, s);
        const double flown[4] = {c.roll, c.pitch, 0.0, c.thrust};
        skyforge_fc_record(&model.flight(), &s.flight, flown, s.mass);
        want.insert(want.end(), {c.roll, c.pitch, c.yaw, c.thrust});
        put(m.position);
        put(m.velocity);
        put(m.acceleration);
        put(m.euler);
        put(s.cond.waypoints[0]);
        std::snprintf(buf, sizeof buf, "%.9g\n", s.mass);
        input += buf;
      }
    }
    // The network in float (header) and Policy::act differ by ~1e-6; the command follows.
    expect_outputs(bins, input, want, 2e-5, arm + " _control");
  }
};

TEST_F(ExportCommandTest, SkyforgeArmCommandMatchesTheSimulator) {
  const int governed = check_command("SKYFORGE", 3000, 21);
  std::printf("  Skyforge arm: the governor changed %d of 3000 commands\n", governed);
  EXPECT_GT(governed, 500);  // the test exercises the governor, not only the scaling
}

TEST_F(ExportCommandTest, PaperArmCommandIsTheScalingAlone) { EXPECT_EQ(check_command("PAPER", 1000, 22), 0); }

TEST_F(ExportCommandTest, SkyforgeArmControlMatchesTheSimulatorsController) { check_control("SKYFORGE", 40, 60, 23); }

TEST_F(ExportCommandTest, PaperArmControlMatchesTheSimulatorsController) { check_control("PAPER", 10, 40, 24); }

// The header declares the state-level API as specified, and the flight command is the
// simulator's own file, verbatim.
TEST_F(ExportCommandTest, HeaderCarriesTheControlApiAndTheSharedFlightCommand) {
  config::PolicySnapshot s;
  (void)build(arm_config("SKYFORGE"), "int main(void) { return 0; }\n", 25, &s);
  const std::string h = read_text(dir_ / "policy.h");
  EXPECT_NE(h.find("#define TP_CONTROL_API 1\n"), std::string::npos);
  EXPECT_NE(h.find("} tp_state;"), std::string::npos);
  EXPECT_NE(h.find("static inline void tp_reset(tp_state* s, float mass_kg)"), std::string::npos);
  EXPECT_NE(h.find("static inline void tp_control(tp_state* s, const float pos[3], const float vel[3],\n"
                   "    const float acc[3], const float rpy[3], const float target[3], float mass_kg, float command[4])"),
            std::string::npos);
  EXPECT_NE(h.find("static inline void tp_forward("), std::string::npos);
  EXPECT_NE(h.find("static inline void tp_command("), std::string::npos);
  const std::string shared = read_text(fs::path(SKYFORGE_FLIGHT_COMMAND_H));
  ASSERT_GT(shared.size(), 1000u);
  EXPECT_NE(h.find(shared), std::string::npos) << "the header does not carry flight_command.h verbatim";
}

TEST_F(ExportTest, MatchesPolicyAct13Inputs) {
  roundtrip({13, {64, 48}, 3, nn::Output::kTanh}, 11);
}
TEST_F(ExportTest, MatchesPolicyAct10Inputs) {
  roundtrip({10, {64, 48}, 3, nn::Output::kTanh}, 12);
}
TEST_F(ExportTest, MatchesPolicyActPaperSize) {
  roundtrip({13, {400, 300}, 3, nn::Output::kTanh}, 13);
}
TEST_F(ExportTest, MatchesPolicyActLinearOutput) {
  roundtrip({13, {4}, 3, nn::Output::kLinear}, 14);
}
TEST_F(ExportTest, MatchesPolicyActNoHiddenLayer) {
  roundtrip({13, {}, 3, nn::Output::kTanh}, 15);
}

TEST_F(ExportTest, SpecialFloatValuesRoundTrip) {
  config::PolicySnapshot s = random_snapshot({13, {4}, 3, nn::Output::kTanh}, 16, kHostileName);
  // Integers (need a '.' before the 'f'), signed zero, denormals, the extremes snapshots allow
  // (|param| <= 1e6).
  const float special[] = {1.0f, -2.0f, 0.0f, -0.0f, 1e-45f, -1.17549435e-38f, 1e6f, 0.1f, -999999.94f};
  for (std::size_t i = 0; i < std::size(special); ++i)
    s.set_params(static_cast<int>(i), special[i]);
  s.set_norm_mean(0, 0.0);
  s.set_norm_mean(1, -5.0);
  s.set_norm_std(0, 1.0);
  s.set_norm_std(1, 1.0000000000000002e-6);  // just above the smallest std snapshots allow
  write_text(dir_ / "policy.h", export_c_header(s, kPrefix));
  write_text(dir_ / "driver.c", driver_source(2));
  const fs::path bin =
      compile(SKYFORGE_CC, "-std=c99 -x c -O2 -Wall -Wextra -Werror -pedantic", "driver_c");
  ASSERT_FALSE(HasFailure());
  ASSERT_EQ(run("'" + bin.string() + "' params", dir_ / "params.out"), 0);
  const std::vector<double> vals = parse_numbers(read_text(dir_ / "params.out"));
  ASSERT_GE(vals.size(), 26u + 13u);
  EXPECT_EQ(vals[0], 0.0);
  EXPECT_EQ(vals[1], 1.0);
  EXPECT_EQ(vals[2], -5.0);
  EXPECT_EQ(vals[3], 1.0000000000000002e-6);
  // W0 is 4 x 13 column-major in params: params[i] is W0(i % 4, i / 4), row-major index (i % 4) *
  // 13 + i / 4.
  for (std::size_t i = 0; i < std::size(special); ++i) {
    const auto got = static_cast<float>(vals[26 + (i % 4) * 13 + i / 4]);  // %.9g: exact as a float
    EXPECT_EQ(got, special[i]) << "param " << i;
    EXPECT_EQ(std::signbit(got), std::signbit(special[i])) << "param " << i;
  }
}

TEST(Export, RejectsBadPrefix) {
  const config::PolicySnapshot s = random_snapshot({13, {4}, 3, nn::Output::kTanh}, 17, kHostileName);
  for (const std::string& bad :
       std::vector<std::string>{"", "1abc", "a-b", "a b", "_x", "_X", "a__b", "policy.h",
                                "caf\xc3\xa9", std::string(49, 'a'), std::string("a\0b", 3)}) {
    EXPECT_FALSE(is_valid_export_prefix(bad)) << bad;
    EXPECT_THROW(export_c_header(s, bad), std::invalid_argument) << bad;
  }
  for (const std::string& good : std::vector<std::string>{"a", "skyforge_policy", "Policy2",
                                                          "fc_v1_", std::string(48, 'a')}) {
    EXPECT_TRUE(is_valid_export_prefix(good)) << good;
    EXPECT_NO_THROW(export_c_header(s, good)) << good;
  }
}

TEST(Export, RejectsInvalidSnapshots) {
  const config::PolicySnapshot good = random_snapshot({13, {64, 48}, 3, nn::Output::kTanh}, 18, kHostileName);
  auto expect_rejected = [](const config::PolicySnapshot& s, const std::string& why) {
    try {
      export_c_header(s, kPrefix);
      ADD_FAILURE() << "accepted: " << why;
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(why), std::string::npos) << e.what();
    }
  };
  config::PolicySnapshot s = good;
  s.mutable_params()->RemoveLast();
  expect_rejected(s, "parameters, the architecture needs");
  s = good;
  s.add_params(0.5f);
  expect_rejected(s, "parameters, the architecture needs");
  s = good;
  s.set_params(7, NAN);
  expect_rejected(s, "parameter not finite");
  s = good;
  s.set_params(7, 2e6f);
  expect_rejected(s, "beyond 1e6");
  s = good;
  s.set_norm_std(3, 1e-9);
  expect_rejected(s, "normaliser entry 3 invalid");
  s = good;
  s.set_norm_std(3, 0.0);
  expect_rejected(s, "normaliser entry 3 invalid");
  s = good;
  s.mutable_norm_mean()->RemoveLast();
  expect_rejected(s, "normaliser size");
  s = good;
  s.set_output("relu");
  expect_rejected(s, "unknown output activation");
  s = good;
  s.set_schema_version(99);
  expect_rejected(s, "schema_version");
}

// A residual policy (env.residual_base) is a correction to a PID's command: it is exported
// by nobody (the header has no base PID) and flies only under the same base, scale and gains.
TEST(Export, ResidualPoliciesAreRefusedAndFlyOnlyOnTheirBase) {
  config::Experiment res = load_experiment("", {"env { residual_base: BASE_PID_PAYLOAD residual_scale: 0.3 }"});
  config::PolicySnapshot s = random_snapshot({observation_dim(res.env()), {16}, 3, nn::Output::kTanh}, 5, "res");
  set_env_fields(res, s);
  EXPECT_EQ(s.residual_base(), static_cast<int>(config::Env::BASE_PID_PAYLOAD));
  try {
    export_c_header(s, kPrefix);
    ADD_FAILURE() << "a residual policy was exported";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("residual policy"), std::string::npos) << e.what();
  }
  EXPECT_NO_THROW(check_snapshot_fits(s, res, "p"));
  auto refused = [](const config::PolicySnapshot& snap, const config::Experiment& c, const std::string& why) {
    try {
      check_snapshot_fits(snap, c, "p");
      ADD_FAILURE() << "fits: " << why;
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find(why), std::string::npos) << e.what();
    }
  };
  refused(s, without_residual(res), "env.residual_base");
  config::Experiment c = res;
  c.mutable_env()->set_residual_scale(0.5);
  refused(s, c, "env.residual_scale");
  c = res;
  c.mutable_pid_payload()->set_pos_kp(2.0);
  refused(s, c, "base PID gains");
  c = res;
  c.mutable_pid_payload()->set_label("another name");  // the label is not a gain
  EXPECT_NO_THROW(check_snapshot_fits(s, c, "p"));
  // And a plain policy does not fly on a base.
  config::PolicySnapshot plain = s;
  set_env_fields(without_residual(res), plain);
  EXPECT_FALSE(plain.has_residual_base());
  refused(plain, res, "env.residual_base");
}

TEST_F(ExportTest, CliWritesTheHeaderAndRejectsBadInput) {
  const std::string bin = SKYFORGE_EXPORT_BIN;
  const config::PolicySnapshot s = random_snapshot({13, {64, 48}, 3, nn::Output::kTanh}, 19, kHostileName);
  const fs::path ckpt = dir_ / "policy.pb";
  save_snapshot(ckpt.string(), s);
  const fs::path out = dir_ / "out.h", log = dir_ / "cli.log";

  ASSERT_EQ(run("'" + bin + "' --checkpoint '" + ckpt.string() + "' --out '" + out.string() +
                    "' --prefix fc",
                log),
            0)
      << read_text(log);
  EXPECT_EQ(read_text(out), export_c_header(s, "fc"));
  EXPECT_FALSE(fs::exists(out.string() + ".tmp"));
  const std::string msg = read_text(log);
  EXPECT_NE(msg.find(out.string()), std::string::npos) << msg;
  EXPECT_NE(msg.find("13-64-48-3"), std::string::npos) << msg;
  EXPECT_NE(msg.find(std::to_string(s.params_size()) + " parameters"), std::string::npos) << msg;
  // Default prefix.
  ASSERT_EQ(
      run("'" + bin + "' --checkpoint '" + ckpt.string() + "' --out '" + out.string() + "'", log),
      0);
  EXPECT_EQ(read_text(out), export_c_header(s, "skyforge_policy"));

  const fs::path untouched = dir_ / "untouched.h";
  auto expect_usage_error = [&](const std::string& args, const std::string& why) {
    EXPECT_EQ(run("'" + bin + "' " + args + " --out '" + untouched.string() + "'", log), 2)
        << args << "\n"
        << read_text(log);
    EXPECT_NE(read_text(log).find(why), std::string::npos) << read_text(log);
    EXPECT_FALSE(fs::exists(untouched)) << args;
  };
  expect_usage_error("--checkpoint '" + (dir_ / "missing.pb").string() + "'", "not found");
  write_text(dir_ / "corrupt.pb", "not a policy");
  expect_usage_error("--checkpoint '" + (dir_ / "corrupt.pb").string() + "'",
                     "not a policy snapshot");
  config::PolicySnapshot short_params = s;
  short_params.mutable_params()->RemoveLast();
  save_snapshot((dir_ / "short.pb").string(), short_params);  // sealed and checksummed, but invalid
  expect_usage_error("--checkpoint '" + (dir_ / "short.pb").string() + "'",
                     "parameters, the architecture needs");
  expect_usage_error("--checkpoint '" + ckpt.string() + "' --prefix 9lives",
                     "not a valid C identifier");
  expect_usage_error("", "--checkpoint is required");
  EXPECT_EQ(run("'" + bin + "' --help", log), 0);
  EXPECT_NE(read_text(log).find("--prefix"), std::string::npos);
}

}  // namespace
}  // namespace skyforge::actor
