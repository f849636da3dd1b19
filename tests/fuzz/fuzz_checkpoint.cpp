// Fuzz target: trainer state checkpoints (TrainerCheckpoint payload bytes, behind the envelope
// whose CRC would stop almost every mutation before it got here). A payload either restores
// into a small trainer or is refused with an exception; a restored trainer must keep training
// without crashing. Also feeds the raw bytes to the envelope check (open_checkpoint).
#include <stdexcept>

#include "fuzz.h"
#include "skyforge/common/checkpoint.h"
#include "skyforge/common/config.h"
#include "skyforge/learner/trainer.h"

namespace {

const skyforge::config::Experiment& small_config() {
  static const skyforge::config::Experiment cfg = skyforge::resolve_experiment(
      "agent { actor_hidden: [8] critic_hidden: [8] batch_size: 8 } trainer { num_envs: 2 } "
      "replay { min_size_to_sample: 20 capacity: 64 prioritized: true } normalization { mode: RUNNING } "
      "env { task { time_limit_per_waypoint: 0.2 } }",
      "fuzz", {});
  return cfg;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  skyforge::config::TrainerCheckpoint ckpt;
  try {
    skyforge::open_checkpoint(bytes, "trainer", ckpt, "input");
  } catch (const skyforge::CheckpointError&) {
  }
  if (!ckpt.ParseFromArray(data, static_cast<int>(size))) return 0;
  try {
    skyforge::learner::Trainer t(small_config());
    t.restore_checkpoint(ckpt);
    for (int i = 0; i < 3; ++i) t.iterate();
  } catch (const std::exception&) {
  }
  return 0;
}

std::vector<std::string> skyforge_fuzz_seeds() {
  skyforge::learner::Trainer t(small_config());
  for (int i = 0; i < 40; ++i) t.iterate();  // past the minimum size: updates ran
  return {t.save_checkpoint().SerializeAsString(), t.save_checkpoint(false).SerializeAsString()};
}
