// skyforge_actor: one actor process of the distributed system (ActorNode, actor_node.h).
#include <CLI/CLI.hpp>

#include "actor_node.h"
#include "skyforge/dds/process.h"

int main(int argc, char** argv) {
  CLI::App app{"skyforge_actor: a Skyforge actor process (simulated quadrotors, DDS)"};
  app.option_defaults()->always_capture_default();  // --help shows every default
  skyforge::dds::ProcessOptions po;
  skyforge::actor_node::ActorNode::Options opt;
  skyforge::dds::add_process_options(app, po);
  app.add_option("--actor-id", opt.actor_id, "This actor's id (0..255): its seed stream and DDS key")
      ->check(CLI::Range(0, 255));
  app.add_flag("--bench-transport", opt.bench_transport,
               "Benchmark: publish synthetic transition batches as fast as the replay's flow allows (with --duration)");
  app.add_option("--duration", opt.duration_s, "Stop after this many seconds (0 = until SIGINT/SIGTERM)")
      ->check(CLI::Range(0.0, 1e9));
  CLI11_PARSE(app, argc, argv);
  return skyforge::dds::run_process("skyforge_actor", po, [&](const skyforge::config::Experiment& cfg) {
    skyforge::actor_node::ActorNode node(cfg, po, opt);
    return node.run();
  });
}
