# sim: pure, deterministic quadrotor simulation (vehicle models, the paper's MDP, curriculum
# stages, batched stepping, PID baseline, toolpaths from slicers' G-code, the printing task). No
# DDS, no threads, no wall clock.
skyforge_library(sim
  SOURCES
    src/vehicle.cpp
    src/guidance_model.cpp
    src/rotor_model.cpp
    src/env.cpp
    src/batch_env.cpp
    src/env_state.cpp
    src/pid.cpp
    src/toolpath.cpp
    src/reference.cpp
    src/print.cpp
    src/print_task.cpp
  DEPS skyforge::common Eigen3::Eigen)

skyforge_executable(skyforge_sim SOURCES tools/sim_main.cpp DEPS skyforge::sim CLI11::CLI11)
skyforge_executable(skyforge_toolpath SOURCES tools/toolpath_main.cpp DEPS skyforge::sim CLI11::CLI11)
