// Actor core: exploration noise statistics, policy inference, policy snapshots.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "skyforge/actor/policy.h"
#include "skyforge/actor/snapshot.h"
#include "skyforge/common/config.h"

namespace skyforge::actor {
namespace {

// Exactly the exploration settings given (the paper arm sets none of its own).
config::Exploration noise_cfg(const std::string& text) {
  return resolve_experiment("arm: PAPER agent { exploration { " + text + " } }", "t").agent().exploration();
}

TEST(Exploration, PaperDefaultsPerAgent) {
  // The paper arm leaves the exploration kind unset: each agent gets the paper's.
  auto e = resolve_experiment("arm: PAPER agent { algorithm: DDPG }", "t");
  EXPECT_EQ(resolve_exploration(e.agent()).kind(), config::Exploration::GAUSSIAN);
  e = resolve_experiment("arm: PAPER agent { algorithm: TD3 }", "t");
  EXPECT_EQ(resolve_exploration(e.agent()).kind(), config::Exploration::ORNSTEIN_UHLENBECK);
  EXPECT_DOUBLE_EQ(resolve_exploration(e.agent()).std(), 0.1);
  EXPECT_DOUBLE_EQ(resolve_exploration(e.agent()).mean_attraction(), 1.0);
}

TEST(Exploration, GaussianStd) {
  ExplorationNoise n(noise_cfg("kind: GAUSSIAN std: 0.1"), 1, 3, 0.01);
  Rng rng(1);
  double s2 = 0;
  const int k = 20000;
  for (int i = 0; i < k; ++i) {
    float a[3] = {0, 0, 0};
    n.apply(a, rng);
    for (float x : a) s2 += x * x;
  }
  EXPECT_NEAR(std::sqrt(s2 / (3 * k)), 0.1, 0.003);
}

TEST(Exploration, OrnsteinUhlenbeckStationaryStdAndCorrelation) {
  // MATLAB form with theta = 1, sigma = 0.1, dt = 0.01: stationary variance
  // sigma^2 dt / (1 - (1 - theta dt)^2) ~ sigma^2 / (2 theta), lag-1 correlation 1 - theta dt.
  ExplorationNoise n(noise_cfg("kind: ORNSTEIN_UHLENBECK std: 0.1 mean_attraction: 1"), 1, 1, 0.01);
  Rng rng(2);
  double s2 = 0, c1 = 0, prev = 0;
  const int burn = 2000, k = 400000;
  for (int i = 0; i < burn + k; ++i) {
    float a = 0;
    n.apply(std::span<float>(&a, 1), rng);
    if (i >= burn) {
      s2 += a * a;
      c1 += a * prev;
    }
    prev = a;
  }
  const double expected = 0.1 * std::sqrt(0.01 / (1 - 0.99 * 0.99));
  EXPECT_NEAR(std::sqrt(s2 / k), expected, 0.1 * expected);
  EXPECT_NEAR(c1 / s2, 0.99, 0.005);
  n.reset(0);
  EXPECT_EQ(n.state()[0], 0.0);
}

TEST(Exploration, ClampsAndDecays) {
  ExplorationNoise n(noise_cfg("kind: GAUSSIAN std: 5 std_decay: 0.5 std_min: 1"), 1, 2, 0.01);
  Rng rng(3);
  float a[2] = {0.9f, -0.9f};
  n.apply(a, rng);
  for (float x : a) EXPECT_LE(std::abs(x), 1.0f);
  EXPECT_DOUBLE_EQ(n.current_std(), 2.5);
  for (int i = 0; i < 10; ++i) n.apply(a, rng);
  EXPECT_DOUBLE_EQ(n.current_std(), 1.0);
}

nn::Mlp small_actor(std::uint64_t seed) {
  nn::Mlp m({4, {8}, 2, nn::Output::kTanh});
  Rng rng(seed);
  m.init(rng);
  return m;
}

TEST(Policy, NormalisesThenRunsTheActor) {
  const nn::Mlp net = small_actor(4);
  Policy p(net, {1, 2, 3, 4}, {2, 2, 2, 2});
  const float raw[8] = {3, 4, 5, 6, 1, 2, 3, 4};
  float out[4];
  p.act(raw, 2, out);
  float ref[2];
  const float norm0[4] = {1, 1, 1, 1}, norm1[4] = {0, 0, 0, 0};
  net.forward_one(norm0, ref);
  EXPECT_NEAR(out[0], ref[0], 1e-6);
  EXPECT_NEAR(out[1], ref[1], 1e-6);
  net.forward_one(norm1, ref);
  EXPECT_NEAR(out[2], ref[0], 1e-6);
  EXPECT_THROW(p.act(raw, 3, out), std::invalid_argument);
}

TEST(Snapshot, RoundTripAndRejectsCorruption) {
  const nn::Mlp net = small_actor(5);
  const std::vector<double> mean{0, 1, 2, 3}, std{1, 1, 2, 2};
  auto s = make_snapshot(net, mean, std);
  const std::string path = ::testing::TempDir() + "/skyforge_policy_test.pb";
  save_snapshot(path, s);
  Policy p = policy_from_snapshot(load_snapshot(path));
  EXPECT_EQ(std::vector<float>(p.network().params().begin(), p.network().params().end()),
            std::vector<float>(net.params().begin(), net.params().end()));
  EXPECT_EQ(p.network().spec(), net.spec());

  auto bad = s;
  bad.set_schema_version(99);
  EXPECT_THROW(policy_from_snapshot(bad), std::runtime_error);
  bad = s;
  bad.mutable_params()->RemoveLast();
  EXPECT_THROW(policy_from_snapshot(bad), std::runtime_error);
  bad = s;
  bad.set_params(0, std::nanf(""));
  EXPECT_THROW(policy_from_snapshot(bad), std::runtime_error);
  bad = s;
  bad.set_norm_std(1, 0.0);
  EXPECT_THROW(policy_from_snapshot(bad), std::runtime_error);
  {
    std::ofstream f(path, std::ios::binary | std::ios::trunc);
    f << "this is not a protobuf \xff\xff\xff";
  }
  EXPECT_THROW(load_snapshot(path), std::runtime_error);
  EXPECT_THROW(load_snapshot("/nonexistent/p.pb"), std::runtime_error);
  std::remove(path.c_str());
}

// Every byte of a policy file is covered by its envelope: one flipped bit anywhere (a parameter
// the validator would accept, a name, the kind, the schema version, the checksum itself) is
// refused. A file of the earlier bare format loads when its own checksum holds; one with no
// checksum at all is refused.
TEST(Snapshot, ChecksumCoversEveryByte) {
  const nn::Mlp net = small_actor(6);
  const std::vector<double> mean{0, 1, 2, 3}, std{1, 1, 2, 2};
  auto s = make_snapshot(net, mean, std);
  s.set_algorithm("TD3");
  const std::string path = ::testing::TempDir() + "/skyforge_policy_crc_test.pb";
  save_snapshot(path, s);
  std::string bytes;
  {
    std::ifstream in(path, std::ios::binary);
    std::ostringstream ss;
    ss << in.rdbuf();
    bytes = ss.str();
  }
  ASSERT_GT(bytes.size(), 6u);
  config::CheckpointFile envelope;
  ASSERT_TRUE(envelope.ParseFromString(bytes));
  EXPECT_EQ(envelope.kind(), "policy");
  EXPECT_EQ(envelope.schema_version(), kCheckpointSchemaVersion);
  EXPECT_EQ(load_snapshot(path).params_size(), s.params_size());
  for (std::size_t i = 0; i < bytes.size(); ++i) {
    std::string bad = bytes;
    bad[i] = static_cast<char>(bad[i] ^ 0x04);
    {
      std::ofstream f(path, std::ios::binary | std::ios::trunc);
      f << bad;
    }
    EXPECT_THROW(load_snapshot(path), std::runtime_error) << "a flipped bit at byte " << i << " of " << bytes.size();
  }
  // The earlier format: the bare message with its crc32c as the last field.
  auto bare = s;
  bare.clear_crc32c();
  std::string old = bare.SerializeAsString();
  const std::uint32_t crc = crc32c(old);
  old += "\xBD\x01";
  for (int k = 0; k < 4; ++k) old.push_back(static_cast<char>((crc >> (8 * k)) & 0xFF));
  auto write = [&](const std::string& b) {
    std::ofstream f(path, std::ios::binary | std::ios::trunc);
    f << b;
  };
  write(old);
  EXPECT_NO_THROW(load_snapshot(path));
  old[old.size() / 2] ^= 0x10;
  write(old);
  EXPECT_THROW(load_snapshot(path), std::runtime_error);
  write(bare.SerializeAsString());  // no checksum at all
  try {
    load_snapshot(path);
    ADD_FAILURE() << "a policy file without a checksum was accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("has no checksum"), std::string::npos) << e.what();
  }
  // Another kind of checkpoint is not a policy, even with a valid envelope.
  write(seal_checkpoint("learner", bare));
  EXPECT_THROW(load_snapshot(path), std::runtime_error);
  std::remove(path.c_str());
}

}  // namespace
}  // namespace skyforge::actor
