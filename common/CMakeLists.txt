# common: configuration schema and loader, deterministic RNG, logging, neural networks (the one
# forward pass every process shares). Depends on nothing of ours.
set(PROTO_DIR ${CMAKE_CURRENT_SOURCE_DIR}/proto)
set(PROTOS ${PROTO_DIR}/skyforge/config/options.proto ${PROTO_DIR}/skyforge/config/config.proto
           ${PROTO_DIR}/skyforge/config/policy.proto ${PROTO_DIR}/skyforge/config/checkpoint.proto
           ${PROTO_DIR}/skyforge/config/eval.proto)

skyforge_embed_text(EMBED_DEFAULTS ${CMAKE_CURRENT_SOURCE_DIR}/config/defaults.pbtxt default_experiment_pbtxt)
skyforge_embed_text(EMBED_PAPER ${CMAKE_CURRENT_SOURCE_DIR}/config/airframes/paper_100g.pbtxt airframe_paper_100g_pbtxt)
skyforge_embed_text(EMBED_CF2 ${CMAKE_CURRENT_SOURCE_DIR}/config/airframes/crazyflie2.pbtxt airframe_crazyflie2_pbtxt)
skyforge_embed_text(EMBED_PRINTER ${CMAKE_CURRENT_SOURCE_DIR}/config/airframes/printer_100g.pbtxt airframe_printer_100g_pbtxt)
skyforge_embed_text(EMBED_ARM_SKYFORGE ${CMAKE_CURRENT_SOURCE_DIR}/config/arms/skyforge.pbtxt arm_skyforge_pbtxt)
skyforge_embed_text(EMBED_FLIGHT_COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/include/skyforge/flight/flight_command.h flight_command_h)
skyforge_embed_text(EMBED_ARM_PAPER ${CMAKE_CURRENT_SOURCE_DIR}/config/arms/paper.pbtxt arm_paper_pbtxt)

# Generated protobuf code (protoc run directly: the generated tree mirrors proto/), kept out of
# -Werror (it is not ours).
set(PROTO_OUT ${CMAKE_CURRENT_BINARY_DIR}/generated)
file(MAKE_DIRECTORY ${PROTO_OUT})
set(PROTO_SRCS)
foreach(proto ${PROTOS})
  file(RELATIVE_PATH rel ${PROTO_DIR} ${proto})
  string(REGEX REPLACE "\\.proto$" "" stem ${rel})
  list(APPEND PROTO_SRCS ${PROTO_OUT}/${stem}.pb.cc)
  add_custom_command(
    OUTPUT ${PROTO_OUT}/${stem}.pb.cc ${PROTO_OUT}/${stem}.pb.h
    COMMAND protobuf::protoc --cpp_out=${PROTO_OUT} -I${PROTO_DIR} ${proto}
    DEPENDS ${proto} protobuf::protoc
    COMMENT "protoc ${rel}")
endforeach()
add_library(skyforge_config_proto STATIC ${PROTO_SRCS})
target_include_directories(skyforge_config_proto PUBLIC ${PROTO_OUT})
target_link_libraries(skyforge_config_proto PUBLIC protobuf::libprotobuf)

skyforge_library(common
  SOURCES src/checkpoint.cpp src/config.cpp src/flight_params.cpp src/csv.cpp src/log.cpp src/parallel.cpp src/peer_binding.cpp src/stats.cpp src/nn/mlp.cpp src/nn/policy_check.cpp src/nn/optim.cpp src/nn/normalizer.cpp ${EMBED_DEFAULTS} ${EMBED_PAPER} ${EMBED_CF2} ${EMBED_PRINTER} ${EMBED_ARM_SKYFORGE} ${EMBED_ARM_PAPER} ${EMBED_FLIGHT_COMMAND}
  DEPS skyforge_config_proto spdlog::spdlog Eigen3::Eigen Threads::Threads)
add_subdirectory(dds)
