// skyforge_learner: the learner process of the distributed system (LearnerNode, learner_node.h).
#include <CLI/CLI.hpp>

#include "learner_node.h"
#include "skyforge/dds/process.h"

int main(int argc, char** argv) {
  CLI::App app{"skyforge_learner: the Skyforge learner process (TD3/DDPG over DDS)"};
  app.option_defaults()->always_capture_default();  // --help shows every default
  skyforge::dds::ProcessOptions po;
  skyforge::learner_node::LearnerNode::Options opt;
  skyforge::dds::add_process_options(app, po);
  app.add_option("--run-dir", opt.run_dir, "Output directory (default: trainer.run_dir or runs/<name>)");
  app.add_option("--resume", opt.resume_path,
                 "Continue from a learner checkpoint (a learner_<updates>.ckpt file, or a run directory: its newest)");
  CLI11_PARSE(app, argc, argv);
  return skyforge::dds::run_process("skyforge_learner", po, [&](const skyforge::config::Experiment& cfg) {
    skyforge::learner_node::LearnerNode node(cfg, po, opt);
    return node.run();
  });
}
