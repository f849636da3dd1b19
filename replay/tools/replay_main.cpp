// skyforge_replay: the replay server of the distributed system (ReplayNode, replay_node.h).
#include <CLI/CLI.hpp>

#include "replay_node.h"
#include "skyforge/dds/process.h"

int main(int argc, char** argv) {
  CLI::App app{"skyforge_replay: the Skyforge replay server (DDS)"};
  app.option_defaults()->always_capture_default();  // --help shows every default
  skyforge::dds::ProcessOptions po;
  skyforge::replay_node::ReplayNode::Options opt;
  skyforge::dds::add_process_options(app, po);
  app.add_option("--snapshot-dir", opt.snapshot_dir,
                 "Write snapshots of the replay (replay_<n>.ckpt, every distributed.replay_snapshot_period_s and at "
                 "exit) here, and reload the newest at start");
  app.add_flag("--fresh", opt.fresh, "Start empty even if --snapshot-dir holds a snapshot");
  app.add_option("--duration", opt.duration_s, "Stop after this many seconds (0 = until SIGINT/SIGTERM)")
      ->check(CLI::Range(0.0, 1e9));
  CLI11_PARSE(app, argc, argv);
  return skyforge::dds::run_process("skyforge_replay", po, [&](const skyforge::config::Experiment& cfg) {
    skyforge::replay_node::ReplayNode node(cfg, po, opt);
    return node.run();
  });
}
