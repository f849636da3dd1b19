# actor: the actor core (policy inference with its normaliser, exploration noise). The actor
# process (issue 4) wraps it with the simulator and DDS.
skyforge_library(actor_core SOURCES src/policy.cpp src/snapshot.cpp src/export.cpp DEPS skyforge::common)

skyforge_executable(skyforge_actor SOURCES tools/actor_main.cpp tools/actor_node.cpp DEPS skyforge::actor_core skyforge::dds_bridge CLI11::CLI11)
# Policy checkpoint -> dependency-free C header for flight controllers.
skyforge_executable(skyforge_export SOURCES tools/export_main.cpp DEPS skyforge::actor_core CLI11::CLI11)
