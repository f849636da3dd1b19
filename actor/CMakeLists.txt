# actor: the actor core (policy inference with its normaliser, exploration noise). The actor
# process (issue 4) wraps it with the simulator and DDS.
skyforge_library(actor_core SOURCES src/policy.cpp src/snapshot.cpp src/export.cpp src/rollout.cpp DEPS skyforge::common skyforge::sim skyforge::replay_core)
# The actor side of the wire (weights, episodes <-> DDS messages): the core stays free of them.
skyforge_library(actor_wire SOURCES src/wire.cpp DEPS skyforge::actor_core skyforge::sim skyforge_idl_types)

skyforge_executable(skyforge_actor SOURCES tools/actor_main.cpp tools/actor_node.cpp DEPS skyforge::actor_wire skyforge::replay_core skyforge::sim skyforge::dds CLI11::CLI11)
# Policy checkpoint -> dependency-free C header for flight controllers.
skyforge_executable(skyforge_export SOURCES tools/export_main.cpp DEPS skyforge::actor_core CLI11::CLI11)
