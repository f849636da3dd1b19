// Fuzz targets over everything that parses bytes from outside: config text, policy
// checkpoints, and received DDS samples (CDR payloads) with their validation. Each target
// defines LLVMFuzzerTestOneInput and skyforge_fuzz_seeds(). Built with clang and
// -DSKYFORGE_FUZZ=ON they link libFuzzer; otherwise fuzz_driver.cpp runs the seeds, the files
// given on the command line and deterministic mutations of them (the ctest fuzz_* tests), so
// every build exercises the targets.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size);
// Valid inputs to start from (and to mutate).
std::vector<std::string> skyforge_fuzz_seeds();
