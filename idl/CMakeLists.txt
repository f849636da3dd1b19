# idl: the DDS message types (fastddsgen, at build time, from skyforge.idl) and the thin RAII
# layer over Fast DDS that the processes use. Depends only on Fast DDS.
find_program(FASTDDSGEN fastddsgen REQUIRED)
set(GEN_DIR ${CMAKE_CURRENT_BINARY_DIR}/generated/skyforge/idl)
file(MAKE_DIRECTORY ${GEN_DIR})
set(GEN_SRCS ${GEN_DIR}/skyforge.cxx ${GEN_DIR}/skyforgePubSubTypes.cxx)
add_custom_command(
  OUTPUT ${GEN_SRCS} ${GEN_DIR}/skyforge.h ${GEN_DIR}/skyforgePubSubTypes.h
  COMMAND ${FASTDDSGEN} -replace -d ${GEN_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/skyforge.idl
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/skyforge.idl
  COMMENT "fastddsgen skyforge.idl")
# Generated code: not ours, so outside -Werror.
add_library(skyforge_idl_types STATIC ${GEN_SRCS})
target_include_directories(skyforge_idl_types SYSTEM PUBLIC ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_link_libraries(skyforge_idl_types PUBLIC fastrtps fastcdr)

skyforge_library(dds SOURCES src/dds.cpp src/validate.cpp DEPS skyforge_idl_types skyforge::common fastrtps fastcdr)
skyforge_library(dds_bridge SOURCES src/bridge.cpp DEPS skyforge::dds skyforge::actor_core skyforge::replay_core skyforge::sim CLI11::CLI11 spdlog::spdlog)

skyforge_executable(skyforge_monitor SOURCES tools/monitor_main.cpp DEPS skyforge::dds skyforge::common CLI11::CLI11)
