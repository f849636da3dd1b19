# actor: the actor core (policy inference with its normaliser, exploration noise). The actor
# process (tools/actor_node.h) wraps it with the simulator and DDS.
skyforge_library(actor_core SOURCES src/policy.cpp src/snapshot.cpp src/export.cpp src/rollout.cpp DEPS skyforge::common skyforge::sim skyforge::replay_core)
# The actor side of the wire (weights, episodes <-> DDS messages): the core stays free of them.
skyforge_library(actor_wire SOURCES src/wire.cpp DEPS skyforge::actor_core skyforge::sim skyforge_idl_types)

skyforge_executable(skyforge_actor SOURCES tools/actor_main.cpp tools/actor_node.cpp DEPS skyforge::actor_wire skyforge::replay_core skyforge::sim skyforge::dds CLI11::CLI11)
# The ONNX schema (onnx.proto from Debian's libonnx-dev) compiled by our own protoc into the
# build, rather than linking libonnx_proto: the generated code then always matches the protobuf
# the rest of the project links, and nothing of the ONNX runtime libraries is needed. Kept out
# of -Werror (it is not ours).
find_file(SKYFORGE_ONNX_PROTO onnx/onnx.proto PATHS /usr/include /usr/local/include
          DOC "onnx.proto (the ONNX schema, Debian package libonnx-dev)")
if(NOT SKYFORGE_ONNX_PROTO)
  message(FATAL_ERROR "onnx/onnx.proto not found: install libonnx-dev (deploy/install_deps.sh) "
                      "or pass -DSKYFORGE_ONNX_PROTO=/path/to/onnx/onnx.proto")
endif()
get_filename_component(ONNX_PROTO_ROOT ${SKYFORGE_ONNX_PROTO} DIRECTORY)
get_filename_component(ONNX_PROTO_ROOT ${ONNX_PROTO_ROOT} DIRECTORY)
set(ONNX_PROTO_OUT ${CMAKE_CURRENT_BINARY_DIR}/generated)
file(MAKE_DIRECTORY ${ONNX_PROTO_OUT}/onnx)
add_custom_command(
  OUTPUT ${ONNX_PROTO_OUT}/onnx/onnx.pb.cc ${ONNX_PROTO_OUT}/onnx/onnx.pb.h
  COMMAND protobuf::protoc --cpp_out=${ONNX_PROTO_OUT} -I${ONNX_PROTO_ROOT} ${SKYFORGE_ONNX_PROTO}
  DEPENDS ${SKYFORGE_ONNX_PROTO} protobuf::protoc
  COMMENT "protoc onnx/onnx.proto")
add_library(skyforge_onnx_proto STATIC ${ONNX_PROTO_OUT}/onnx/onnx.pb.cc)
# BEFORE: "onnx/onnx.pb.h" must be ours, never a header of an installed ONNX.
target_include_directories(skyforge_onnx_proto BEFORE PUBLIC ${ONNX_PROTO_OUT})
target_link_libraries(skyforge_onnx_proto PUBLIC protobuf::libprotobuf)
# Policy checkpoint -> ONNX model (actor network with its normaliser), kept apart from
# actor_core so that only the exporter links the ONNX schema.
skyforge_library(actor_onnx SOURCES src/export_onnx.cpp DEPS skyforge::actor_core skyforge_onnx_proto)

# Policy checkpoint -> dependency-free C header for flight controllers, or an ONNX model.
skyforge_executable(skyforge_export SOURCES tools/export_main.cpp DEPS skyforge::actor_core skyforge::actor_onnx CLI11::CLI11)
