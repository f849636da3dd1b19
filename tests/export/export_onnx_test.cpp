// ONNX export: the model skyforge_export writes must pass onnx.checker (full check, strict shape
// inference) and, evaluated on 1,000 random observations within the normaliser's range (and 200
// far outside it), reproduce the C header export (compiled with cc) and actor::Policy::act to
// 1e-5. The graph is evaluated by a numpy interpreter of the ONNX operators (onnx_eval.py:
// Debian's onnx 1.12 has no onnx.reference) and, where onnxruntime-node is installed
// (deploy/install_onnxruntime_node.sh), by ONNX Runtime; without it those tests are skipped.
// Also: the model's interface and initializers, the CLI's --format onnx and its errors.
#include "skyforge/actor/export_onnx.h"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>
#include <vector>

#include "skyforge/actor/export.h"
#include "skyforge/actor/policy.h"
#include "skyforge/actor/snapshot.h"
#include "skyforge/common/rng.h"
#include "export_test_util.h"

#ifndef SKYFORGE_CC
#error "SKYFORGE_CC (the C compiler) must be defined by the build"
#endif
#ifndef SKYFORGE_EXPORT_BIN
#error "SKYFORGE_EXPORT_BIN (the skyforge_export binary) must be defined by the build"
#endif
#ifndef SKYFORGE_ONNX_EVAL
#error "SKYFORGE_ONNX_EVAL (tests/export/onnx_eval.py) must be defined by the build"
#endif
#ifndef SKYFORGE_ONNX_ORT
#error "SKYFORGE_ONNX_ORT (tests/export/onnx_ort.js) must be defined by the build"
#endif
#ifndef SKYFORGE_NODE
#error "SKYFORGE_NODE (node, or empty) must be defined by the build"
#endif

namespace skyforge::actor {
namespace {

namespace fs = std::filesystem;
using namespace export_test;

// Not ASCII: it must not reach the model as it is.
constexpr const char* kOddName = "onnx export test \xc3\xa9\x01";

constexpr double kTolerance = 1e-5;
constexpr std::size_t kInRange = 1000;  // observations within +-3 std of the normaliser's mean
constexpr std::size_t kFar = 200;       // and 5 to 1000 std away


// The python with Debian's python3-onnx and numpy: those go to /usr/bin/python3, which a python3
// earlier on PATH (pyenv, venv) may not see. SKYFORGE_PYTHON overrides. Empty if none has them.
std::string find_python() {
  std::vector<std::string> candidates;
  if (const char* p = std::getenv("SKYFORGE_PYTHON"); p && *p) candidates.emplace_back(p);
  candidates.insert(candidates.end(), {"/usr/bin/python3", "python3"});
  for (const std::string& py : candidates)
    if (std::system((quote(py) + " -c 'import onnx, numpy' >/dev/null 2>&1").c_str()) == 0)
      return py;
  return "";
}

// Where deploy/install_onnxruntime_node.sh installs onnxruntime-node (the same rule).
fs::path ort_node_dir() {
  if (const char* d = std::getenv("SKYFORGE_ONNXRUNTIME_NODE_DIR"); d && *d) return d;
  if (const char* c = std::getenv("XDG_CACHE_HOME"); c && *c)
    return fs::path(c) / "skyforge/onnxruntime-node";
  const char* home = std::getenv("HOME");
  return fs::path(home ? home : "/nonexistent") / ".cache/skyforge/onnxruntime-node";
}


std::string arch_name(const Net& n) {
  std::string a = std::to_string(n.inputs);
  for (int h : n.hidden) a += "-" + std::to_string(h);
  return a + "-" + std::to_string(n.outputs) +
         (n.output == nn::Output::kTanh ? " tanh" : " linear");
}


// kInRange raw observations within +-3 std of the normaliser's mean, then kFar observations 5 to
// 1000 std away, where the float rounding of every implementation grows with the input.
std::vector<float> random_observations(const config::PolicySnapshot& s, std::uint64_t seed) {
  Rng rng(seed);
  const int d = s.layer_sizes(0);
  std::vector<float> obs((kInRange + kFar) * static_cast<std::size_t>(d));
  for (std::size_t j = 0; j < kInRange + kFar; ++j)
    for (int i = 0; i < d; ++i) {
      double z = rng.uniform(-3.0, 3.0);
      if (j >= kInRange)
        z = (rng.uniform01() < 0.5 ? -1.0 : 1.0) *
            std::exp(rng.uniform(std::log(5.0), std::log(1000.0)));
      obs[j * static_cast<std::size_t>(d) + static_cast<std::size_t>(i)] =
          static_cast<float>(s.norm_mean(i) + z * s.norm_std(i));
    }
  return obs;
}

// One observation per line, %.9g: every float exactly.
std::string observations_text(const std::vector<float>& obs, std::size_t d) {
  std::string text;
  char buf[32];
  for (std::size_t k = 0; k < obs.size(); ++k) {
    std::snprintf(buf, sizeof buf, "%.9g%c", static_cast<double>(obs[k]), (k + 1) % d ? ' ' : '\n');
    text += buf;
  }
  return text;
}

// A C driver for the header export: `driver N FILE` runs tp_forward on N observations from FILE
// and prints the actions (%.9g).
const char* kDriver =
    "#include <stdio.h>\n#include \"policy.h\"\n"
    "int main(int argc, char** argv) {\n"
    "  int i, k, n;\n"
    "  FILE* f;\n"
    "  if (argc != 3 || sscanf(argv[1], \"%d\", &n) != 1 || !(f = fopen(argv[2], \"r\"))) return "
    "64;\n"
    "  for (k = 0; k < n; ++k) {\n"
    "    float obs[TP_OBS_DIM], action[TP_ACTION_DIM];\n"
    "    for (i = 0; i < TP_OBS_DIM; ++i)\n"
    "      if (fscanf(f, \"%f\", &obs[i]) != 1) return 65;\n"
    "    tp_forward(obs, action);\n"
    "    for (i = 0; i < TP_ACTION_DIM; ++i) printf(i + 1 < TP_ACTION_DIM ? \"%.9g \" : "
    "\"%.9g\\n\", "
    "(double)action[i]);\n"
    "  }\n"
    "  fclose(f);\n"
    "  return 0;\n"
    "}\n";

std::vector<double> parse_numbers(const std::string& text) {
  std::vector<double> v;
  std::istringstream in(text);
  std::string tok;
  while (in >> tok) v.push_back(std::strtod(tok.c_str(), nullptr));
  return v;
}

// Max abs differences between two implementations, within the normaliser's range and far
// outside it.
struct Diff {
  double in_range = 0, far = 0;
};

class OnnxExportTest : public TempDirTest {
 protected:
  const char* prefix() const override { return "skyforge_export_onnx_"; }

  // An ONNX evaluator: writes the actions for obs.txt (in dir_) to `out`; returns false (after
  // reporting a failure or a skip) when it could not.
  using Evaluator =
      std::function<bool(const fs::path& model, const fs::path& obs, const fs::path& out)>;

  bool numpy_evaluator(const fs::path& model, const fs::path& obs, const fs::path& out) {
    const std::string py = find_python();
    if (py.empty()) {
      ADD_FAILURE()
          << "no python3 with the onnx and numpy modules (python3-onnx python3-numpy): run "
             "deploy/install_deps.sh, or set SKYFORGE_PYTHON";
      return false;
    }
    const fs::path log = dir_ / "onnx_eval.log";
    const int rc = run(quote(py) + " " + quote(SKYFORGE_ONNX_EVAL) + " " + quote(model.string()) +
                           " " + quote(obs.string()) + " " + quote(out.string()),
                       log);
    const std::string msg = read_text(log);
    EXPECT_EQ(rc, 0) << msg;
    // The checker passed (onnx_eval.py also fails when inferred and declared shapes differ).
    EXPECT_NE(msg.find("onnx.checker ok"), std::string::npos) << msg;
    EXPECT_NE(msg.find("opset " + std::to_string(kOnnxOpset) + ")"), std::string::npos) << msg;
    std::printf("  %s", msg.c_str());
    return rc == 0;
  }

  bool ort_evaluator(const fs::path& model, const fs::path& obs, const fs::path& out) {
    const fs::path log = dir_ / "onnx_ort.log";
    const int rc = run(quote(SKYFORGE_NODE) + " " + quote(SKYFORGE_ONNX_ORT) + " " +
                           quote(ort_node_dir().string()) + " " + quote(model.string()) + " " +
                           quote(obs.string()) + " " + quote(out.string()),
                       log);
    EXPECT_EQ(rc, 0) << read_text(log);
    std::printf("  %s", read_text(log).c_str());
    return rc == 0;
  }

  // Why ONNX Runtime cannot run here (empty when it can): no node, or onnxruntime-node not
  // installed where deploy/install_onnxruntime_node.sh puts it.
  static std::string ort_unavailable() {
    if (std::string(SKYFORGE_NODE).empty()) return "node not found at configure time";
    const fs::path dir = ort_node_dir();
    const std::string probe =
        quote(SKYFORGE_NODE) +
        " -e \"require(process.argv[1] + '/node_modules/onnxruntime-node')\" " +
        quote(dir.string()) + " >/dev/null 2>&1";
    if (std::system(probe.c_str()) != 0)
      return "onnxruntime-node not loadable from " + dir.string() +
             " (deploy/install_onnxruntime_node.sh installs it)";
    return "";
  }

  // Compiles the C header export of `s` with cc into the driver and runs it on obs.txt.
  std::vector<double> c_header_actions(const config::PolicySnapshot& s, std::size_t n) {
    write_text(dir_ / "policy.h", export_c_header(s, "tp"));
    write_text(dir_ / "driver.c", kDriver);
    const fs::path bin = dir_ / "driver", log = dir_ / "cc.log";
    const std::string cmd = "cd " + quote(dir_.string()) + " && " + quote(SKYFORGE_CC) +
                            " -std=c99 -x c -O2 driver.c -o driver -lm";
    EXPECT_EQ(run(cmd, log), 0) << cmd << "\n" << read_text(log);
    const fs::path out = dir_ / "c.out";
    EXPECT_EQ(run(quote(bin.string()) + " " + std::to_string(n) + " " +
                      quote((dir_ / "obs.txt").string()),
                  out),
              0)
        << read_text(out);
    return parse_numbers(read_text(out));
  }

  // Exports `net` as ONNX (through the CLI, as a user does) and as a C header, evaluates both and
  // Policy::act on the same observations, prints the max abs differences and fails any beyond
  // tolerance: 1e-5 within the normaliser's range; far outside it 1e-5 scaled by |z|max / 3 and by
  // the output's size (float rounding grows with the input, the same allowance export_roundtrip
  // gives the C header).
  void compare(const Net& net, std::uint64_t seed, const std::string& runtime,
               const Evaluator& evaluate) {
    const config::PolicySnapshot s = random_snapshot(net, seed, kOddName);
    const fs::path ckpt = dir_ / "policy.pb", model = dir_ / "policy.onnx", log = dir_ / "cli.log";
    save_snapshot(ckpt.string(), s);
    ASSERT_EQ(run(quote(SKYFORGE_EXPORT_BIN) + " --checkpoint " + quote(ckpt.string()) +
                      " --format onnx --out " + quote(model.string()),
                  log),
              0)
        << read_text(log);

    const auto d = static_cast<std::size_t>(net.inputs), a = static_cast<std::size_t>(net.outputs);
    const std::vector<float> obs = random_observations(s, seed + 1);
    const std::size_t n = obs.size() / d;
    write_text(dir_ / "obs.txt", observations_text(obs, d));

    const fs::path onnx_out = dir_ / "onnx.out";
    if (!evaluate(model, dir_ / "obs.txt", onnx_out)) return;
    const std::vector<double> onnx = parse_numbers(read_text(onnx_out));
    const std::vector<double> c = c_header_actions(s, n);
    Policy policy = policy_from_snapshot(s);
    std::vector<float> act(n * a);
    policy.act(obs, n, act);
    ASSERT_EQ(onnx.size(), n * a) << runtime << " output";
    ASSERT_EQ(c.size(), n * a) << "C header output";

    Diff onnx_act, onnx_c, c_act;
    int failures = 0;
    for (std::size_t j = 0; j < n; ++j) {
      double zmax = 0;
      for (std::size_t i = 0; i < d; ++i)
        zmax = std::max(zmax, std::abs((static_cast<double>(obs[j * d + i]) - policy.mean()[i]) /
                                       policy.std()[i]));
      const bool far = j >= kInRange;
      for (std::size_t i = 0; i < a; ++i) {
        const std::size_t k = j * a + i;
        const double ref = act[k];
        const double tol =
            far ? kTolerance * std::max({1.0, zmax / 3.0, std::abs(ref)}) : kTolerance;
        const double e_act = std::abs(onnx[k] - ref), e_c = std::abs(onnx[k] - c[k]),
                     e_c_act = std::abs(c[k] - ref);
        for (auto [diff, e] :
             {std::pair{&onnx_act, e_act}, std::pair{&onnx_c, e_c}, std::pair{&c_act, e_c_act}}) {
          double& m = far ? diff->far : diff->in_range;
          m = std::max(m, e);
        }
        if (!(e_act <= tol && e_c <= tol) && ++failures <= 10)
          ADD_FAILURE() << runtime << " observation " << j << " (|z|max " << zmax << ") action "
                        << i << ": ONNX " << onnx[k] << ", C header " << c[k] << ", Policy::act "
                        << ref << ", tolerance " << tol;
      }
    }
    EXPECT_LE(onnx_act.in_range, kTolerance);
    EXPECT_LE(onnx_c.in_range, kTolerance);
    std::printf(
        "  %-15s %s, %zu observations within 3 std (%zu far outside): max |ONNX - Policy::act| "
        "%.3g (far %.3g), "
        "max |ONNX - C header| %.3g (far %.3g), max |C header - Policy::act| %.3g (far %.3g)\n",
        arch_name(net).c_str(), runtime.c_str(), kInRange, kFar, onnx_act.in_range, onnx_act.far,
        onnx_c.in_range, onnx_c.far, c_act.in_range, c_act.far);
  }

  void numpy_compare(const Net& net, std::uint64_t seed) {
    compare(net, seed, "numpy interpreter",
            [this](const fs::path& m, const fs::path& o, const fs::path& out) {
              return numpy_evaluator(m, o, out);
            });
  }
  void ort_compare(const Net& net, std::uint64_t seed) {
    compare(net, seed, "ONNX Runtime",
            [this](const fs::path& m, const fs::path& o, const fs::path& out) {
              return ort_evaluator(m, o, out);
            });
  }
};

const Net kSmall{13, {64, 48}, 3, nn::Output::kTanh};
const Net kTenInputs{10, {64, 48}, 3, nn::Output::kTanh};
const Net kPaper{13, {400, 300}, 3, nn::Output::kTanh};
const Net kLinear{13, {4}, 3, nn::Output::kLinear};
const Net kNoHidden{13, {}, 3, nn::Output::kTanh};

TEST_F(OnnxExportTest, NumpyMatchesCHeaderAndPolicyAct) {
  numpy_compare(kSmall, 21);
}
TEST_F(OnnxExportTest, NumpyMatchesTenInputs) {
  numpy_compare(kTenInputs, 22);
}
TEST_F(OnnxExportTest, NumpyMatchesPaperSize) {
  numpy_compare(kPaper, 23);
}
TEST_F(OnnxExportTest, NumpyMatchesLinearOutput) {
  numpy_compare(kLinear, 24);
}
TEST_F(OnnxExportTest, NumpyMatchesNoHiddenLayer) {
  numpy_compare(kNoHidden, 25);
}

#define SKIP_WITHOUT_ORT()                                           \
  do {                                                               \
    if (const std::string why = ort_unavailable(); !why.empty()) {   \
      std::printf("  ONNX Runtime part skipped: %s\n", why.c_str()); \
      GTEST_SKIP() << why;                                           \
    }                                                                \
  } while (0)

TEST_F(OnnxExportTest, OnnxRuntimeMatchesCHeaderAndPolicyAct) {
  SKIP_WITHOUT_ORT();
  ort_compare(kSmall, 21);
}
TEST_F(OnnxExportTest, OnnxRuntimeMatchesPaperSize) {
  SKIP_WITHOUT_ORT();
  ort_compare(kPaper, 23);
}
TEST_F(OnnxExportTest, OnnxRuntimeMatchesLinearOutput) {
  SKIP_WITHOUT_ORT();
  ort_compare(kLinear, 24);
}
TEST_F(OnnxExportTest, OnnxRuntimeMatchesNoHiddenLayer) {
  SKIP_WITHOUT_ORT();
  ort_compare(kNoHidden, 25);
}

// The interface a runtime user relies on, and the parameters bit for bit.
TEST(OnnxExport, ModelInterfaceAndInitializers) {
  const config::PolicySnapshot s = random_snapshot(kSmall, 26, kOddName);
  const onnx::ModelProto m = export_onnx_model(s);
  EXPECT_EQ(m.ir_version(), kOnnxIrVersion);
  ASSERT_EQ(m.opset_import_size(), 1);
  EXPECT_EQ(m.opset_import(0).domain(), "");
  EXPECT_EQ(m.opset_import(0).version(), kOnnxOpset);
  EXPECT_EQ(m.producer_name(), "skyforge_export");
  EXPECT_EQ(m.model_version(), 1234);

  const onnx::GraphProto& g = m.graph();
  auto expect_io = [](const onnx::ValueInfoProto& v, const std::string& name, int width) {
    EXPECT_EQ(v.name(), name);
    const auto& t = v.type().tensor_type();
    EXPECT_EQ(t.elem_type(), onnx::TensorProto_DataType_FLOAT) << name;
    ASSERT_EQ(t.shape().dim_size(), 2) << name;
    EXPECT_EQ(t.shape().dim(0).dim_param(), kOnnxBatchDim) << name;
    EXPECT_EQ(t.shape().dim(1).dim_value(), width) << name;
  };
  ASSERT_EQ(g.input_size(), 1);
  ASSERT_EQ(g.output_size(), 1);
  expect_io(g.input(0), kOnnxInput, 13);
  expect_io(g.output(0), kOnnxOutput, 3);

  std::vector<std::string> ops;
  for (const auto& n : g.node()) ops.push_back(n.op_type());
  EXPECT_EQ(ops, (std::vector<std::string>{"Cast", "Sub", "Div", "Cast", "Gemm", "Relu", "Gemm",
                                           "Relu", "Gemm", "Tanh"}));

  const Policy policy = policy_from_snapshot(s);
  const nn::Mlp& net = policy.network();
  auto find = [&](const std::string& name) -> const onnx::TensorProto* {
    for (const auto& t : g.initializer())
      if (t.name() == name) return &t;
    ADD_FAILURE() << "no initializer " << name;
    return nullptr;
  };
  const onnx::TensorProto* mean = find("norm_mean");
  const onnx::TensorProto* sd = find("norm_std");
  ASSERT_TRUE(mean && sd);
  EXPECT_EQ(mean->data_type(), onnx::TensorProto_DataType_DOUBLE);
  ASSERT_EQ(mean->double_data_size(), 13);
  ASSERT_EQ(sd->double_data_size(), 13);
  for (int i = 0; i < 13; ++i) {
    EXPECT_EQ(mean->double_data(i), s.norm_mean(i));
    EXPECT_EQ(sd->double_data(i), s.norm_std(i));
  }
  for (int l = 0; l < net.num_layers(); ++l) {
    const auto in = static_cast<std::size_t>(net.layer_in(l)),
               out = static_cast<std::size_t>(net.layer_out(l));
    const onnx::TensorProto* w = find("layer" + std::to_string(l) + "/weight");
    const onnx::TensorProto* b = find("layer" + std::to_string(l) + "/bias");
    ASSERT_TRUE(w && b);
    ASSERT_EQ(w->dims_size(), 2);
    EXPECT_EQ(w->dims(0), static_cast<std::int64_t>(out));  // [out, in]: Gemm transB = 1
    EXPECT_EQ(w->dims(1), static_cast<std::int64_t>(in));
    ASSERT_EQ(static_cast<std::size_t>(w->float_data_size()), in * out);
    ASSERT_EQ(static_cast<std::size_t>(b->float_data_size()), out);
    std::size_t mismatches = 0;
    for (std::size_t r = 0; r < out; ++r) {
      for (std::size_t c = 0; c < in; ++c) {
        const float want = net.params()[net.weight_offset(l) + r + c * out];
        const float got = w->float_data(static_cast<int>(r * in + c));
        mismatches += std::memcmp(&want, &got, sizeof want) != 0;
      }
      const float want = net.params()[net.bias_offset(l) + r];
      const float got = b->float_data(static_cast<int>(r));
      mismatches += std::memcmp(&want, &got, sizeof want) != 0;
    }
    EXPECT_EQ(mismatches, 0u) << "layer " << l;
  }

  // Provenance in metadata, as printable ASCII (the experiment name was not).
  std::string meta;
  for (const auto& e : m.metadata_props()) meta += e.key() + "=" + e.value() + "\n";
  EXPECT_NE(meta.find("skyforge.algorithm=TD3\n"), std::string::npos) << meta;
  EXPECT_NE(meta.find("skyforge.env_steps=567890\n"), std::string::npos) << meta;
  EXPECT_NE(meta.find("skyforge.layers=13-64-48-3 (hidden ReLU, output tanh)\n"), std::string::npos)
      << meta;
  EXPECT_NE(meta.find("skyforge.observation=[a_x, a_y, a_z, dx, dy, dz, v_x"), std::string::npos)
      << meta;
  EXPECT_NE(meta.find("skyforge.action=[roll, pitch, thrust], normalised to [-1, 1]"),
            std::string::npos)
      << meta;
  EXPECT_NE(meta.find("skyforge.experiment=onnx export test ???\n"), std::string::npos) << meta;
  for (char ch : meta) EXPECT_TRUE(ch == '\n' || (ch >= 0x20 && ch < 0x7f)) << static_cast<int>(ch);

  EXPECT_EQ(export_onnx(s), export_onnx(s)) << "not deterministic";
}

// The check has teeth: onnx_eval.py exits 2 on a model the checker refuses (a Gemm whose weight
// initializer is missing) and on a declared output shape that inference contradicts.
TEST_F(OnnxExportTest, CheckerRejectsBrokenModels) {
  const std::string py = find_python();
  ASSERT_FALSE(py.empty()) << "no python3 with the onnx and numpy modules";
  const config::PolicySnapshot s = random_snapshot(kSmall, 29, kOddName);
  write_text(dir_ / "obs.txt", observations_text(random_observations(s, 30), 13));
  auto expect_rejected = [&](const onnx::ModelProto& m, const std::string& what) {
    std::string bytes;
    ASSERT_TRUE(m.SerializeToString(&bytes));
    write_text(dir_ / "broken.onnx", bytes);
    const fs::path log = dir_ / "broken.log";
    EXPECT_EQ(run(quote(py) + " " + quote(SKYFORGE_ONNX_EVAL) + " " +
                      quote((dir_ / "broken.onnx").string()) + " " +
                      quote((dir_ / "obs.txt").string()) + " " + quote((dir_ / "out").string()),
                  log),
              2)
        << what << "\n"
        << read_text(log);
    std::printf("  %s: %s", what.c_str(), read_text(log).c_str());
  };
  onnx::ModelProto missing = export_onnx_model(s);
  auto* inits = missing.mutable_graph()->mutable_initializer();
  for (int i = 0; i < inits->size(); ++i)
    if (inits->Get(i).name() == "layer1/weight") inits->DeleteSubrange(i, 1);
  expect_rejected(missing, "missing initializer");
  onnx::ModelProto wrong_shape = export_onnx_model(s);
  wrong_shape.mutable_graph()
      ->mutable_output(0)
      ->mutable_type()
      ->mutable_tensor_type()
      ->mutable_shape()
      ->mutable_dim(1)
      ->set_dim_value(4);
  expect_rejected(wrong_shape, "output declared [batch, 4]");
}

TEST(OnnxExport, RejectsInvalidSnapshots) {
  config::PolicySnapshot s = random_snapshot(kSmall, 27, kOddName);
  s.mutable_params()->RemoveLast();
  EXPECT_THROW(export_onnx(s), std::runtime_error);
  s = random_snapshot(kSmall, 27, kOddName);
  s.set_norm_std(3, 0.0);
  EXPECT_THROW(export_onnx(s), std::runtime_error);
}

TEST_F(OnnxExportTest, CliFormatsAndErrors) {
  const std::string bin = SKYFORGE_EXPORT_BIN;
  const config::PolicySnapshot s = random_snapshot(kSmall, 28, kOddName);
  const fs::path ckpt = dir_ / "policy.pb", out = dir_ / "out.onnx", log = dir_ / "cli.log";
  save_snapshot(ckpt.string(), s);

  ASSERT_EQ(run(quote(bin) + " --checkpoint " + quote(ckpt.string()) + " --format onnx --out " +
                    quote(out.string()),
                log),
            0)
      << read_text(log);
  EXPECT_EQ(read_text(out), export_onnx(s));
  EXPECT_FALSE(fs::exists(out.string() + ".tmp"));
  const std::string msg = read_text(log);
  EXPECT_NE(msg.find("13-64-48-3"), std::string::npos) << msg;
  EXPECT_NE(msg.find("ONNX opset 13, input 'obs' [batch, 13], output 'action' [batch, 3]"),
            std::string::npos)
      << msg;

  // --format c, given or not, is the C header export as before.
  const fs::path header = dir_ / "out.h";
  ASSERT_EQ(run(quote(bin) + " --checkpoint " + quote(ckpt.string()) + " --format c --out " +
                    quote(header.string()),
                log),
            0)
      << read_text(log);
  EXPECT_EQ(read_text(header), export_c_header(s, "skyforge_policy"));

  const fs::path untouched = dir_ / "untouched.onnx";
  auto expect_usage_error = [&](const std::string& args, const std::string& why) {
    EXPECT_EQ(run(quote(bin) + " " + args + " --out " + quote(untouched.string()), log), 2)
        << args << "\n"
        << read_text(log);
    EXPECT_NE(read_text(log).find(why), std::string::npos) << read_text(log);
    EXPECT_FALSE(fs::exists(untouched)) << args;
  };
  expect_usage_error("--checkpoint " + quote(ckpt.string()) + " --format onnx --prefix fc",
                     "--prefix applies to");
  expect_usage_error("--checkpoint " + quote(ckpt.string()) + " --format tflite", "--format");
  expect_usage_error("--checkpoint " + quote((dir_ / "missing.pb").string()) + " --format onnx",
                     "not found");
  write_text(dir_ / "corrupt.pb", "not a policy");
  expect_usage_error("--checkpoint " + quote((dir_ / "corrupt.pb").string()) + " --format onnx",
                     "not a policy snapshot");
}

}  // namespace
}  // namespace skyforge::actor
