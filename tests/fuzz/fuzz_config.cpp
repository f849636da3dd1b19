// Fuzz target: experiment config text (protobuf text format, overlays, validation). Any input
// must either resolve to a valid experiment or raise ConfigError; nothing else may escape.
#include "fuzz.h"
#include "skyforge/common/config.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    const auto cfg = skyforge::resolve_experiment(text, "fuzz");
    if (!skyforge::validate_experiment(cfg).empty()) std::abort();  // resolved means valid
  } catch (const skyforge::ConfigError&) {
  }
  return 0;
}

std::vector<std::string> skyforge_fuzz_seeds() {
  return {"", "seed: 3", "agent { actor_hidden: [64, 64] } trainer { total_steps: 10 }",
          "sim { model: ROTOR airframe { preset: \"crazyflie2\" } }", "curriculum { stage { name: \"x\" } }",
          "distributed { num_actors: 4 envs_per_actor: 2 }"};
}
