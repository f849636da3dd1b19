# One helper per kind of target, so every project target gets the same flags.
#   skyforge_library(<name> SOURCES ... [DEPS ...] [PUBLIC_INCLUDE dir])
#   skyforge_executable(<name> SOURCES ... [DEPS ...])
#   skyforge_test(<name> SOURCES ... [DEPS ...] [LABELS ...] [TIMEOUT s] [ARGS ...])  -> ctest test <name>
#   skyforge_benchmark(<name> SOURCES ... [DEPS ...])  -> bench_<area> executable, not a ctest test

set(SKYFORGE_WARNINGS -Wall -Wextra -Wpedantic -Werror -Wshadow -Wnon-virtual-dtor
    -Wold-style-cast -Wcast-align -Woverloaded-virtual -Wnull-dereference)
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  # GCC 12 reports false (maybe-)uninitialized warnings inside its own AVX-512 intrinsics headers
  # when Eigen is compiled with -march=native on AVX-512 machines.
  list(APPEND SKYFORGE_WARNINGS -Wno-maybe-uninitialized -Wno-error=uninitialized)
endif()

function(skyforge_apply_flags target)
  target_compile_options(${target} PRIVATE ${SKYFORGE_WARNINGS})
  if(SKYFORGE_NATIVE)
    target_compile_options(${target} PRIVATE -march=native)
  endif()
  if(SKYFORGE_SANITIZE)
    target_compile_options(${target} PRIVATE -fsanitize=${SKYFORGE_SANITIZE} -fno-omit-frame-pointer)
    target_link_options(${target} PRIVATE -fsanitize=${SKYFORGE_SANITIZE})
  endif()
endfunction()

function(skyforge_library name)
  cmake_parse_arguments(A "" "" "SOURCES;DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(${name} STATIC ${A_SOURCES})
  add_library(skyforge::${name} ALIAS ${name})
  target_include_directories(${name} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_link_libraries(${name} PUBLIC ${A_DEPS} PRIVATE ${A_PRIVATE_DEPS})
  skyforge_apply_flags(${name})
endfunction()

function(skyforge_executable name)
  cmake_parse_arguments(A "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${A_SOURCES})
  target_link_libraries(${name} PRIVATE ${A_DEPS})
  skyforge_apply_flags(${name})
endfunction()

function(skyforge_test name)
  cmake_parse_arguments(A "" "TIMEOUT" "SOURCES;DEPS;LABELS;ARGS" ${ARGN})
  add_executable(${name} ${A_SOURCES})
  target_link_libraries(${name} PRIVATE ${A_DEPS} GTest::gtest GTest::gtest_main)
  skyforge_apply_flags(${name})
  if(NOT A_TIMEOUT)
    set(A_TIMEOUT 120)
  endif()
  add_test(NAME ${name} COMMAND ${name} ${A_ARGS})
  set_tests_properties(${name} PROPERTIES TIMEOUT ${A_TIMEOUT} LABELS "${A_LABELS}")
endfunction()

function(skyforge_benchmark name)
  cmake_parse_arguments(A "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${A_SOURCES})
  target_link_libraries(${name} PRIVATE ${A_DEPS} benchmark::benchmark benchmark::benchmark_main)
  skyforge_apply_flags(${name})
endfunction()

# Embed a text file into a C++ translation unit as `extern const char* const <symbol>;`
function(skyforge_embed_text out_var input symbol)
  set(out ${CMAKE_CURRENT_BINARY_DIR}/${symbol}.cpp)
  add_custom_command(
    OUTPUT ${out}
    COMMAND ${CMAKE_COMMAND} -DIN=${input} -DOUT=${out} -DSYMBOL=${symbol}
            -P ${PROJECT_SOURCE_DIR}/cmake/EmbedText.cmake
    DEPENDS ${input} ${PROJECT_SOURCE_DIR}/cmake/EmbedText.cmake
    COMMENT "Embedding ${input}")
  set(${out_var} ${out} PARENT_SCOPE)
endfunction()
