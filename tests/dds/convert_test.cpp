// The DDS <-> core conversions and the validation of the control messages of the distributed
// system (no DDS traffic): weights round-trip into a policy that acts bit-identically, a sample
// batch splits into its mini-batches, and every malformed control message is rejected.
#include <gtest/gtest.h>

#include "skyforge/actor/wire.h"
#include "skyforge/replay/wire.h"
#include "skyforge/dds/validate.h"

namespace skyforge::dds {
using actor::apply_weights;
using actor::fill_episodes;
using actor::to_weights;
using replay::extract_minibatch;
using replay::fill_sample_batch;
namespace {

nn::Mlp actor_net(std::uint64_t seed) {
  nn::MlpSpec spec;
  spec.inputs = 13;
  spec.hidden = {32, 16};
  spec.outputs = 3;
  spec.output = nn::Output::kTanh;
  nn::Mlp m(spec);
  Rng rng(seed);
  m.init(rng);
  return m;
}

TEST(Bridge, WeightsRoundTripIntoAPolicyThatActsIdentically) {
  const nn::Mlp net = actor_net(3);
  std::vector<double> mean(13), std(13);
  for (int i = 0; i < 13; ++i) {
    mean[i] = 0.1 * i;
    std[i] = 1.0 + 0.05 * i;
  }
  const msg::PolicyWeights w = to_weights(net, mean, std, 42, 1000);
  ASSERT_FALSE(validate(w, 13, 3).has_value());
  EXPECT_EQ(w.version(), 42u);
  actor::Policy from_msg;  // empty: built from the message's architecture
  apply_weights(w, from_msg);
  actor::Policy direct(net, mean, std);
  std::vector<float> obs(13 * 5), a1(15), a2(15);
  Rng rng(9);
  for (float& x : obs) x = static_cast<float>(rng.uniform(-3, 3));
  from_msg.act(obs, 5, a1);
  direct.act(obs, 5, a2);
  EXPECT_EQ(a1, a2);
  // A second message of the same architecture only replaces the parameters.
  const msg::PolicyWeights w2 = to_weights(actor_net(4), mean, std, 43, 2000);
  apply_weights(w2, from_msg);
  from_msg.act(obs, 5, a1);
  EXPECT_NE(a1, a2);
}

TEST(Bridge, SampleBatchSplitsIntoItsMiniBatches) {
  replay::Batch all;
  all.resize(6, 13, 3);
  for (std::size_t i = 0; i < all.obs.size(); ++i) all.obs[i] = static_cast<float>(i);
  for (std::size_t i = 0; i < 6; ++i) {
    all.reward[i] = static_cast<float>(i);
    all.index[i] = 100 + i;
    all.generation[i] = 7000 + i;
    all.weight[i] = 1.0f;
    all.done[i] = i == 4 ? 1.0f : 0.0f;
  }
  msg::SampleBatch m;
  fill_sample_batch(all, 3, 2, m);
  m.norm_mean(std::vector<double>(13, 0.0));
  m.norm_std(std::vector<double>(13, 1.0));
  ASSERT_FALSE(validate(m, 13, 3).has_value()) << *validate(m, 13, 3);
  replay::Batch b;
  extract_minibatch(m, 2, b);
  ASSERT_EQ(b.size, 2u);
  EXPECT_EQ(b.reward[0], 4.0f);
  EXPECT_EQ(b.done[0], 1.0f);
  EXPECT_EQ(b.index[1], 105u);
  EXPECT_EQ(b.generation[1], 7005u);
  EXPECT_EQ(b.obs[0], static_cast<float>(4 * 13));
}

// An evaluation's flight: 7 finite floats per point; a print's bead, one entry of 0-2 per point,
// and none on a flight that is not a print.
TEST(Validate, EvaluationsAndTheirPrints) {
  msg::Evaluation e;
  e.schema_version(msg::TYPES_VERSION);
  e.stage_name("P");
  e.trials(2);
  e.trajectory_points(3);
  e.trajectory(std::vector<float>(21, 0.5f));
  EXPECT_FALSE(validate(e).has_value());
  e.bead({0, 1, 2});
  EXPECT_TRUE(validate(e).has_value());  // a bead on a flight that is not a print
  e.print(true);
  EXPECT_FALSE(validate(e).has_value()) << *validate(e);
  e.bead({0, 2});
  ASSERT_TRUE(validate(e).has_value());  // one entry short
  EXPECT_NE(validate(e)->find("bead of 2 entries"), std::string::npos) << *validate(e);
  e.bead({0, 3, 2});
  ASSERT_TRUE(validate(e).has_value());
  EXPECT_NE(validate(e)->find("bead entry 3"), std::string::npos) << *validate(e);
  e.bead({});
  EXPECT_TRUE(validate(e).has_value());  // a print without its bead
  e.bead({2, 2, 2});
  e.trajectory()[4] = std::nanf("");
  EXPECT_TRUE(validate(e).has_value());
}

TEST(Validate, ControlMessages) {
  msg::SampleRequest r;
  r.schema_version(msg::TYPES_VERSION);
  r.batch_size(256);
  r.num_batches(8);
  EXPECT_FALSE(validate(r, 1u << 22).has_value());
  r.num_batches(0);
  EXPECT_TRUE(validate(r, 1u << 22).has_value());
  r.num_batches(100000);
  EXPECT_TRUE(validate(r, 1u << 22).has_value());

  msg::PriorityUpdate u;
  u.schema_version(msg::TYPES_VERSION);
  u.index({1, 2});
  u.generation({41, 42});
  u.priority({0.5, 1.0});
  EXPECT_FALSE(validate(u, 10).has_value());
  u.generation({41});
  EXPECT_TRUE(validate(u, 10).has_value());  // a generation missing
  u.generation({41, 42});
  u.index({1, 20});
  EXPECT_TRUE(validate(u, 10).has_value());  // beyond capacity
  u.index({1, 2});
  u.priority({0.5, std::nan("")});
  EXPECT_TRUE(validate(u, 10).has_value());
  u.priority({0.5});
  EXPECT_TRUE(validate(u, 10).has_value());  // sizes differ

  std::vector<sim::EpisodeSummary> eps(2);
  eps[0].end = sim::EpisodeEnd::kSuccess;
  eps[1].end = sim::EpisodeEnd::kCrash;
  eps[1].stage = 1;
  msg::EpisodeBatch e;
  fill_episodes(eps, e);
  EXPECT_FALSE(validate(e, 4).has_value());
  EXPECT_TRUE(validate(e, 1).has_value());  // stage 1 of a 1-stage curriculum
  e.end()[0] = 9;
  EXPECT_TRUE(validate(e, 4).has_value());
  e.end()[0] = 1;
  e.steps().pop_back();
  EXPECT_TRUE(validate(e, 4).has_value());

  msg::ReplayFlow f;
  f.schema_version(msg::TYPES_VERSION);
  f.actor_id({0, 1});
  f.last_seq({5});
  EXPECT_TRUE(validate(f).has_value());
  f.schema_version(1);
  f.last_seq({5, 6});
  EXPECT_TRUE(validate(f).has_value());  // old schema

  msg::CurriculumStage s;
  s.schema_version(msg::TYPES_VERSION);
  s.stage(3);
  EXPECT_FALSE(validate(s, 4).has_value());
  EXPECT_TRUE(validate(s, 3).has_value());
}

}  // namespace
}  // namespace skyforge::dds
