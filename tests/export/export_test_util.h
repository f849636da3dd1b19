// What the export tests share (export_test.cpp: the C header; export_onnx_test.cpp: the ONNX
// model): files, shell commands, and random policies of a given architecture.
#pragma once

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "skyforge/actor/snapshot.h"
#include "skyforge/common/rng.h"

namespace skyforge::actor::export_test {

namespace fs = std::filesystem;

inline std::string read_text(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

inline void write_text(const fs::path& p, const std::string& text) {
  std::ofstream out(p, std::ios::binary);
  out << text;
  ASSERT_TRUE(out.good()) << "cannot write " << p;
}

inline std::string quote(const std::string& s) { return "'" + s + "'"; }

// Runs a shell command, stdout+stderr to `log`; returns the exit status (-1 if it did not exit).
inline int run(const std::string& cmd, const fs::path& log) {
  const int st = std::system((cmd + " >" + quote(log.string()) + " 2>&1").c_str());
  return (st != -1 && WIFEXITED(st)) ? WEXITSTATUS(st) : -1;
}

struct Net {
  int inputs;
  std::vector<int> hidden;
  int outputs;
  nn::Output output;
};

// A policy of that architecture with random weights and a normaliser whose std spans several
// decades; `experiment` names it (tests put hostile text there).
inline config::PolicySnapshot random_snapshot(const Net& n, std::uint64_t seed, const std::string& experiment) {
  nn::MlpSpec spec;
  spec.inputs = n.inputs;
  spec.hidden = n.hidden;
  spec.outputs = n.outputs;
  spec.output = n.output;
  nn::Mlp net(spec);
  Rng rng(seed);
  net.init(rng);
  std::vector<double> mean(static_cast<std::size_t>(n.inputs)), sd(mean.size());
  for (std::size_t i = 0; i < mean.size(); ++i) {
    mean[i] = rng.uniform(-3.0, 3.0);
    sd[i] = std::exp(rng.uniform(std::log(0.01), std::log(10.0)));  // positive, several decades
  }
  config::PolicySnapshot s = make_snapshot(net, mean, sd);
  s.set_observe_acceleration(n.inputs == 13);  // the simulator's 13-value layout (10 without)
  s.set_algorithm("TD3");
  s.set_version(1234);
  s.set_env_steps(567890);
  s.set_stage(2);
  s.set_experiment(experiment);
  return s;
}

// A test fixture with its own temporary directory `dir_` (prefix() + pid + the test's name),
// kept for inspection when the test fails.
class TempDirTest : public ::testing::Test {
 protected:
  virtual const char* prefix() const = 0;
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() / (prefix() + std::to_string(::getpid()) + "_" + info->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override {
    if (HasFailure())
      std::printf("kept %s for inspection\n", dir_.c_str());
    else
      fs::remove_all(dir_);
  }
  fs::path dir_;
};

}  // namespace skyforge::actor::export_test
