# learner: TD3/DDPG core, curriculum controller and the single-process trainer (pure cores),
# plus the skyforge_train executable. The DDS learner process (tools/learner_node.h) wraps the same core.
skyforge_library(learner_core
  SOURCES src/td3.cpp src/update_step.cpp src/augment.cpp src/cadence.cpp src/curriculum.cpp src/trainer.cpp src/run_recorder.cpp src/run_dir.cpp src/evaluation.cpp src/sweep.cpp
  DEPS skyforge::common skyforge::replay_core skyforge::actor_core skyforge::sim)

skyforge_executable(skyforge_train SOURCES tools/train_main.cpp DEPS skyforge::learner_core CLI11::CLI11)
skyforge_executable(skyforge_learner SOURCES tools/learner_main.cpp tools/learner_node.cpp DEPS skyforge::learner_core skyforge::actor_wire skyforge::replay_wire skyforge::dds CLI11::CLI11)
skyforge_executable(skyforge_eval SOURCES tools/eval_main.cpp DEPS skyforge::learner_core CLI11::CLI11)
skyforge_executable(skyforge_print SOURCES tools/print_main.cpp tools/print_report.cpp DEPS skyforge::learner_core CLI11::CLI11)
