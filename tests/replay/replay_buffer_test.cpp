// ReplayBuffer: ring-buffer wrap, config / span validation, uniform sampling statistics and
// determinism, batch row consistency, prioritized sampling (frequencies, alpha, importance
// weights, update_priorities, max priority of new and overwriting items).
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include "skyforge/common/checkpoint.h"
#include "skyforge/replay/replay.h"
#include "skyforge/replay/snapshot_file.h"

namespace skyforge::replay {
namespace {

using namespace std::chrono_literals;

constexpr int kObs = 3;
constexpr int kAct = 2;

// Transitions whose every field encodes the id, so a row can be traced back to its item.
struct Rows {
  std::vector<float> obs, action, reward, next_obs, done;
};

float obs_value(std::uint64_t id, int j) { return static_cast<float>(id * 100 + static_cast<std::uint64_t>(j)); }
float act_value(std::uint64_t id, int j) { return static_cast<float>(id * 100 + 50 + static_cast<std::uint64_t>(j)); }
float next_value(std::uint64_t id, int j) { return static_cast<float>(id * 100 + 20 + static_cast<std::uint64_t>(j)); }
float done_value(std::uint64_t id) { return static_cast<float>(id % 2); }

Rows make_rows(std::uint64_t first_id, std::size_t n, int obs_dim = kObs, int act_dim = kAct) {
  Rows r;
  for (std::size_t k = 0; k < n; ++k) {
    const std::uint64_t id = first_id + k;
    for (int j = 0; j < obs_dim; ++j) r.obs.push_back(obs_value(id, j));
    for (int j = 0; j < act_dim; ++j) r.action.push_back(act_value(id, j));
    r.reward.push_back(static_cast<float>(id));
    for (int j = 0; j < obs_dim; ++j) r.next_obs.push_back(next_value(id, j));
    r.done.push_back(done_value(id));
  }
  return r;
}

Status insert_ids(ReplayBuffer& rb, std::uint64_t first_id, std::size_t n) {
  const Rows r = make_rows(first_id, n, rb.config().obs_dim, rb.config().action_dim);
  return rb.insert(n, r.obs, r.action, r.reward, r.next_obs, r.done, 0ms);
}

ReplayConfig small_config(std::size_t capacity, bool prioritized = false) {
  ReplayConfig c;
  c.capacity = capacity;
  c.obs_dim = kObs;
  c.action_dim = kAct;
  c.prioritized = prioritized;
  c.min_size_to_sample = 1;
  c.samples_per_insert = 0.0;  // no ratio limit in these tests
  return c;
}

// Checks that every row of the batch is one whole transition and returns the ids.
std::vector<std::uint64_t> checked_ids(const Batch& b) {
  std::vector<std::uint64_t> ids;
  for (std::size_t i = 0; i < b.size; ++i) {
    const auto id = static_cast<std::uint64_t>(b.reward[i]);
    EXPECT_EQ(static_cast<float>(id), b.reward[i]);
    for (int j = 0; j < b.obs_dim; ++j) {
      EXPECT_EQ(b.obs[i * static_cast<std::size_t>(b.obs_dim) + static_cast<std::size_t>(j)], obs_value(id, j));
      EXPECT_EQ(b.next_obs[i * static_cast<std::size_t>(b.obs_dim) + static_cast<std::size_t>(j)],
                next_value(id, j));
    }
    for (int j = 0; j < b.action_dim; ++j) {
      EXPECT_EQ(b.action[i * static_cast<std::size_t>(b.action_dim) + static_cast<std::size_t>(j)],
                act_value(id, j));
    }
    EXPECT_EQ(b.done[i], done_value(id));
    ids.push_back(id);
  }
  return ids;
}

// Sampling frequency of each slot over `calls` batches of `n`.
std::vector<double> slot_frequencies(ReplayBuffer& rb, Rng& rng, std::size_t n, int calls) {
  std::vector<double> count(rb.config().capacity, 0.0);
  Batch b;
  for (int c = 0; c < calls; ++c) {
    EXPECT_EQ(rb.sample(n, rng, b, 0ms), Status::kOk);
    for (std::size_t i = 0; i < n; ++i) count[b.index[i]] += 1.0;
  }
  for (auto& x : count) x /= static_cast<double>(n) * calls;
  return count;
}

void expect_invalid(const ReplayConfig& c, const std::string& field) {
  try {
    ReplayBuffer rb(c);
    ADD_FAILURE() << "no exception for invalid " << field;
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
  }
}

TEST(ReplayConfig, InvalidFieldsThrowNamingTheField) {
  const ReplayConfig ok = small_config(10);
  EXPECT_NO_THROW(ReplayBuffer{ok});
  auto c = ok;
  c.capacity = 0;
  expect_invalid(c, "capacity");
  c = ok;
  c.obs_dim = 0;
  expect_invalid(c, "obs_dim");
  c = ok;
  c.action_dim = -1;
  expect_invalid(c, "action_dim");
  c = ok;
  c.priority_exponent = -0.1;
  expect_invalid(c, "priority_exponent");
  c = ok;
  c.importance_exponent = -1.0;
  expect_invalid(c, "importance_exponent");
  c = ok;
  c.importance_exponent = std::nan("");
  expect_invalid(c, "importance_exponent");
  c = ok;
  c.initial_priority = 0.0;
  expect_invalid(c, "initial_priority");
  c = ok;
  c.error_buffer = -1.0;
  expect_invalid(c, "error_buffer");
  c = ok;
  c.min_size_to_sample = 11;
  expect_invalid(c, "min_size_to_sample");
  c = ok;
  c.samples_per_insert = std::nan("");
  expect_invalid(c, "samples_per_insert");
}

TEST(ReplayBuffer, InsertSpanSizesAreValidated) {
  ReplayBuffer rb(small_config(10));
  const Rows r = make_rows(0, 4);
  EXPECT_EQ(rb.insert(4, r.obs, r.action, r.reward, r.next_obs, r.done, 0ms), Status::kOk);
  const std::span<const float> obs(r.obs), act(r.action), rew(r.reward), nxt(r.next_obs), dn(r.done);
  EXPECT_THROW(rb.insert(5, obs, act, rew, nxt, dn, 0ms), std::invalid_argument);
  EXPECT_THROW(rb.insert(4, obs.first(11), act, rew, nxt, dn, 0ms), std::invalid_argument);
  EXPECT_THROW(rb.insert(4, obs, act.first(7), rew, nxt, dn, 0ms), std::invalid_argument);
  EXPECT_THROW(rb.insert(4, obs, act, rew.first(3), nxt, dn, 0ms), std::invalid_argument);
  EXPECT_THROW(rb.insert(4, obs, act, rew, nxt.first(3), dn, 0ms), std::invalid_argument);
  EXPECT_THROW(rb.insert(4, obs, act, rew, nxt, dn.first(2), 0ms), std::invalid_argument);
  // Nothing was inserted by the failed calls.
  EXPECT_EQ(rb.size(), 4u);
  EXPECT_EQ(rb.stats().inserted, 4u);
}

TEST(ReplayBuffer, WrapKeepsExactlyTheNewestItems) {
  constexpr std::size_t cap = 16;
  ReplayBuffer rb(small_config(cap));
  // 2.5x capacity in batches of 7, so several inserts straddle the wrap boundary.
  std::uint64_t id = 0;
  while (id < 40) {
    const std::size_t n = std::min<std::size_t>(7, 40 - id);
    ASSERT_EQ(insert_ids(rb, id, n), Status::kOk);
    id += n;
    EXPECT_EQ(rb.size(), std::min<std::size_t>(id, cap));
  }
  EXPECT_EQ(rb.size(), cap);
  EXPECT_EQ(rb.stats().inserted, 40u);
  Rng rng(11);
  Batch b;
  std::set<std::uint64_t> seen;
  for (int c = 0; c < 50; ++c) {
    ASSERT_EQ(rb.sample(64, rng, b, 0ms), Status::kOk);
    const auto ids = checked_ids(b);
    for (std::size_t i = 0; i < ids.size(); ++i) {
      EXPECT_EQ(b.index[i], ids[i] % cap) << "item " << ids[i] << " in the wrong slot";
      seen.insert(ids[i]);
    }
  }
  std::set<std::uint64_t> expected;
  for (std::uint64_t k = 40 - cap; k < 40; ++k) expected.insert(k);
  EXPECT_EQ(seen, expected);
}

TEST(ReplayBuffer, SingleInsertAcrossTheWrapBoundary) {
  constexpr std::size_t cap = 10;
  ReplayBuffer rb(small_config(cap));
  ASSERT_EQ(insert_ids(rb, 0, 7), Status::kOk);
  ASSERT_EQ(insert_ids(rb, 7, 6), Status::kOk);  // slots 7, 8, 9, 0, 1, 2
  EXPECT_EQ(rb.size(), cap);
  Rng rng(5);
  Batch b;
  std::set<std::uint64_t> seen;
  for (int c = 0; c < 40; ++c) {
    ASSERT_EQ(rb.sample(32, rng, b, 0ms), Status::kOk);
    const auto ids = checked_ids(b);
    for (std::size_t i = 0; i < ids.size(); ++i) {
      EXPECT_EQ(b.index[i], ids[i] % cap);
      seen.insert(ids[i]);
    }
  }
  EXPECT_EQ(seen, (std::set<std::uint64_t>{3, 4, 5, 6, 7, 8, 9, 10, 11, 12}));
}

TEST(ReplayBuffer, InsertLargerThanCapacityKeepsTheLastRows) {
  constexpr std::size_t cap = 8;
  ReplayBuffer rb(small_config(cap));
  ASSERT_EQ(insert_ids(rb, 0, 3), Status::kOk);
  ASSERT_EQ(insert_ids(rb, 3, 20), Status::kOk);  // ids 3..22, only 15..22 survive
  EXPECT_EQ(rb.size(), cap);
  EXPECT_EQ(rb.stats().inserted, 23u);
  ASSERT_EQ(insert_ids(rb, 23, 1), Status::kOk);  // the ring position is still consistent
  Rng rng(9);
  Batch b;
  std::set<std::uint64_t> seen;
  for (int c = 0; c < 40; ++c) {
    ASSERT_EQ(rb.sample(32, rng, b, 0ms), Status::kOk);
    const auto ids = checked_ids(b);
    for (std::size_t i = 0; i < ids.size(); ++i) {
      EXPECT_EQ(b.index[i], ids[i] % cap);
      seen.insert(ids[i]);
    }
  }
  EXPECT_EQ(seen, (std::set<std::uint64_t>{16, 17, 18, 19, 20, 21, 22, 23}));
}

TEST(ReplayBuffer, BatchRowsAreWholeTransitions) {
  ReplayBuffer rb(small_config(100));
  ASSERT_EQ(insert_ids(rb, 1000, 100), Status::kOk);
  Rng rng(3);
  Batch b;
  ASSERT_EQ(rb.sample(500, rng, b, 0ms), Status::kOk);
  EXPECT_EQ(b.size, 500u);
  EXPECT_EQ(b.obs_dim, kObs);
  EXPECT_EQ(b.action_dim, kAct);
  ASSERT_EQ(b.obs.size(), 500u * kObs);
  ASSERT_EQ(b.next_obs.size(), 500u * kObs);
  ASSERT_EQ(b.action.size(), 500u * kAct);
  ASSERT_EQ(b.reward.size(), 500u);
  ASSERT_EQ(b.done.size(), 500u);
  ASSERT_EQ(b.weight.size(), 500u);
  ASSERT_EQ(b.index.size(), 500u);
  const auto ids = checked_ids(b);
  for (std::size_t i = 0; i < ids.size(); ++i) {
    EXPECT_EQ(b.index[i], ids[i] - 1000);
    EXPECT_EQ(b.weight[i], 1.0f);
  }
  // A smaller batch into the same Batch resizes it.
  ASSERT_EQ(rb.sample(7, rng, b, 0ms), Status::kOk);
  EXPECT_EQ(b.size, 7u);
  EXPECT_EQ(b.obs.size(), 7u * kObs);
  checked_ids(b);
  EXPECT_EQ(rb.stats().sampled, 507u);
}

TEST(ReplayBuffer, UniformSamplingChiSquare) {
  constexpr std::size_t items = 20;
  ReplayBuffer rb(small_config(items));
  ASSERT_EQ(insert_ids(rb, 0, items), Status::kOk);
  Rng rng(2024);
  const auto freq = slot_frequencies(rb, rng, 1000, 200);  // 200k samples
  const double total = 200000.0, expected = total / items;
  double chi2 = 0.0;
  for (double f : freq) chi2 += (f * total - expected) * (f * total - expected) / expected;
  // 19 degrees of freedom: P(chi2 > 43.8) = 0.001. Generous bound, fixed seed.
  EXPECT_LT(chi2, 50.0);
}

TEST(ReplayBuffer, UniformChiSquareDetectsBias) {
  // Sanity check of the statistic itself: a buffer with only 19 of 20 slots filled, judged
  // against 20 equiprobable slots, must fail the bound by far.
  ReplayBuffer rb(small_config(20));
  ASSERT_EQ(insert_ids(rb, 0, 19), Status::kOk);
  Rng rng(2024);
  const auto freq = slot_frequencies(rb, rng, 1000, 200);
  double chi2 = 0.0;
  for (double f : freq) chi2 += (f * 200000.0 - 10000.0) * (f * 200000.0 - 10000.0) / 10000.0;
  EXPECT_GT(chi2, 50.0);
  EXPECT_EQ(freq[19], 0.0);
}

TEST(ReplayBuffer, SameSeedSameBatches) {
  for (bool prioritized : {false, true}) {
    ReplayBuffer a(small_config(50, prioritized)), b(small_config(50, prioritized));
    ASSERT_EQ(insert_ids(a, 0, 50), Status::kOk);
    ASSERT_EQ(insert_ids(b, 0, 50), Status::kOk);
    if (prioritized) {
      std::vector<std::uint64_t> idx;
      std::vector<double> p;
      for (std::uint64_t k = 0; k < 50; ++k) {
        idx.push_back(k);
        p.push_back(0.1 + static_cast<double>(k % 7));
      }
      a.update_priorities(idx, p);
      b.update_priorities(idx, p);
    }
    Rng ra(77), rb(77), rc(78);
    Batch ba, bb, bc;
    int differ = 0;
    for (int c = 0; c < 10; ++c) {
      ASSERT_EQ(a.sample(64, ra, ba, 0ms), Status::kOk);
      ASSERT_EQ(b.sample(64, rb, bb, 0ms), Status::kOk);
      ASSERT_EQ(b.sample(64, rc, bc, 0ms), Status::kOk);
      EXPECT_EQ(ba.index, bb.index);
      EXPECT_EQ(ba.obs, bb.obs);
      EXPECT_EQ(ba.action, bb.action);
      EXPECT_EQ(ba.reward, bb.reward);
      EXPECT_EQ(ba.next_obs, bb.next_obs);
      EXPECT_EQ(ba.done, bb.done);
      EXPECT_EQ(ba.weight, bb.weight);
      differ += ba.index != bc.index;
    }
    EXPECT_GT(differ, 0) << "a different seed should give different batches";
  }
}

// ------------------------------------------------------------------------------ prioritized

TEST(PrioritizedReplay, FrequenciesProportionalToPriorityPowAlpha) {
  struct Case {
    double alpha;
    std::vector<double> p;
  };
  // alpha = 1 on 1,2,3,4 and alpha = 0.5 on 1,4,9,16: both must give 0.1, 0.2, 0.3, 0.4.
  for (const Case& cs : {Case{1.0, {1, 2, 3, 4}}, Case{0.5, {1, 4, 9, 16}}}) {
    auto cfg = small_config(4, true);
    cfg.priority_exponent = cs.alpha;
    ReplayBuffer rb(cfg);
    ASSERT_EQ(insert_ids(rb, 0, 4), Status::kOk);
    const std::vector<std::uint64_t> idx{0, 1, 2, 3};
    rb.update_priorities(idx, cs.p);
    Rng rng(31);
    const auto f = slot_frequencies(rb, rng, 256, 800);
    for (int k = 0; k < 4; ++k) EXPECT_NEAR(f[static_cast<std::size_t>(k)], 0.1 * (k + 1), 0.01) << "alpha " << cs.alpha;
  }
}

TEST(PrioritizedReplay, AlphaZeroIsUniform) {
  auto cfg = small_config(5, true);
  cfg.priority_exponent = 0.0;
  ReplayBuffer rb(cfg);
  ASSERT_EQ(insert_ids(rb, 0, 5), Status::kOk);
  rb.update_priorities(std::vector<std::uint64_t>{0, 1, 2, 3, 4}, std::vector<double>{0.01, 1, 5, 50, 500});
  Rng rng(8);
  const auto f = slot_frequencies(rb, rng, 100, 1000);
  for (double x : f) EXPECT_NEAR(x, 0.2, 0.01);
  Batch b;
  ASSERT_EQ(rb.sample(10, rng, b, 0ms), Status::kOk);
  for (float w : b.weight) EXPECT_FLOAT_EQ(w, 1.0f);
}

TEST(PrioritizedReplay, ImportanceWeightsByHand) {
  // Priorities 1, 1, 2 (alpha 1), N = 3, total 4. A stratified batch of 4 has segments
  // [0,1) -> slot 0, [1,2) -> slot 1, [2,3) and [3,4) -> slot 2, whatever the draws.
  // P = 1/4, 1/4, 1/2; w = (N P)^-beta.
  for (double beta : {1.0, 0.5, 0.0}) {
    auto cfg = small_config(3, true);
    cfg.priority_exponent = 1.0;
    cfg.importance_exponent = beta;
    ReplayBuffer rb(cfg);
    ASSERT_EQ(insert_ids(rb, 0, 3), Status::kOk);
    rb.update_priorities(std::vector<std::uint64_t>{0, 1, 2}, std::vector<double>{1, 1, 2});
    Rng rng(1);
    Batch b;
    for (int c = 0; c < 20; ++c) {
      ASSERT_EQ(rb.sample(4, rng, b, 0ms), Status::kOk);
      ASSERT_EQ(b.index, (std::vector<std::uint64_t>{0, 1, 2, 2}));
      const double w01 = std::pow(3.0 * 0.25, -beta), w2 = std::pow(3.0 * 0.5, -beta);
      const double wmax = std::max(w01, w2);
      EXPECT_NEAR(b.weight[0], w01 / wmax, 1e-6);
      EXPECT_NEAR(b.weight[1], w01 / wmax, 1e-6);
      EXPECT_NEAR(b.weight[2], w2 / wmax, 1e-6);
      EXPECT_NEAR(b.weight[3], w2 / wmax, 1e-6);
    }
    if (beta == 1.0) {
      EXPECT_NEAR(b.weight[2], 0.5, 1e-6);
    }
    if (beta == 0.5) {
      EXPECT_NEAR(b.weight[2], std::sqrt(0.5), 1e-6);
    }
  }
}

TEST(PrioritizedReplay, WeightsNormalisedByTheBatchMaximum) {
  // Priorities 1 and 3 (alpha 1, beta 1): a batch of 1 drawn from the heavy item alone has
  // weight 1 (it is its own maximum); in a batch with both, the heavy one has 1/3.
  auto cfg = small_config(2, true);
  cfg.priority_exponent = 1.0;
  cfg.importance_exponent = 1.0;
  ReplayBuffer rb(cfg);
  ASSERT_EQ(insert_ids(rb, 0, 2), Status::kOk);
  rb.update_priorities(std::vector<std::uint64_t>{0, 1}, std::vector<double>{1, 3});
  Rng rng(4);
  Batch b;
  ASSERT_EQ(rb.sample(4, rng, b, 0ms), Status::kOk);
  ASSERT_EQ(b.index, (std::vector<std::uint64_t>{0, 1, 1, 1}));
  EXPECT_NEAR(b.weight[0], 1.0, 1e-6);
  EXPECT_NEAR(b.weight[1], 1.0 / 3.0, 1e-6);
  int heavy_alone = 0;
  for (int c = 0; c < 200; ++c) {
    ASSERT_EQ(rb.sample(1, rng, b, 0ms), Status::kOk);
    EXPECT_FLOAT_EQ(b.weight[0], 1.0f);
    heavy_alone += b.index[0] == 1;
  }
  EXPECT_GT(heavy_alone, 100);
}

TEST(PrioritizedReplay, UpdatePrioritiesChangesFrequencies) {
  auto cfg = small_config(4, true);
  cfg.priority_exponent = 1.0;
  ReplayBuffer rb(cfg);
  ASSERT_EQ(insert_ids(rb, 0, 4), Status::kOk);
  Rng rng(12);
  auto f = slot_frequencies(rb, rng, 200, 500);
  for (double x : f) EXPECT_NEAR(x, 0.25, 0.01);  // all new items share the initial priority
  rb.update_priorities(std::vector<std::uint64_t>{0}, std::vector<double>{7.0});
  f = slot_frequencies(rb, rng, 200, 500);
  EXPECT_NEAR(f[0], 0.7, 0.01);
  for (std::size_t k = 1; k < 4; ++k) EXPECT_NEAR(f[k], 0.1, 0.01);
  // A zero priority is never sampled.
  rb.update_priorities(std::vector<std::uint64_t>{1}, std::vector<double>{0.0});
  f = slot_frequencies(rb, rng, 200, 200);
  EXPECT_EQ(f[1], 0.0);
}

TEST(PrioritizedReplay, NewItemsGetTheMaxPriority) {
  auto cfg = small_config(8, true);
  cfg.priority_exponent = 1.0;
  cfg.initial_priority = 1.0;
  ReplayBuffer rb(cfg);
  ASSERT_EQ(insert_ids(rb, 0, 3), Status::kOk);
  rb.update_priorities(std::vector<std::uint64_t>{0, 1, 2}, std::vector<double>{1, 1, 8});  // max -> 8
  rb.update_priorities(std::vector<std::uint64_t>{2}, std::vector<double>{1});              // max stays 8
  ASSERT_EQ(insert_ids(rb, 3, 1), Status::kOk);
  Rng rng(6);
  const auto f = slot_frequencies(rb, rng, 110, 1000);
  EXPECT_NEAR(f[3], 8.0 / 11.0, 0.01);
  for (std::size_t k = 0; k < 3; ++k) EXPECT_NEAR(f[k], 1.0 / 11.0, 0.01);
}

TEST(PrioritizedReplay, OverwrittenSlotGetsTheNewItemsPriority) {
  auto cfg = small_config(4, true);
  cfg.priority_exponent = 1.0;
  ReplayBuffer rb(cfg);
  ASSERT_EQ(insert_ids(rb, 0, 4), Status::kOk);
  rb.update_priorities(std::vector<std::uint64_t>{0, 1, 2, 3}, std::vector<double>{0, 1, 1, 2});  // max 2
  Rng rng(10);
  auto f = slot_frequencies(rb, rng, 100, 100);
  EXPECT_EQ(f[0], 0.0);
  ASSERT_EQ(insert_ids(rb, 4, 1), Status::kOk);  // overwrites slot 0 with item 4 at priority 2
  f = slot_frequencies(rb, rng, 120, 1000);
  EXPECT_NEAR(f[0], 2.0 / 6.0, 0.01);
  Batch b;
  ASSERT_EQ(rb.sample(50, rng, b, 0ms), Status::kOk);
  const auto ids = checked_ids(b);
  for (std::size_t i = 0; i < ids.size(); ++i) {
    if (b.index[i] == 0) {
      EXPECT_EQ(ids[i], 4u);
    }
  }
}

TEST(PrioritizedReplay, AllZeroPrioritiesFallBackToUniform) {
  auto cfg = small_config(4, true);
  ReplayBuffer rb(cfg);
  ASSERT_EQ(insert_ids(rb, 0, 4), Status::kOk);
  rb.update_priorities(std::vector<std::uint64_t>{0, 1, 2, 3}, std::vector<double>{0, 0, 0, 0});
  Rng rng(2);
  Batch b;
  ASSERT_EQ(rb.sample(64, rng, b, 0ms), Status::kOk);
  checked_ids(b);
  for (float w : b.weight) EXPECT_EQ(w, 1.0f);
}

TEST(PrioritizedReplay, UpdatePrioritiesValidation) {
  ReplayBuffer rb(small_config(8, true));
  ASSERT_EQ(insert_ids(rb, 0, 4), Status::kOk);
  EXPECT_THROW(rb.update_priorities(std::vector<std::uint64_t>{0, 1}, std::vector<double>{1}), std::invalid_argument);
  EXPECT_THROW(rb.update_priorities(std::vector<std::uint64_t>{4}, std::vector<double>{1}), std::out_of_range);
  EXPECT_THROW(rb.update_priorities(std::vector<std::uint64_t>{0}, std::vector<double>{-1}), std::invalid_argument);
  EXPECT_THROW(rb.update_priorities(std::vector<std::uint64_t>{0}, std::vector<double>{std::nan("")}),
               std::invalid_argument);
  // Uniform buffers ignore priorities.
  ReplayBuffer uniform(small_config(8, false));
  ASSERT_EQ(insert_ids(uniform, 0, 4), Status::kOk);
  EXPECT_NO_THROW(uniform.update_priorities(std::vector<std::uint64_t>{0}, std::vector<double>{5}));
}

TEST(PrioritizedReplay, UpdatesNamedBySlotAndGenerationSkipOverwrittenAndUnknownSlots) {
  auto cfg = small_config(4, true);
  cfg.priority_exponent = 1.0;
  ReplayBuffer rb(cfg);
  ASSERT_EQ(insert_ids(rb, 0, 3), Status::kOk);
  Rng rng(3);
  Batch b;
  ASSERT_EQ(rb.sample(64, rng, b, 0ms), Status::kOk);
  const auto ids = checked_ids(b);
  for (std::size_t i = 0; i < ids.size(); ++i) EXPECT_EQ(b.generation[i], ids[i]);  // slot k holds insert k
  // Two more inserts: item 3 goes to slot 3, item 4 overwrites slot 0 (generation 4 now).
  ASSERT_EQ(insert_ids(rb, 3, 2), Status::kOk);
  const std::vector<std::uint64_t> slot{0, 1, 2, 3, 9};
  const std::vector<std::uint64_t> gen{0, 1, 2, 2, 9};  // slot 0: stale; slot 3: never that; 9: no such slot
  const std::vector<double> prio{50, 0, 0, 50, 50};
  EXPECT_EQ(rb.update_priorities(slot, gen, prio), 3u);
  // Applied: slots 1 and 2 to 0. Slots 0 and 3 keep the initial priority: only they are sampled, equally.
  const auto f = slot_frequencies(rb, rng, 100, 200);
  EXPECT_EQ(f[1], 0.0);
  EXPECT_EQ(f[2], 0.0);
  EXPECT_NEAR(f[0], 0.5, 0.02);
  EXPECT_NEAR(f[3], 0.5, 0.02);
  // The current generations are accepted.
  EXPECT_EQ(rb.update_priorities(std::vector<std::uint64_t>{0, 3}, std::vector<std::uint64_t>{4, 3},
                                 std::vector<double>{1, 3}),
            0u);
  const auto g = slot_frequencies(rb, rng, 100, 200);
  EXPECT_NEAR(g[3], 0.75, 0.02);
  // Sizes that differ and bad priorities are programming errors.
  EXPECT_THROW(rb.update_priorities(std::vector<std::uint64_t>{0}, std::vector<std::uint64_t>{}, std::vector<double>{1}),
               std::invalid_argument);
  EXPECT_THROW(rb.update_priorities(std::vector<std::uint64_t>{0}, std::vector<std::uint64_t>{4},
                                    std::vector<double>{std::nan("")}),
               std::invalid_argument);
  // A uniform buffer ignores them all.
  ReplayBuffer uniform(small_config(4, false));
  ASSERT_EQ(insert_ids(uniform, 0, 2), Status::kOk);
  EXPECT_EQ(uniform.update_priorities(slot, gen, prio), 0u);
}

TEST(PrioritizedReplay, RestoredItemsGetGenerationsNoNewInsertReuses) {
  auto cfg = small_config(8, true);
  ReplayBuffer a(cfg);
  ASSERT_EQ(insert_ids(a, 0, 5), Status::kOk);
  ReplayBuffer b(cfg);
  b.restore_state(a.save_state());
  ASSERT_EQ(insert_ids(b, 5, 3), Status::kOk);
  Rng rng(4);
  Batch s;
  ASSERT_EQ(b.sample(256, rng, s, 0ms), Status::kOk);
  std::set<std::pair<std::uint64_t, std::uint64_t>> seen;  // (slot, generation)
  std::set<std::uint64_t> gens;
  for (std::size_t i = 0; i < s.size; ++i) {
    seen.insert({s.index[i], s.generation[i]});
    gens.insert(s.generation[i]);
  }
  EXPECT_EQ(seen.size(), gens.size()) << "one generation per slot, never shared";
  EXPECT_EQ(gens.size(), 8u);
  EXPECT_EQ(*gens.rbegin(), 7u);
}

// A streamed snapshot (save_header() + save_chunk() per slot range) restores to exactly the
// state save_state() gives, and each chunk's size is the one announced before it was copied.
TEST(ReplaySnapshot, ChunksRestoreTheSameStateAsTheFlatArrays) {
  for (const bool prioritized : {false, true}) {
    auto cfg = small_config(50, prioritized);
    ReplayBuffer a(cfg);
    ASSERT_EQ(insert_ids(a, 0, 73), Status::kOk);  // wrapped: next 23, full
    if (prioritized) {
      const std::vector<std::uint64_t> slot{3, 17, 40};
      const std::vector<std::uint64_t> gen{53, 67, 40};
      ASSERT_EQ(a.update_priorities(slot, gen, std::vector<double>{0.5, 7.0, 2.25}), 0u);
    }
    config::ReplayState streamed = a.save_header();
    EXPECT_EQ(streamed.obs_size(), 0);
    for (std::uint64_t first = 0; first < streamed.size(); first += 16) {
      const std::uint64_t count = std::min<std::uint64_t>(16, streamed.size() - first);
      auto* c = streamed.add_chunks();
      a.save_chunk(first, count, *c);
      EXPECT_EQ(c->ByteSizeLong(), a.chunk_byte_size(first, count)) << first;
    }
    ReplayBuffer from_chunks(cfg), from_flat(cfg);
    from_chunks.restore_state(streamed);
    from_flat.restore_state(a.save_state());
    EXPECT_EQ(from_chunks.save_state().SerializeAsString(), a.save_state().SerializeAsString()) << prioritized;
    EXPECT_EQ(from_flat.save_state().SerializeAsString(), a.save_state().SerializeAsString()) << prioritized;
    Rng r1(9), r2(9);
    Batch b1, b2;
    ASSERT_EQ(from_chunks.sample(32, r1, b1, 0ms), Status::kOk);
    ASSERT_EQ(from_flat.sample(32, r2, b2, 0ms), Status::kOk);
    EXPECT_EQ(checked_ids(b1), checked_ids(b2));
  }
}

// The snapshot file (replay/snapshot_file.h): written from the live buffer in chunks and read
// back in two passes, it restores the same state, with the small fields kept; `check` runs
// before the buffer is touched, and a refusal there leaves it as it was; a damaged file is a
// CheckpointError.
TEST(ReplaySnapshot, FileRoundTripsInChunks) {
  auto cfg = small_config(50, true);
  ReplayBuffer a(cfg);
  ASSERT_EQ(insert_ids(a, 0, 73), Status::kOk);
  config::ReplaySnapshot snap;
  snap.set_config("replay { capacity: 50 }");
  snap.set_served_updates(1234);
  *snap.mutable_replay() = a.save_header();
  const std::string path = (std::filesystem::temp_directory_path() / ("replay_snap_" + std::to_string(::getpid()))).string();
  write_snapshot_file(path, snap, a, 16);  // 4 chunks of <= 16 slots
  ReplayBuffer b(cfg);
  int checked = 0;
  const auto got = read_snapshot_file(path, b, [&](const config::ReplaySnapshot& s) {
    ++checked;
    EXPECT_EQ(s.config(), "replay { capacity: 50 }");
    EXPECT_EQ(b.stats().inserted, 0u);  // not touched yet
  });
  EXPECT_EQ(checked, 1);
  EXPECT_EQ(got.served_updates(), 1234u);
  EXPECT_EQ(got.replay().chunks_size(), 0);
  EXPECT_EQ(b.save_state().SerializeAsString(), a.save_state().SerializeAsString());

  ReplayBuffer c(cfg);
  ASSERT_EQ(insert_ids(c, 500, 3), Status::kOk);
  EXPECT_THROW(read_snapshot_file(path, c, [](const config::ReplaySnapshot&) { throw CheckpointError("refused"); }),
               CheckpointError);
  EXPECT_EQ(c.stats().inserted, 3u);  // refused before the buffer was touched
  {
    std::fstream f(path, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(200);
    f.put('\x7f');
  }
  ReplayBuffer d(cfg);
  EXPECT_THROW(read_snapshot_file(path, d, [](const config::ReplaySnapshot&) {}), CheckpointError);
  std::filesystem::remove(path);
}

// Inserts go on between the header and the chunks: a slot overwritten meanwhile is saved with
// its newer transition, whole, and the ring restarts at the header's position.
TEST(ReplaySnapshot, ASlotOverwrittenAfterTheHeaderIsSavedWhole) {
  auto cfg = small_config(10);
  ReplayBuffer a(cfg);
  ASSERT_EQ(insert_ids(a, 0, 10), Status::kOk);
  config::ReplayState s = a.save_header();
  ASSERT_EQ(insert_ids(a, 100, 2), Status::kOk);  // overwrites slots 0 and 1
  a.save_chunk(0, 10, *s.add_chunks());
  ReplayBuffer b(cfg);
  b.restore_state(s);
  EXPECT_EQ(b.stats().inserted, 10u);
  Rng rng(1);
  Batch batch;
  ASSERT_EQ(b.sample(200, rng, batch, 0ms), Status::kOk);
  std::set<std::uint64_t> ids;
  for (auto id : checked_ids(batch)) ids.insert(id);
  EXPECT_TRUE(ids.count(100) && ids.count(101) && !ids.count(0) && !ids.count(1));
  ASSERT_EQ(insert_ids(b, 200, 2), Status::kOk);  // the ring goes on at slot 0, as at the header
  ASSERT_EQ(b.sample(400, rng, batch, 0ms), Status::kOk);
  ids.clear();
  for (auto id : checked_ids(batch)) ids.insert(id);
  EXPECT_TRUE(ids.count(200) && ids.count(201) && !ids.count(100) && !ids.count(101));
}

TEST(ReplaySnapshot, ChunksThatDoNotTileTheSlotsAreRefused) {
  auto cfg = small_config(20);
  ReplayBuffer a(cfg);
  ASSERT_EQ(insert_ids(a, 0, 12), Status::kOk);
  auto expect_refused = [&](const config::ReplayState& s, const char* why) {
    ReplayBuffer b(cfg);
    try {
      b.restore_state(s);
      ADD_FAILURE() << "accepted: " << why;
    } catch (const CheckpointError& e) {
      EXPECT_NE(std::string(e.what()).find("replay state"), std::string::npos) << e.what();
    }
  };
  config::ReplayState gap = a.save_header();
  a.save_chunk(0, 5, *gap.add_chunks());
  a.save_chunk(6, 6, *gap.add_chunks());
  expect_refused(gap, "a gap at slot 5");
  config::ReplayState short_of = a.save_header();
  a.save_chunk(0, 11, *short_of.add_chunks());
  expect_refused(short_of, "11 of 12 slots");
  config::ReplayState both = a.save_state();
  a.save_chunk(0, 12, *both.add_chunks());
  expect_refused(both, "flat arrays and chunks");
  config::ReplayState torn = a.save_header();
  a.save_chunk(0, 12, *torn.add_chunks());
  torn.mutable_chunks(0)->mutable_obs()->RemoveLast();
  expect_refused(torn, "a chunk array one value short");
  EXPECT_THROW(a.save_chunk(5, 8, *torn.add_chunks()), std::out_of_range);
}

}  // namespace
}  // namespace skyforge::replay
