cmake_minimum_required(VERSION 3.25)
project(skyforge VERSION 0.1.0 LANGUAGES CXX)

# Release by default: speed is part of correctness here.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

# Off by default, so that a build can be copied to other hosts (docs/DEPLOY.md); deploy/build.sh
# turns it on for the local build (its speed figures are measured with it).
option(SKYFORGE_NATIVE "Compile for the build machine's CPU (-march=native)" OFF)
option(SKYFORGE_BUILD_TESTS "Build the test suite" ON)
option(SKYFORGE_BUILD_BENCHMARKS "Build the Google Benchmark executables" ON)
option(SKYFORGE_FUZZ "Link the fuzz targets with libFuzzer + ASan/UBSan (clang only)" OFF)
if(SKYFORGE_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "SKYFORGE_FUZZ needs clang (CC=clang CXX=clang++)")
  endif()
  # Coverage instrumentation and sanitizers for everything the fuzz targets link.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()
set(SKYFORGE_SANITIZE "" CACHE STRING "Sanitizers: '', 'address,undefined' or 'thread'")

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(SkyforgeTargets)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(Protobuf REQUIRED)
find_package(spdlog REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)
find_package(ZLIB REQUIRED)  # CRC-32 of MCAP files (monitor/src/mcap.cpp)
find_package(fastcdr REQUIRED)
find_package(fastrtps 2.9 REQUIRED)

if(SKYFORGE_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
endif()
if(SKYFORGE_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
endif()

add_subdirectory(common)
add_subdirectory(idl)
add_subdirectory(sim)
add_subdirectory(replay)
add_subdirectory(actor)
add_subdirectory(learner)
add_subdirectory(monitor)
if(SKYFORGE_BUILD_TESTS)
  add_subdirectory(tests)
endif()
