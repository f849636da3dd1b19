// Fuzz target: samples as they arrive from the wire. The first byte picks a message type, the
// rest is its CDR payload (with encapsulation header) as a DDS peer would send it. Whatever the
// bytes, deserialization fails cleanly or yields a message that validate() accepts or rejects;
// an accepted one is then used exactly as the processes use it (stored in and sampled from a
// replay buffer, applied as weights and flown, split into mini-batches) and must not crash.
#include <fastdds/rtps/common/SerializedPayload.h>

#include <cstring>

#include "../dds/batch_util.h"
#include "fuzz.h"
#include "skyforge/actor/wire.h"
#include "skyforge/replay/wire.h"
#include "skyforge/dds/dds.h"
#include "skyforge/dds/validate.h"
#include "skyforge/idl/skyforgePubSubTypes.h"

namespace {

namespace msg = skyforge::msg;
namespace sd = skyforge::dds;
using eprosima::fastrtps::rtps::SerializedPayload_t;

template <class PubSub, class T>
bool decode(const std::uint8_t* data, std::size_t size, T& out) {
  SerializedPayload_t payload(static_cast<std::uint32_t>(size));
  if (size > 0) std::memcpy(payload.data, data, size);
  payload.length = static_cast<std::uint32_t>(size);
  sd::SafeType<PubSub> type;  // what the processes register (dds.h)
  return type.deserialize(&payload, &out);
}

template <class PubSub, class T>
std::string encode(std::uint8_t tag, T& sample) {
  PubSub type;
  const std::uint32_t n = type.getSerializedSizeProvider(&sample)();
  SerializedPayload_t payload(n);
  if (!type.serialize(&sample, &payload)) std::abort();
  std::string s(1, static_cast<char>(tag));
  s.append(reinterpret_cast<const char*>(payload.data), payload.length);
  return s;
}

skyforge::nn::Mlp small_actor() {
  skyforge::nn::MlpSpec spec;
  spec.inputs = 13;
  spec.hidden = {8};
  spec.outputs = 3;
  spec.output = skyforge::nn::Output::kTanh;
  skyforge::nn::Mlp m(spec);
  skyforge::Rng rng(3);
  m.init(rng);
  return m;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const std::uint8_t tag = data[0] % 9;
  ++data;
  --size;
  switch (tag) {
    case 0: {
      msg::TransitionBatch b;
      if (!decode<msg::TransitionBatchPubSubType>(data, size, b)) return 0;
      sd::TransitionLimits lim;
      if (sd::validate(b, lim)) return 0;
      skyforge::replay::ReplayConfig rc;
      rc.capacity = 256;
      rc.min_size_to_sample = 1;
      skyforge::replay::ReplayBuffer buf(rc);
      std::vector<float> done(b.count());
      for (std::size_t i = 0; i < done.size(); ++i) done[i] = b.done()[i];
      buf.insert(b.count(), b.obs(), b.action(), b.reward(), b.next_obs(), done, std::chrono::milliseconds(0));
      skyforge::Rng rng(1);
      skyforge::replay::Batch out;
      buf.sample(16, rng, out, std::chrono::milliseconds(0));
      break;
    }
    case 1: {
      msg::PolicyWeights w;
      if (!decode<msg::PolicyWeightsPubSubType>(data, size, w)) return 0;
      if (sd::validate(w, 13, 3)) return 0;
      skyforge::actor::Policy p;
      skyforge::actor::apply_weights(w, p);
      std::vector<float> obs(13, 0.25f), act(3);
      p.act(obs, 1, act);
      break;
    }
    case 2: {
      msg::SampleBatch sb;
      if (!decode<msg::SampleBatchPubSubType>(data, size, sb)) return 0;
      if (sd::validate(sb, 13, 3)) return 0;
      skyforge::replay::Batch b;
      for (std::size_t k = 0; k < sb.num_batches(); ++k) skyforge::replay::extract_minibatch(sb, k, b);
      break;
    }
    case 3: {
      msg::EpisodeBatch e;
      if (decode<msg::EpisodeBatchPubSubType>(data, size, e)) (void)sd::validate(e, 4);
      break;
    }
    case 4: {
      msg::SampleRequest r;
      if (decode<msg::SampleRequestPubSubType>(data, size, r)) (void)sd::validate(r, 1u << 22);
      break;
    }
    case 5: {
      msg::PriorityUpdate u;
      if (decode<msg::PriorityUpdatePubSubType>(data, size, u)) (void)sd::validate(u, 1000);
      break;
    }
    case 6: {
      msg::ReplayFlow f;
      if (decode<msg::ReplayFlowPubSubType>(data, size, f)) (void)sd::validate(f);
      break;
    }
    case 7: {
      msg::CurriculumStage s;
      if (decode<msg::CurriculumStagePubSubType>(data, size, s)) (void)sd::validate(s, 4);
      break;
    }
    default: {
      msg::Evaluation e;
      if (decode<msg::EvaluationPubSubType>(data, size, e)) (void)sd::validate(e);
    }
  }
  return 0;
}

std::vector<std::string> skyforge_fuzz_seeds() {
  std::vector<std::string> seeds;
  auto batch = sd::testing::make_batch(1, 7, 4);
  seeds.push_back(encode<msg::TransitionBatchPubSubType>(0, batch));
  const std::vector<double> mean(13, 0.0), std(13, 1.0);
  auto w = skyforge::actor::to_weights(small_actor(), mean, std, 3, 100);
  seeds.push_back(encode<msg::PolicyWeightsPubSubType>(1, w));
  skyforge::replay::Batch b;
  b.resize(4, 13, 3);
  msg::SampleBatch sb;
  skyforge::replay::fill_sample_batch(b, 2, 2, sb);
  sb.norm_mean(mean);
  sb.norm_std(std);
  seeds.push_back(encode<msg::SampleBatchPubSubType>(2, sb));
  std::vector<skyforge::sim::EpisodeSummary> eps(2);
  eps[0].end = skyforge::sim::EpisodeEnd::kSuccess;
  eps[1].end = skyforge::sim::EpisodeEnd::kCrash;
  msg::EpisodeBatch e;
  skyforge::actor::fill_episodes(eps, e);
  seeds.push_back(encode<msg::EpisodeBatchPubSubType>(3, e));
  msg::SampleRequest r;
  r.schema_version(msg::TYPES_VERSION);
  r.batch_size(256);
  r.num_batches(8);
  seeds.push_back(encode<msg::SampleRequestPubSubType>(4, r));
  msg::PriorityUpdate u;
  u.schema_version(msg::TYPES_VERSION);
  u.index({1, 2});
  u.priority({0.5, 2.0});
  seeds.push_back(encode<msg::PriorityUpdatePubSubType>(5, u));
  msg::ReplayFlow f;
  f.schema_version(msg::TYPES_VERSION);
  f.actor_id({0});
  f.last_seq({9});
  seeds.push_back(encode<msg::ReplayFlowPubSubType>(6, f));
  msg::CurriculumStage s;
  s.schema_version(msg::TYPES_VERSION);
  s.stage(1);
  s.name("C2");
  seeds.push_back(encode<msg::CurriculumStagePubSubType>(7, s));
  msg::Evaluation ev;
  ev.schema_version(msg::TYPES_VERSION);
  ev.stage_name("C1");
  ev.trials(4);
  ev.success_rate(0.5);
  ev.trajectory_points(2);
  ev.trajectory(std::vector<float>(14, 0.5f));
  seeds.push_back(encode<msg::EvaluationPubSubType>(8, ev));
  ev.print(true);  // a print: the tip, its reference and the bead
  ev.bead({0, 2});
  seeds.push_back(encode<msg::EvaluationPubSubType>(8, ev));
  return seeds;
}
