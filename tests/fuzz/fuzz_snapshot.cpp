// Fuzz target: policy checkpoints (PolicySnapshot protobuf bytes). Parsing and
// policy_from_snapshot must accept a valid checkpoint or reject it with std::runtime_error;
// an accepted policy must run on an observation and give finite actions in [-1, 1].
#include <cmath>
#include <stdexcept>

#include "fuzz.h"
#include "skyforge/actor/snapshot.h"
#include "skyforge/common/rng.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  skyforge::config::PolicySnapshot s;
  if (!s.ParseFromArray(data, static_cast<int>(size))) return 0;
  try {
    skyforge::actor::Policy p = skyforge::actor::policy_from_snapshot(s);
    if (p.obs_dim() > 4096) return 0;
    std::vector<float> obs(static_cast<std::size_t>(p.obs_dim()), 0.5f), act(static_cast<std::size_t>(p.action_dim()));
    p.act(obs, 1, act);
    for (float a : act)
      if (!std::isfinite(a) || (s.output() == "tanh" && std::abs(a) > 1.0f)) std::abort();
  } catch (const std::runtime_error&) {
  }
  return 0;
}

std::vector<std::string> skyforge_fuzz_seeds() {
  skyforge::nn::MlpSpec spec;
  spec.inputs = 13;
  spec.hidden = {8, 6};
  spec.outputs = 3;
  spec.output = skyforge::nn::Output::kTanh;
  skyforge::nn::Mlp net(spec);
  skyforge::Rng rng(5);
  net.init(rng);
  const std::vector<double> mean(13, 0.0), std(13, 1.0);
  const auto snap = skyforge::actor::make_snapshot(net, mean, std);
  return {snap.SerializeAsString()};
}
